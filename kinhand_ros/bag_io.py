"""MCAP bags read and written without copying the messages' payloads.

rosbags' MCAP writer copies every message three times and its reader twice, each into a
freshly allocated buffer: for 650 KB of images per frame that is hundreds of page faults
and about a millisecond per frame, more than the rest of the offline path. ``BagWriter``
and ``read_messages`` are drop-in replacements that hand out and keep views instead; the
files are byte for byte rosbags' (test/test_bag_io.py checks it, as this builds on rosbags'
MCAP internals, pinned at 0.11.9).
"""

import heapq
import io
import pathlib
import struct
from collections import defaultdict
from typing import BinaryIO, Iterator, Optional, Union

from rosbags.interfaces import Connection
from rosbags.rosbag2 import CompressionMode, Reader, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.reader import DirectoryReader
from rosbags.rosbag2.storage_mcap import (ChunkInfo, McapReader, McapWriter, PendingChunk,
                                          decompress, deserialize_uint32, read_exact,
                                          write_record, write_string, write_uint16,
                                          write_uint32, write_uint64)


# MCAP writing without copying payloads. rosbags' own MCAP writer copies every message
# three times (into a record buffer, into the chunk buffer, out of it when the chunk is
# closed), each into a freshly allocated buffer: for 650 KB of images per frame that is
# about 500 page faults and 0.7 ms per frame. This one keeps the chunk as a list of the
# callers' buffers and hands them to the file as they are. The file is byte for byte the
# one rosbags writes (test/sim/test_bag.py checks it, as this builds on rosbags' MCAP
# internals: pinned rosbags 0.11.9).

CHUNK_BYTES = 2 ** 20  # rosbags' chunk size
# A message record's head: opcode 0x05, record length, channel id, sequence, log time,
# publish time (MCAP spec).
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_MESSAGE_FIELDS_BYTES = _MESSAGE_HEAD.size - 9  # the record length counts from channel id
_NO_TIME = 2 ** 63 - 1


class _ZeroCopyMcapWriter(McapWriter):
    """rosbags' MCAP storage writer, with chunks gathered as buffers instead of copied."""

    def __init__(self, path: pathlib.Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)
        self._pieces: list[Union[bytes, memoryview]] = []
        self._chunk_bytes = 0

    def _take_staged(self) -> None:
        # Schema and channel records are written by the base class into ``chunk.bio``.
        if self.chunk.bio.tell():
            staged = self.chunk.bio.getvalue()
            self._pieces.append(staged)
            self._chunk_bytes += len(staged)
            self.chunk.bio = io.BytesIO()

    def write(self, connection: Connection, timestamp: int,
              data: Union[bytes, memoryview]) -> None:
        """Add one message record to the open chunk, keeping a reference to ``data``."""
        self._take_staged()
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        self.channel_stats[connection.id] += 1
        chunk = self.chunk
        chunk.message_start_time = min(timestamp, chunk.message_start_time)
        chunk.message_end_time = max(timestamp, chunk.message_end_time)
        chunk.msgs[connection.id].append((timestamp, self._chunk_bytes))
        size = len(data)
        self._pieces.append(_MESSAGE_HEAD.pack(0x05, _MESSAGE_FIELDS_BYTES + size,
                                               connection.id, 0, timestamp, timestamp))
        self._pieces.append(data)
        self._chunk_bytes += _MESSAGE_HEAD.size + size
        if self._chunk_bytes > CHUNK_BYTES:
            self.close_chunk()

    def close_chunk(self) -> None:
        """Write the open chunk record, its message indexes, and remember its index."""
        self._take_staged()
        chunk = self.chunk
        body = ([self.compressor(b''.join(self._pieces))] if self.compression
                else self._pieces)
        body_bytes = sum(len(piece) for piece in body)
        head = io.BytesIO()
        write_uint64(head, chunk.message_start_time)
        write_uint64(head, chunk.message_end_time)
        write_uint64(head, self._chunk_bytes)
        write_uint32(head, 0)  # no CRC, as rosbags
        write_string(head, self.compression)
        write_uint64(head, body_bytes)
        chunk_start = self.bio.tell()
        self.bio.write(b'\x06')
        write_uint64(self.bio, head.tell() + body_bytes)
        self.bio.write(head.getbuffer())
        for piece in body:
            self.bio.write(piece)
        chunk_end = self.bio.tell()
        offsets = []
        for channel_id, messages in chunk.msgs.items():
            offsets.append((channel_id, self.bio.tell()))
            record = io.BytesIO()
            write_uint16(record, channel_id)
            write_uint32(record, len(messages) * 16)
            for timestamp, offset in messages:
                write_uint64(record, timestamp)
                write_uint64(record, offset)
            write_record(self.bio, 0x07, record)
        index = io.BytesIO()
        write_uint64(index, chunk.message_start_time)
        write_uint64(index, chunk.message_end_time)
        write_uint64(index, chunk_start)
        write_uint64(index, chunk_end - chunk_start)
        write_uint32(index, len(offsets) * 10)
        for channel_id, offset in offsets:
            write_uint16(index, channel_id)
            write_uint64(index, offset)
        write_uint64(index, self.bio.tell() - chunk_end)
        write_string(index, self.compression)
        write_uint64(index, body_bytes)
        write_uint64(index, self._chunk_bytes)
        self.chunks.append(index)
        self.chunk = PendingChunk(_NO_TIME, 0, io.BytesIO(), defaultdict(list))
        self._pieces = []
        self._chunk_bytes = 0

    def close(self, version: int, metadata: str) -> None:
        """Write the last chunk, then the summary and footer (the base class)."""
        if self._pieces or self.chunk.bio.tell():
            self.close_chunk()
        super().close(version, metadata)


