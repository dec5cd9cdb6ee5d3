"""The offline path: a recorded bag corrected without DDS, written back with the outputs."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader

from geometry_msgs.msg import PointStamped
from kinhand_msgs.msg import CorrectionStatus, Skeleton
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.evaluation.offline import correct_bag, load_params, main
from kinhand_ros.sim.bag import fixture_bag, read_frames, read_truth


def topic_messages(path):
    with Reader(path) as reader:
        counts = {connection.topic: connection.msgcount for connection in reader.connections}
        messages = [(connection.topic, raw) for connection, _, raw in reader.messages()]
    return counts, messages


def test_the_corrected_bag_holds_the_inputs_and_one_output_per_frame_and_body(tmp_path):
    bag = fixture_bag('two_bodies_short')
    truth = read_truth(bag)
    result = correct_bag(bag, tmp_path / 'out')
    counts, messages = topic_messages(tmp_path / 'out')
    input_counts, _ = topic_messages(bag)
    for topic, count in input_counts.items():
        assert counts[topic] == count, topic
    bodies = int(truth.reported.sum())
    assert result.frames == truth.n_frames
    assert counts['/skeleton_corrected'] == bodies
    assert counts['/skeleton_corrected/status'] == bodies
    assert counts['/hand_left'] == counts['/hand_right'] == truth.n_frames
    stamps = {int(s) for s in truth.stamps_ns}
    for topic, raw in messages:
        if topic == '/skeleton_corrected':
            message = deserialize_message(raw, Skeleton)
        elif topic == '/skeleton_corrected/status':
            message = deserialize_message(raw, CorrectionStatus)
        elif topic.startswith(('/hand_', '/wrist_')):
            message = deserialize_message(raw, PointStamped)
            assert np.isfinite([message.point.x, message.point.y, message.point.z]).all()
        else:
            continue
        stamp = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
        assert stamp in stamps
        assert message.header.frame_id == 'kinect2_ir_optical_frame'


def test_the_corrected_bag_copies_the_inputs_byte_for_byte_in_order(tmp_path):
    bag = fixture_bag('crossing_short')
    correct_bag(bag, tmp_path / 'out')
    with Reader(bag) as reader:
        inputs = [(c.topic, c.msgtype, time, raw) for c, time, raw in reader.messages()]
    with Reader(tmp_path / 'out') as reader:
        copied = [(c.topic, c.msgtype, time, raw) for c, time, raw in reader.messages()
                  if not c.topic.startswith(('/hand_', '/wrist_', '/skeleton_corrected'))]
    assert len(inputs) > 100
    assert copied == inputs


def test_the_results_are_the_same_with_and_without_an_output_bag(tmp_path):
    bag = fixture_bag('two_bodies_short')
    written, computed = correct_bag(bag, tmp_path / 'out'), correct_bag(bag, None)
    assert written.frames == computed.frames > 0
    assert written.problems == computed.problems
    for mine, theirs in ((written.points, computed.points),
                         (written.skeletons, computed.skeletons)):
        assert mine.keys() == theirs.keys()
        for key in mine:
            assert mine[key].keys() == theirs[key].keys()
            for inner in mine[key]:
                assert np.array_equal(mine[key][inner], theirs[key][inner])
    assert sum(len(points) for points in computed.points.values()) > written.frames


def test_offline_gives_what_the_core_gives_frame_by_frame(tmp_path):
    bag = fixture_bag('paper_short')
    result = correct_bag(bag, None)
    corrector = HandCorrector()
    compared = 0
    for frame in read_frames(bag):
        body = corrector.process(frame).bodies[0]
        offline = result.skeletons[frame.stamp_ns][body.body_id]
        assert np.allclose(offline, body.positions, atol=1e-9)
        compared += 1
    assert compared == 48


def test_outputs_only_writes_just_the_corrected_topics(tmp_path):
    correct_bag(fixture_bag('paper_short'), tmp_path / 'out', copy_inputs=False)
    counts, _ = topic_messages(tmp_path / 'out')
    assert set(counts) == {'/hand_left', '/hand_right', '/wrist_left', '/wrist_right',
                           '/skeleton_corrected', '/skeleton_corrected/status'}


def test_params_come_from_the_ros_yaml_and_bad_values_are_refused(tmp_path):
    good = tmp_path / 'good.yaml'
    good.write_text('corrector:\n  ros__parameters:\n    median_kernel: 3\n'
                    "    primary_body: 'first'\n    not_a_setting: 1\n")
    corrector_config, node_config = load_params(good)
    assert corrector_config.median_kernel == 3 and node_config.primary_body == 'first'
    bad = tmp_path / 'bad.yaml'
    bad.write_text('corrector:\n  ros__parameters:\n    median_kernel: 4\n')
    with pytest.raises(ValueError, match='median_kernel'):
        load_params(bad)


def test_the_command_line_refuses_to_overwrite(tmp_path, capsys):
    (tmp_path / 'out').mkdir()
    assert main([str(fixture_bag('paper_short')), str(tmp_path / 'out')]) == 2
    assert 'exists' in capsys.readouterr().err
