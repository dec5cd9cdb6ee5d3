"""bag_io: MCAP bags written and read without copies, byte for byte what rosbags does."""

import numpy as np
import pytest
from rosbags.rosbag2 import (CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer,
                             WriterError)

from kinhand_ros.bag_io import CHUNK_BYTES, BagWriter, read_messages
from kinhand_ros.bag_types import typestore
from kinhand_ros.sim.bag import FIXTURES, FRAME_ID, TOPICS, write_scene


def _payloads():
    """(topic, log time, payload): sizes from a few bytes to more than a chunk, log times out
    of order and repeated, so records span several chunks and readers must sort them."""
    rng = np.random.default_rng(4)
    sizes = [12, 700_000, 40, 300_000, CHUNK_BYTES + 5, 8, 450_000, 450_000, 3, 200_000] * 2
    times = [50, 20, 20, 90, 10, 10, 60, 30, 30, 70, 15, 15, 95, 40, 40, 5, 80, 80, 25, 55]
    topics = ['/a', '/b', '/a', '/c'] * 5
    return [(topic, time, rng.integers(0, 256, size, dtype=np.uint8).tobytes())
            for topic, time, size in zip(topics, times, sizes)]


def _write(writer, payloads, compression=None, as_views=False):
    if compression is not None:
        writer.set_compression(compression, CompressionFormat.ZSTD)
    writer.open()
    connections = {}
    for topic, time, payload in payloads:
        if topic not in connections:  # added between messages, as a recorder does
            connections[topic] = writer.add_connection(topic, 'std_msgs/msg/String',
                                                       typestore=typestore())
        writer.write(connections[topic], time, memoryview(payload) if as_views else payload)
    writer.close()


@pytest.mark.parametrize('compression', [None, CompressionMode.FILE, CompressionMode.MESSAGE,
                                         CompressionMode.STORAGE],
                         ids=['plain', 'file_zstd', 'message_zstd', 'chunk_zstd'])
def test_bag_writer_writes_byte_for_byte_what_rosbags_writes(tmp_path, compression):
    payloads = _payloads()
    _write(Writer(tmp_path / 'rosbags' / 'bag', version=9, storage_plugin=StoragePlugin.MCAP),
           payloads, compression)
    _write(BagWriter(tmp_path / 'ours' / 'bag'), payloads, compression, as_views=True)
    theirs = sorted((tmp_path / 'rosbags' / 'bag').iterdir())
    ours = sorted((tmp_path / 'ours' / 'bag').iterdir())
    assert [path.name for path in ours] == [path.name for path in theirs]
    for mine, reference in zip(ours, theirs):
        assert mine.read_bytes() == reference.read_bytes(), mine.name
    with pytest.raises(WriterError, match='exists'):
        BagWriter(tmp_path / 'ours' / 'bag')


def _messages(path, fast):
    with Reader(path) as reader:
        messages = read_messages(reader) if fast else reader.messages()
        return [(connection.topic, connection.id, time, data)
                for connection, time, data in messages]


@pytest.mark.parametrize('storage, compression, views', [
    (StoragePlugin.MCAP, None, True), (StoragePlugin.MCAP, CompressionMode.STORAGE, True),
    (StoragePlugin.MCAP, CompressionMode.MESSAGE, False),
    (StoragePlugin.SQLITE3, None, False)],
    ids=['mcap', 'mcap_chunk_zstd', 'mcap_message_zstd', 'sqlite3'])
def test_read_messages_gives_what_rosbags_reader_gives(tmp_path, storage, compression, views):
    path = tmp_path / 'bag'
    _write(Writer(path, version=9, storage_plugin=storage), _payloads(), compression)
    expected = _messages(path, fast=False)
    found = _messages(path, fast=True)
    assert len(found) == len(expected) == 20
    assert [item[:3] for item in found] == [item[:3] for item in expected]
    assert [bytes(item[3]) for item in found] == [bytes(item[3]) for item in expected]
    # Chunked MCAP takes the zero-copy path; everything else is rosbags' own reading.
    assert all(isinstance(item[3], memoryview) for item in found) == views


def test_read_messages_of_a_scene_bag_decode_as_rosbags_gives_them(tmp_path):
    path = tmp_path / 'two'
    write_scene(FIXTURES['two_bodies_short'].replace(n_frames=6), path)
    store = typestore()
    expected = _messages(path, fast=False)
    found = _messages(path, fast=True)
    assert len(found) == len(expected) == 30
    for (topic, _, time, data), (_, _, expected_time, expected_data) in zip(found, expected):
        assert time == expected_time and bytes(data) == expected_data
        message = store.deserialize_cdr(data, TOPICS['depth'][1] if 'image' in topic else
                                        dict(TOPICS.values())[topic])
        assert message.header.frame_id == FRAME_ID