class BagWriter(Writer):
    """A rosbags ``Writer`` of MCAP bags that does not copy message payloads.

    Used like ``rosbags.rosbag2.Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)``;
    ``write`` keeps a reference to the data until its chunk is written, so pass buffers
    that are not modified afterwards (``bytes``, or views of them).
    """

    def __init__(self, path: Union[pathlib.Path, str], version: int = 9) -> None:
        super().__init__(path, version=version, storage_plugin=StoragePlugin.MCAP)

    def open(self) -> None:
        """Create the bag directory and open the MCAP file."""
        try:
            self.path.mkdir(mode=0o755, parents=True)
        except FileExistsError:
            raise WriterError(f'{self.path} exists already, not overwriting.') from None
        self.storage = _ZeroCopyMcapWriter(self.path, self.compression_mode)


# MCAP reading without copying payloads. rosbags copies every message twice after reading
# its chunk (and its deserializer a third time, when given bytes): about 0.15 ms per frame
# of images. These are views of the chunk as read from the file.

_RECORD_HEAD = struct.Struct('<BQ')  # opcode, record length
_MESSAGE_FIELDS = struct.Struct('<HIQQ')  # channel id, sequence, log time, publish time


def _chunk_messages(chunk: ChunkInfo, channels: dict[int, Connection], file: BinaryIO
                    ) -> Iterator[tuple[int, int, Optional[Connection], Optional[memoryview]]]:
    # As rosbags' ``storage_mcap.msgsrc``: a first entry at the chunk's start time (offset 0,
    # skipped by the caller) so that ``heapq.merge`` reads a chunk only when its turn comes,
    # then the chunk's messages sorted by log time (stable).
    yield chunk.message_start_time, 0, None, None
    file.seek(chunk.chunk_start_offset + 9 + 24)
    crc = deserialize_uint32(read_exact(file, 4))[0]
    file.seek(chunk.chunk_start_offset + 9 + 40 + len(chunk.compression))
    data = memoryview(decompress(read_exact(file, chunk.compressed_size), chunk.compression,
                                 chunk.uncompressed_size, crc))
    messages = []
    position = 0
    while position < chunk.uncompressed_size:
        opcode, length = _RECORD_HEAD.unpack_from(data, position)
        start = position + _RECORD_HEAD.size
        position = start + length
        if opcode != 0x05:
            continue
        channel_id, _, log_time, _ = _MESSAGE_FIELDS.unpack_from(data, start)
        if (chunk.message_start_time <= log_time <= chunk.message_end_time
                and channel_id in channels):
            messages.append((log_time, chunk.chunk_start_offset, channels[channel_id],
                             data[start + _MESSAGE_FIELDS.size:position]))
    messages.sort(key=lambda message: message[0])
    yield from messages


def _storage_channels(storage: McapReader, connections: list[Connection]
                      ) -> dict[int, Connection]:
    # The bag's connection of each of a file's channels, matched as rosbags matches them.
    channels = {}
    for channel in storage.connections:
        for connection in connections:
            if (connection.topic == channel.topic and connection.msgtype == channel.msgtype
                    and connection.ext == channel.ext
                    and (not channel.digest or not connection.digest
                         or connection.digest == channel.digest)):
                channels[channel.id] = connection
                break
    return channels


def read_messages(reader: Reader) -> Iterator[tuple[Connection, int, Union[bytes, memoryview]]]:
    """Yield what ``reader.messages()`` yields, with MCAP payloads as views of their chunk.

    The same messages in the same order (every connection), as ``(connection, log time,
    data)``; ``data`` is a read-only memoryview for chunked MCAP files (each view keeps its
    chunk alive), and whatever rosbags gives for any other storage (sqlite3, unchunked MCAP,
    bags compressed per message).

    Args:
        reader: an open rosbags ``Reader``.
    """
    directory = reader.storage
    storages = getattr(directory, 'storages', None)
    if (not isinstance(directory, DirectoryReader) or not storages
            or directory.metadata.compression_mode == 'message'
            or not all(isinstance(storage, McapReader) and storage.chunks
                       for storage in storages)):
        yield from reader.messages()
        return
    for storage in storages:
        channels = _storage_channels(storage, directory.connections)
        sources = [_chunk_messages(chunk, channels, storage.bio) for chunk in storage.chunks
                   if any(chunk.channel_count.get(channel, 0) for channel in channels)]
        for log_time, offset, connection, data in heapq.merge(*sources):
            if offset:
                yield connection, log_time, data
