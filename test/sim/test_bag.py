"""Scene bags: the write/read round trip, rclpy decoding, the truth file, the fixture cache."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader

from kinhand_msgs.msg import Skeleton
from sensor_msgs.msg import CameraInfo, Image

from kinhand_ros.sim import generate
from kinhand_ros.sim.__main__ import main
from kinhand_ros.sim.bag import (FIXTURES, FRAME_ID, TOPICS, cached_scene, fixture_bag,
                                 read_frames, read_truth, write_scene)
from kinhand_ros.sim.truth import collect_truth


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    config = FIXTURES['two_bodies_short'].replace(n_frames=6)
    path = tmp_path_factory.mktemp('bags') / 'two'
    write_scene(config, path)
    return config, path


def test_bag_reads_back_as_the_generated_frames(small_bag):
    config, path = small_bag
    generated = list(generate(config))
    read = list(read_frames(path))
    assert len(read) == len(generated) == 6
    for original, copy in zip(generated, read):
        frame = original.frame
        assert copy.stamp_ns == frame.stamp_ns
        assert copy.depth.dtype == np.uint16 and np.array_equal(copy.depth, frame.depth)
        assert np.array_equal(copy.body_index, frame.body_index)
        assert copy.intrinsics == frame.intrinsics
        assert copy.depth_unit_m == 0.001
        assert len(copy.skeletons) == len(frame.skeletons) == 2
        for mine, theirs in zip(frame.skeletons, copy.skeletons):
            assert mine.body_id == theirs.body_id
            assert np.array_equal(mine.positions, theirs.positions)
            assert np.array_equal(mine.states, theirs.states)


def test_truth_beside_the_bag_matches_the_scene(small_bag):
    config, path = small_bag
    truth = read_truth(path)
    expected = collect_truth(config, generate(config))
    assert truth.config == config
    for name in ('stamps_ns', 'body_ids', 'reported', 'joints', 'hand_centre', 'hand_pixels',
                 'raw_positions', 'raw_states'):
        assert np.array_equal(getattr(truth, name), getattr(expected, name), equal_nan=True)
    assert truth.joints.shape == (6, 2, 25, 3)
    assert truth.reported.all()
    assert (path / 'scene.json').is_file()


def test_bag_topics_decode_with_rclpy_into_the_contract_types(small_bag):
    _, path = small_bag
    counts: dict[str, int] = {}
    with Reader(path) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {topic: msgtype for topic, msgtype in TOPICS.values()}
        assert reader.connections[0].ext.serialization_format == 'cdr'
        for connection, timestamp, raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == '/skeleton':
                message = deserialize_message(raw, Skeleton)
                assert len(message.joints) == 25
                assert {j.tracking_state for j in message.joints} <= {0, 1, 2}
                assert message.body_id > 0
            elif connection.topic == '/depth/camera_info':
                message = deserialize_message(raw, CameraInfo)
                assert message.k[0] == pytest.approx(365.456)
                assert (message.width, message.height) == (512, 424)
            else:
                message = deserialize_message(raw, Image)
                expected = '16UC1' if connection.topic == '/depth/image_raw' else 'mono8'
                assert message.encoding == expected
                assert message.step == message.width * (2 if expected == '16UC1' else 1)
                assert len(message.data) == message.step * message.height
            assert message.header.frame_id == FRAME_ID
            stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
            assert stamp == timestamp
    assert counts == {'/depth/image_raw': 6, '/depth/camera_info': 6,
                      '/body_index/image_raw': 6, '/skeleton': 12}


def test_fixture_bag_is_generated_once(tmp_path, monkeypatch):
    monkeypatch.setenv('KINHAND_CACHE', str(tmp_path))
    config = FIXTURES['paper_short'].replace(n_frames=2)
    first = cached_scene(config, 'tiny')
    stamp = (first / 'truth.npz').stat().st_mtime_ns
    second = cached_scene(config, 'tiny')
    assert first == second and (second / 'truth.npz').stat().st_mtime_ns == stamp
    assert first.parent == tmp_path and len(list(tmp_path.iterdir())) == 1
    assert cached_scene(config.replace(seed=5), 'tiny') != first
    with pytest.raises(KeyError):
        fixture_bag('no_such_scene')


def test_cli_writes_a_bag_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / 'cli'
    assert main(['--scene', 'crossing', '--out', str(out), '--frames', '2', '--quiet']) == 0
    assert (out / 'metadata.yaml').is_file() and (out / 'truth.npz').is_file()
    assert read_truth(out).n_frames == 2
    assert 'wrote' in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(['--scene', 'crossing', '--out', str(out), '--frames', '2', '--quiet'])
