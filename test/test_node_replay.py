"""The node over real DDS: a rosbags bag replayed into it gives one output per frame and side."""

import collections

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from visualization_msgs.msg import Marker

from kinhand_ros.core.joints import Side
from node_harness import (FRAME_ID, POINT_TOPICS, Client, NodeProcess, assert_points_match,
                          expected_outputs, frames_of, read_bag, replay, sim_messages,
                          skeleton_positions, stamp_ns, write_bag)

N_FRAMES = 24


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('bag') / 'two_people'
    write_bag(path, sim_messages(N_FRAMES, lateral_offsets_m=(0.0, 0.9)))
    return read_bag(path)


@pytest.fixture(scope='module')
def expected(bag):
    return expected_outputs(bag)


@pytest.fixture(scope='module')
def replayed(tmp_path_factory, bag):
    """Start the node, replay the bag once, and keep everything it published."""
    log = tmp_path_factory.mktemp('node') / 'node.log'
    rclpy.init()
    node = NodeProcess(log, '-p', 'sync_max_wait_s:=3.0')
    client = Client('replay_client', node)
    try:
        assert client.wait_for_discovery(), f'no discovery:\n{node.output()}'
        # The node pairs the body index once it sees its publisher, and CameraInfo arrives.
        assert client.publish_until('depth/camera_info', bag[0].raw, lambda: (
            client.diagnostics().get('body index paired') == 'True'
            and client.diagnostics().get('intrinsics') == 'CameraInfo')), node.output()
        resent = replay(client, bag)
        # The last frame's outputs, then one more diagnostics report after it.
        reports = len(client.received['/diagnostics'])
        client.spin_until(lambda: len(client.received['/diagnostics']) > reports + 1, 5.0)
        exit_code = node.interrupt()
        yield client, node, exit_code, resent
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()


def test_the_bag_holds_two_people_in_every_frame(bag):
    frames = frames_of(bag)
    assert len(frames) == N_FRAMES
    assert all(sum(m.topic == 'skeleton' for m in frame) == 2 for frame in frames)


def test_one_point_per_frame_and_side_with_the_inputs_stamp_and_frame_id(replayed, expected):
    client, node, _, _ = replayed
    # The reference itself must not be vacuous: both sides of the primary body every frame.
    for topic in POINT_TOPICS:
        assert len(expected.points[topic]) == N_FRAMES, topic
    assert_points_match(client, expected)


def test_every_body_gets_its_corrected_skeleton_and_status(replayed, expected):
    client, _, _, _ = replayed
    got = [(stamp_ns(msg), msg.body_id, skeleton_positions(msg))
           for msg in client.received['skeleton_corrected']]
    assert [(s, b) for s, b, _ in got] == [(s, b) for s, b, _ in expected.skeletons]
    for (_, _, positions), (_, _, want) in zip(got, expected.skeletons):
        np.testing.assert_allclose(positions, want, atol=1e-9)
    assert all(msg.header.frame_id == FRAME_ID for msg in client.received['skeleton_corrected'])
    statuses = [(stamp_ns(msg), msg.body_id, np.asarray(msg.methods))
                for msg in client.received['skeleton_corrected/status']]
    assert [(s, b) for s, b, _ in statuses] == [(s, b) for s, b, _ in expected.methods]
    for (_, _, methods), (_, _, want) in zip(statuses, expected.methods):
        np.testing.assert_array_equal(methods, want)
    assert all(count == 1 for count in collections.Counter(
        (s, b) for s, b, _ in got).values()), 'one corrected skeleton per body and frame'


def test_markers_show_raw_and_corrected_per_body_with_stable_ids(replayed):
    client, _, _, _ = replayed
    arrays = client.received['markers']
    assert len(arrays) >= N_FRAMES - 1
    last = arrays[-1]
    namespaces = {marker.ns for marker in last.markers}
    assert len(namespaces) == 2 and all(ns.startswith('body_') for ns in namespaces)
    ids_per_frame = [sorted((m.ns, m.id) for m in array.markers) for array in arrays[-5:]]
    assert all(ids == ids_per_frame[0] for ids in ids_per_frame)
    assert any(m.type == Marker.LINE_STRIP for m in last.markers)
    assert len({(m.color.r, m.color.g, m.color.b) for m in last.markers}) == 2
    assert all(m.lifetime.sec > 0 or m.lifetime.nanosec > 0 for m in last.markers)
    assert all(m.header.frame_id == FRAME_ID for m in last.markers)


def test_diagnostics_report_rates_frames_latency_and_tables(replayed):
    client, _, _, resent = replayed
    values = client.diagnostics()
    assert int(values['frames processed']) == N_FRAMES
    drops = {key: int(value) for key, value in values.items() if key.startswith('dropped ')}
    # Only what the replay's re-sending of lost samples explains may be dropped.
    resend_effects = {'dropped sync.duplicate_depth', 'dropped sync.duplicate_skeleton',
                      'dropped sync.duplicate_body_index', 'dropped sync.body_index_unmatched'}
    assert resent > 0 or not drops, values
    assert set(drops) <= resend_effects, values
    assert float(values['rate depth (Hz)']) > 0 and float(values['rate skeleton (Hz)']) > 0
    assert float(values['core time p50 (ms)']) > 0
    assert float(values['core time p99 (ms)']) >= float(values['core time p50 (ms)'])
    tables = [key for key in values if key.startswith('swing table body ')]
    assert len(tables) == 4 and {key.split()[-1] for key in tables} == {s.value for s in Side}
    status = client.received['/diagnostics'][-1].status[0]
    assert status.level in (DiagnosticStatus.OK, DiagnosticStatus.WARN)
    assert status.hardware_id == FRAME_ID


def test_sigint_after_the_replay_exits_cleanly(replayed):
    _, node, exit_code, _ = replayed
    output = node.output()
    assert exit_code == 0, output
    assert 'Traceback' not in output
