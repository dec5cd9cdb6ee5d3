"""The azure_kinect_bridge node over real DDS: the recording's markers in, Skeletons out.

The node runs in its own process, as a user runs it. The recording's MarkerArrays, copied
into ROS 2 messages (serialised, byte for byte what rclpy would send), are published in
lockstep (each batch waits for its Skeletons), so the check is exact without depending on
the machine's load.
"""

import functools
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from kinhand_msgs.msg import Skeleton
from kinhand_ros.azure_kinect import bodies_from_markers
from kinhand_ros.conversions import marker_frame_from_msg, stamp_to_ns
from kinhand_ros.core.joints import TrackingState
from kinhand_ros.tools.replay_azure import (DEPTH_MODES, read_marker_arrays, to_ros2_cdr,
                                            to_ros2_marker_array)

REPO = pathlib.Path(__file__).resolve().parents[1]
# A copy of ../shared/data/azure_kinect_body_tracking (MIT licence, see its README).
RECORDING = REPO / 'test' / 'data' / 'azure_kinect_body_tracking' / 'body_tracking_data.bag'
NAMESPACE = '/azure_test'
DISCOVERY_TIMEOUT_S = 30.0
REPLY_TIMEOUT_S = 10.0
INPUT_QUEUE_DEPTH = 100  # the bridge's, for this test: a batch never overflows it
BATCH = 50  # arrays in flight at once


@functools.lru_cache(maxsize=1)
def recording():
    """The recording's MarkerArrays, decoded once."""
    assert RECORDING.is_file(), f'the recording must be at {RECORDING}'
    return read_marker_arrays(RECORDING)


