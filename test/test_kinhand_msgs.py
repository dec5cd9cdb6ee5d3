"""kinhand_msgs works end to end: over DDS between processes, and through rosbags bags."""

import pathlib
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from kinhand_msgs.msg import Joint, Skeleton
from kinhand_ros.bag_types import msg_dir, typestore

CONTRACT_MSG_NAMES = ('Joint.msg', 'Skeleton.msg')

# Runs in its own process; it publishes the same sample_skeleton() this module defines.
PUBLISHER = textwrap.dedent(f'''
    import sys, time
    sys.path.insert(0, {str(pathlib.Path(__file__).resolve().parent)!r})
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from kinhand_msgs.msg import Skeleton
    from test_kinhand_msgs import sample_skeleton
    rclpy.init()
    node = rclpy.create_node('skeleton_publisher')
    publisher = node.create_publisher(
        Skeleton, 'skeleton', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    message = sample_skeleton()
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        publisher.publish(message)
        rclpy.spin_once(node, timeout_sec=0.1)
''')


def sample_skeleton() -> Skeleton:
    """Return a Skeleton with a distinct value in every field."""
    message = Skeleton()
    message.header.frame_id = 'kinect2_ir_optical_frame'
    message.header.stamp.sec = 1234
    message.header.stamp.nanosec = 5678
    message.body_id = 2 ** 40 + 7
    for index, joint in enumerate(message.joints):
        joint.position.x = index * 0.01
        joint.position.y = -index * 0.02
        joint.position.z = 1.0 + index * 0.03
        joint.tracking_state = index % 3
    return message


def assert_skeletons_equal(received: Skeleton, expected: Skeleton) -> None:
    assert received.header.frame_id == expected.header.frame_id
    assert (received.header.stamp.sec, received.header.stamp.nanosec) == (
        expected.header.stamp.sec, expected.header.stamp.nanosec)
    assert received.body_id == expected.body_id
    assert len(received.joints) == Skeleton.JOINT_COUNT
    for got, want in zip(received.joints, expected.joints):
        assert (got.position.x, got.position.y, got.position.z) == (
            want.position.x, want.position.y, want.position.z)
        assert got.tracking_state == want.tracking_state


def test_contract_messages_are_byte_for_byte_copies():
    contract = msg_dir().parents[1].parent / 'shared' / 'contract' / 'msg'
    if not contract.is_dir():
        pytest.skip('the shared contract is not beside this checkout')
    for name in CONTRACT_MSG_NAMES:
        assert (msg_dir() / name).read_bytes() == (contract / name).read_bytes(), name


def test_constants_follow_kinect_v2():
    assert (Joint.NOT_TRACKED, Joint.INFERRED, Joint.TRACKED) == (0, 1, 2)
    assert Skeleton.HAND_RIGHT == 11 and Skeleton.THUMB_RIGHT == 24
    assert len(Skeleton().joints) == 25


def test_skeleton_crosses_processes_over_dds():
    publisher = subprocess.Popen([sys.executable, '-c', PUBLISHER])
    rclpy.init()
    try:
        node = rclpy.create_node('skeleton_receiver')
        received = []
        node.create_subscription(
            Skeleton, 'skeleton', received.append,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + 30.0
        while not received and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        assert received, 'no Skeleton arrived from the other process within 30 s'
        assert_skeletons_equal(received[0], sample_skeleton())
        node.destroy_node()
    finally:
        rclpy.shutdown()
        publisher.terminate()
        publisher.wait(timeout=10)


def test_bag_round_trip_with_the_packages_own_definitions(tmp_path):
    store = typestore()
    expected = sample_skeleton()
    bag_path = tmp_path / 'skeletons'
    with Writer(bag_path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection('/skeleton', 'kinhand_msgs/msg/Skeleton',
                                           typestore=store)
        for frame in range(3):
            data = serialize_message(expected)
            writer.write(connection, 1234 * 10**9 + 5678 + frame, data)
    with Reader(bag_path) as reader:
        messages = list(reader.messages())
    assert len(messages) == 3
    for connection, _, raw in messages:
        assert connection.msgtype == 'kinhand_msgs/msg/Skeleton'
        assert_skeletons_equal(deserialize_message(raw, Skeleton), expected)
        # rosbags' own decoder, from the .msg files, agrees with rclpy's.
        decoded = store.deserialize_cdr(raw, connection.msgtype)
        positions = np.array([[j.position.x, j.position.y, j.position.z] for j in decoded.joints])
        assert np.allclose(positions[:, 2], 1.0 + np.arange(25) * 0.03)
        assert decoded.body_id == expected.body_id