class Harness:
    """A test node that talks to the bridge: publishes markers, collects Skeletons."""

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('azure_bridge_test', namespace=NAMESPACE,
                                      context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        self.publisher = self.node.create_publisher(MarkerArray, 'body_tracking_data', reliable)
        self.received: list[Skeleton] = []
        self.node.create_subscription(Skeleton, 'skeleton', self.received.append, reliable)
        self.parameters = AsyncParameterClient(self.node, f'{NAMESPACE}/azure_kinect_bridge')

    def spin_until(self, condition, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def connected(self) -> bool:
        return (self.publisher.get_subscription_count() > 0
                and self.node.count_publishers(f'{NAMESPACE}/skeleton') > 0
                and self.parameters.services_are_ready())

    def send(self, msgs, expect: int) -> list[Skeleton]:
        """Publish one array (or a batch) and wait for ``expect`` Skeletons; with none
        expected, wait a short grace instead."""
        start = len(self.received)
        for msg in ([msgs] if isinstance(msgs, (MarkerArray, bytes)) else msgs):
            self.publisher.publish(msg)
        if expect:
            assert self.spin_until(lambda: len(self.received) >= start + expect,
                                   REPLY_TIMEOUT_S), 'no Skeleton came back'
        else:
            self.spin_until(lambda: False, 0.01)
        return self.received[start:]

    def set(self, **values) -> list:
        future = self.parameters.set_parameters(
            [Parameter(name, value=value) for name, value in values.items()])
        assert self.spin_until(future.done, REPLY_TIMEOUT_S)
        return future.result().results

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope='module')
def bridge():
    """The bridge in its own process, and the harness connected to it."""
    process = subprocess.Popen(
        [sys.executable, '-m', 'kinhand_ros.azure_kinect_bridge', '--ros-args',
         '-r', f'__ns:={NAMESPACE}', '-p', f'input_queue_depth:={INPUT_QUEUE_DEPTH}'],
        cwd=REPO, env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    harness = Harness()
    try:
        assert harness.spin_until(harness.connected, DISCOVERY_TIMEOUT_S), 'bridge not found'
        yield harness, process
    finally:
        harness.close()
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_recording_through_the_bridge(bridge):
    harness, _ = bridge
    items = recording()
    expected_count = 0
    for first in range(0, len(items), BATCH):
        batch = items[first:first + BATCH]
        expected = [body for item in batch
                    for body in bodies_from_markers(marker_frame_from_msg(item.msg))[0]]
        replies = harness.send([to_ros2_cdr(item.msg) for item in batch], len(expected))
        expected_count += len(expected)
        assert len(replies) == len(expected)
        for want, got in zip(expected, replies):
            assert got.body_id == want.skeleton.body_id
            assert stamp_to_ns(got.header.stamp) == want.stamp_ns
            assert got.header.frame_id == 'kinect2_depth_camera_link'
            positions = np.array([(j.position.x, j.position.y, j.position.z)
                                  for j in got.joints])
            np.testing.assert_array_equal(positions, want.skeleton.positions)
            np.testing.assert_array_equal([j.tracking_state for j in got.joints],
                                          want.skeleton.states)
    harness.spin_until(lambda: False, 0.3)  # nothing more may come, empty frames included
    assert expected_count == 873
    assert len(harness.received) == 873


def test_parameters_change_frame_and_confidence(bridge):
    harness, _ = bridge
    item = next(item for item in recording() if any(m.color.b == 1.0 for m in item.msg.markers))
    results = harness.set(output_frame_id='kinect2_depth_optical_frame',
                          confidence_source='none')
    assert all(result.successful for result in results)
    (reply,) = harness.send(to_ros2_marker_array(item.msg), 1)
    assert reply.header.frame_id == 'kinect2_depth_optical_frame'
    assert all(j.tracking_state == TrackingState.TRACKED for j in reply.joints)

    (rejected,) = harness.set(confidence_source='rainbow')
    assert not rejected.successful and 'confidence_source' in rejected.reason
    (rejected,) = harness.set(position_scale=-1.0)
    assert not rejected.successful
    assert all(result.successful for result in harness.set(output_frame_id='',
                                                           confidence_source='auto'))
    (reply,) = harness.send(to_ros2_marker_array(item.msg), 1)
    assert reply.header.frame_id == 'kinect2_depth_camera_link'
    assert any(j.tracking_state == TrackingState.INFERRED for j in reply.joints)


def test_malformed_markers_do_not_stop_the_bridge(bridge):
    harness, process = bridge
    item = recording()[100]
    broken = to_ros2_marker_array(item.msg)
    broken.markers[7].pose.position.x = float('nan')
    broken.markers[8].id = 999 + 100 * 9  # an unknown joint index of another body
    (reply,) = harness.send(broken, 1)
    assert reply.joints[6].tracking_state == TrackingState.NOT_TRACKED  # WRIST_LEFT
    assert reply.joints[7].tracking_state == TrackingState.NOT_TRACKED  # HAND_LEFT: missing
    positions = np.array([(j.position.x, j.position.y, j.position.z) for j in reply.joints])
    assert np.all(np.isfinite(positions))
    (reply,) = harness.send(to_ros2_marker_array(item.msg), 1)
    assert process.poll() is None


# --- The bridge's output into the corrector ---------------------------------------------------

CORRECTOR_FRAMES = slice(0, 80)  # the first 5 s: each wrist is INFERRED in over 10 frames


def test_bridge_output_replays_into_the_corrector():
    """The Skeletons, decoded as the corrector node decodes them, with a synthetic depth."""
    from kinhand_ros.azure_kinect_bridge import skeleton_msg
    from kinhand_ros.conversions import skeleton_to_body
    from kinhand_ros.core.corrector import HandCorrector
    from kinhand_ros.core.types import Frame, Method
    from kinhand_ros.tools.replay_azure import SYNTHETIC_INTRINSICS, render_depth

    corrector = HandCorrector()
    frames = inferred_wrists = depth_hands = 0
    for item in recording()[CORRECTOR_FRAMES]:
        bodies, _ = bodies_from_markers(marker_frame_from_msg(item.msg))
        if not bodies:
            continue
        skeletons = []
        for body in bodies:
            skeleton, problems = skeleton_to_body(skeleton_msg(body))
            assert set(problems) <= {'joint_behind_camera'}, problems
            skeletons.append(skeleton)
        depth, _ = render_depth(bodies)
        result = corrector.process(Frame(bodies[0].stamp_ns, depth, 1.0, SYNTHETIC_INTRINSICS,
                                         tuple(skeletons)))
        frames += 1
        assert result.stamp_ns == bodies[0].stamp_ns
        assert [b.body_id for b in result.bodies] == [b.skeleton.body_id for b in bodies]
        for body, skeleton in zip(result.bodies, skeletons):
            assert np.all(np.isfinite(body.positions))
            inferred_wrists += sum(skeleton.states[w] == TrackingState.INFERRED for w in (6, 10))
            for arm in body.arms.values():
                for estimate in (arm.wrist, arm.hand):
                    assert estimate.method != Method.FAILED, estimate.reason
                    assert np.all(np.isfinite(estimate.position))
                depth_hands += arm.hand.method == Method.DEPTH_CENTROID
    assert frames > 50 and inferred_wrists > 10
    # The recording has no depth: its hands are drawn as crude capsules 0.2-1.1 m away, and
    # the core keeps a TRACKED hand whose depth centroid lies farther than tracker_trust_m.
    # Still, a good share of the hands must come from, or be confirmed by, the depth.
    assert depth_hands >= 0.25 * 2 * frames, (depth_hands, frames)


# The small stand-in depth image: a 32FC1 frame of it fits Fast DDS's default shared-memory
# segment, so best-effort delivery does not depend on UDP socket buffers on a loaded machine.
CHAIN_INTRINSICS = DEPTH_MODES['NFOV_2X2BINNED']
CHAIN_NAMESPACE = '/azure_chain'
CHAIN_FRAMES = 30
WARMUP_ATTEMPTS = 10


@pytest.fixture(scope='module')
def chain():
    """The bridge and the corrector node, each in its own process, in one namespace."""
    commands = [
        [sys.executable, '-m', 'kinhand_ros.azure_kinect_bridge', '--ros-args',
         '-r', f'__ns:={CHAIN_NAMESPACE}'],
        [sys.executable, '-m', 'kinhand_ros.node', '--ros-args', '-r', f'__ns:={CHAIN_NAMESPACE}',
         '-p', 'publish_markers:=false'],
    ]
    logs = [tempfile.TemporaryFile(mode='w+') for _ in commands]  # a pipe could fill up
    processes = [subprocess.Popen(command, cwd=REPO, env=dict(os.environ),
                                  stdout=subprocess.DEVNULL, stderr=log, text=True)
                 for command, log in zip(commands, logs)]
    for process, log in zip(processes, logs):
        process.log = log
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('azure_chain_test', namespace=CHAIN_NAMESPACE, context=context)
    try:
        yield node, processes
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        for process in processes:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in processes:
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_bridge_output_goes_through_the_corrector_node(chain):
    """Markers -> bridge -> corrector over DDS, with a synthetic depth and CameraInfo."""
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import CameraInfo, Image

    from kinhand_ros.tools.replay_azure import depth_messages, render_depth

    node, processes = chain
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    publishers = {topic: node.create_publisher(kind, topic, reliable) for topic, kind in (
        ('body_tracking_data', MarkerArray), ('depth/image_raw', Image),
        ('depth/camera_info', CameraInfo))}
    received = {topic: {} for topic in ('hand_left', 'hand_right', 'skeleton_corrected')}
    for topic in ('hand_left', 'hand_right'):
        node.create_subscription(PointStamped, topic, lambda msg, topic=topic: received[
            topic].setdefault(stamp_to_ns(msg.header.stamp), msg), reliable)
    node.create_subscription(Skeleton, 'skeleton_corrected', lambda msg: received[
        'skeleton_corrected'].setdefault(stamp_to_ns(msg.header.stamp), msg), reliable)

    def spin_until(condition, timeout_s):
        deadline = time.monotonic() + timeout_s
        while not condition() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        return condition()

    assert spin_until(lambda: all(p.get_subscription_count() for p in publishers.values())
                      and node.count_publishers(f'{CHAIN_NAMESPACE}/hand_right')
                      and node.count_publishers(f'{CHAIN_NAMESPACE}/skeleton'),
                      DISCOVERY_TIMEOUT_S), 'bridge or corrector not found'
    sent = []
    for item in recording():
        bodies, _ = bodies_from_markers(marker_frame_from_msg(item.msg))
        if not bodies:
            continue
        depth, index = render_depth(bodies, CHAIN_INTRINSICS)
        depth_msg, info_msg, _ = depth_messages(bodies[0].stamp_ns, bodies[0].frame_id, depth,
                                                index, '32FC1', CHAIN_INTRINSICS)
        publishers['depth/camera_info'].publish(info_msg)
        publishers['depth/image_raw'].publish(depth_msg)
        publishers['body_tracking_data'].publish(to_ros2_cdr(item.msg))
        stamp = bodies[0].stamp_ns
        sent.append(stamp)
        # The first frame doubles as the handshake: until every reliable link has matched,
        # its outputs may be lost, so it is sent again (a repeated stamp is one frame).
        attempts = WARMUP_ATTEMPTS if len(sent) == 1 else 1
        while not spin_until(lambda: all(stamp in got for got in received.values()),
                             REPLY_TIMEOUT_S / attempts):
            attempts -= 1
            assert attempts > 0, f'frame {len(sent)}: no corrected output'
            for topic, msg in (('depth/camera_info', info_msg), ('depth/image_raw', depth_msg),
                               ('body_tracking_data', to_ros2_cdr(item.msg))):
                publishers[topic].publish(msg)
        if len(sent) == CHAIN_FRAMES:
            break
    for topic, got in received.items():
        assert sorted(got) == sent, topic
    for msg in received['skeleton_corrected'].values():
        assert msg.body_id == 9 and msg.header.frame_id == 'kinect2_depth_camera_link'
        assert np.all(np.isfinite([(j.position.x, j.position.y, j.position.z)
                                   for j in msg.joints]))
    for topic in ('hand_left', 'hand_right'):
        for msg in received[topic].values():
            assert np.all(np.isfinite([msg.point.x, msg.point.y, msg.point.z]))
    for process in processes:
        process.log.seek(0)
        assert process.poll() is None, process.log.read()


def test_invalid_parameter_refuses_to_start():
    process = subprocess.run(
        [sys.executable, '-m', 'kinhand_ros.azure_kinect_bridge', '--ros-args',
         '-r', '__ns:=/azure_invalid', '-p', 'confidence_source:=rainbow'],
        cwd=REPO, env=dict(os.environ), capture_output=True, text=True, timeout=60)
    assert process.returncode == 2
    assert 'confidence_source' in process.stderr and 'Traceback' not in process.stderr


def test_ctrl_c_exits_cleanly(bridge):
    _, process = bridge
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=15)
    assert process.returncode == 0, stderr
    assert 'Traceback' not in stderr
