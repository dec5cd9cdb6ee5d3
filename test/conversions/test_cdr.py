"""conversions.cdr: serialized inputs decode like rclpy's messages, serialized outputs are
byte for byte the messages rclpy would serialize."""

import dataclasses

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo

from kinhand_msgs.msg import CorrectionStatus, Skeleton
from kinhand_ros import conversions
from kinhand_ros.bag_types import typestore
from kinhand_ros.conversions import ConversionError
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.joints import ARMS, Joint, Side, TrackingState
from kinhand_ros.core.types import JointEstimate, Method
from kinhand_ros.sim.bag import fixture_bag, read_frames

from .messages import body_result, depth_mm, image, skeleton_msg


def serialized(msg, msgtype: str, little_endian: bool) -> bytes:
    """CDR bytes of an rclpy message: rclpy's own (little-endian) or rosbags' big-endian."""
    raw = bytes(serialize_message(msg))
    if little_endian:
        return raw
    store = typestore()
    return bytes(store.serialize_cdr(store.deserialize_cdr(raw, msgtype), msgtype,
                                     little_endian=False))


@pytest.mark.parametrize('little_endian', [True, False])
def test_serialized_skeletons_decode_like_rclpy_messages(little_endian):
    msg = skeleton_msg(body_id=2**40 + 1)
    msg.header = conversions.make_header(1_700_000_000_123_456_789, 'depth_optical')
    msg.joints[Joint.HAND_LEFT].position.x = float('nan')
    msg.joints[Joint.ELBOW_LEFT].position.z = -0.4
    msg.joints[Joint.HEAD].tracking_state = 7
    msg.joints[Joint.KNEE_LEFT].tracking_state = TrackingState.INFERRED
    decoded = conversions.skeleton_from_cdr(
        serialized(msg, 'kinhand_msgs/msg/Skeleton', little_endian))
    assert isinstance(decoded, conversions.CdrSkeleton)
    assert conversions.stamp_to_ns(decoded.header.stamp) == 1_700_000_000_123_456_789
    assert decoded.header.frame_id == 'depth_optical' and decoded.body_id == 2**40 + 1
    body, problems = conversions.skeleton_to_body(decoded)
    expected, expected_problems = conversions.skeleton_to_body(msg)
    assert problems == expected_problems and body.body_id == expected.body_id
    assert np.array_equal(body.positions, expected.positions)
    assert np.array_equal(body.states, expected.states) and body.states.dtype == np.uint8
    # The decoded message is left as it was (the synchronizer may hand it out twice).
    assert np.isnan(decoded.positions[Joint.HAND_LEFT, 0]) and decoded.states[Joint.HEAD] == 7


@pytest.mark.parametrize('little_endian', [True, False])
@pytest.mark.parametrize('msg, encodings', [
    (image(depth_mm(), '16UC1', big_endian=True, pad=6), conversions.DEPTH_ENCODINGS),
    (image(np.array([[0.5, np.nan], [-1.0, 2.0]], np.float32), '32FC1'),
     conversions.DEPTH_ENCODINGS),
    (image(np.arange(12, dtype=np.uint8).reshape(3, 4), 'mono8', pad=3),
     conversions.BODY_INDEX_ENCODINGS),
    (image(depth_mm(), 'bgr8'), conversions.DEPTH_ENCODINGS)])
def test_serialized_images_decode_like_rclpy_messages(little_endian, msg, encodings):
    msg.header = conversions.make_header(42, 'camera_ü')
    decoded = conversions.image_from_cdr(serialized(msg, 'sensor_msgs/msg/Image', little_endian))
    assert isinstance(decoded, conversions.CdrImage)
    assert decoded.header.frame_id == 'camera_ü' and decoded.header.stamp.nanosec == 42
    try:
        expected = conversions.image_to_array(msg, encodings)
    except ConversionError as error:
        with pytest.raises(ConversionError) as raised:
            conversions.image_to_array(decoded, encodings)
        assert raised.value.code == error.code and str(raised.value) == str(error)
        return
    array, unit = conversions.image_to_array(decoded, encodings)
    assert unit == expected[1] and array.dtype == expected[0].dtype
    assert np.array_equal(array, expected[0], equal_nan=True)


@pytest.mark.parametrize('little_endian', [True, False])
@pytest.mark.parametrize('distortion', [[], [0.1, -0.2, 0.0, 0.001, 0.3], [0.5] * 8])
def test_serialized_camera_info_decodes_like_the_rclpy_message(little_endian, distortion):
    msg = CameraInfo(width=512, height=424, distortion_model='rational_polynomial',
                     d=distortion)
    msg.header = conversions.make_header(7, 'depth_optical')
    msg.k = [365.5, 0.0, 254.9, 0.0, 366.25, 205.4, 0.0, 0.0, 1.0]
    raw = serialized(msg, 'sensor_msgs/msg/CameraInfo', little_endian)
    decoded = conversions.camera_info_from_cdr(raw)
    assert isinstance(decoded, conversions.CdrCameraInfo)
    assert (decoded.width, decoded.height, decoded.header.frame_id) == (512, 424,
                                                                        'depth_optical')
    assert (conversions.camera_info_to_intrinsics(decoded)
            == conversions.camera_info_to_intrinsics(msg))


def test_a_repeated_camera_info_is_recognised_whatever_its_stamp():
    msg = CameraInfo(width=512, height=424)
    msg.k = [365.5, 0.0, 254.9, 0.0, 366.25, 205.4, 0.0, 0.0, 1.0]
    keys = []
    for stamp_ns, width in ((1, 512), (2_000_000_123, 512), (3, 640)):
        msg.header = conversions.make_header(stamp_ns, 'depth_optical')
        msg.width = width
        keys.append(conversions.cdr_without_stamp(bytes(serialize_message(msg))))
    assert keys[0] == keys[1] != keys[2]
    assert conversions.cdr_without_stamp(b'\x00\x07' + bytes(10)) is None


def test_unreadable_serialized_inputs_are_left_to_rclpy():
    skeleton = bytes(serialize_message(skeleton_msg()))
    depth = bytes(serialize_message(image(depth_mm(), '16UC1')))
    for decode, raw in ((conversions.skeleton_from_cdr, skeleton),
                        (conversions.image_from_cdr, depth)):
        with pytest.raises(Exception, match='deserialize'):
            decode(raw[:-40])


@pytest.mark.parametrize('frame_id', ['', 'a', 'abc', 'abcd', 'depth_camera_optical_frame',
                                      'kamera_ü'])
def test_serialized_outputs_are_the_rclpy_messages(frame_id):
    raw, _ = conversions.skeleton_to_body(skeleton_msg(body_id=2**40 + 1))
    header = conversions.make_header(1_700_000_000_123_456_789, frame_id)
    prefix = conversions.cdr_header(header)
    for result in (body_result(raw), body_result(raw, hand_left=(np.nan, 0.0, 1.0))):
        points = conversions.point_messages(header, result)
        payloads = {topic: conversions.point_payload(prefix, position)
                    for topic, position in conversions.publishable_points(result).items()}
        assert list(payloads) == list(points) and points
        for topic, point in points.items():
            assert deserialize_message(payloads[topic], PointStamped) == point
        assert deserialize_message(conversions.skeleton_payload(prefix, result, raw),
                                   Skeleton) == conversions.skeleton_message(header, result, raw)


@pytest.mark.parametrize('hand_left, hand_method', [
    ((0.3, 0.1, 1.2), Method.DEPTH_CENTROID), ((np.nan, 0.0, 1.0), Method.DEPTH_CENTROID),
    ((0.0, np.inf, 1.0), Method.KINEMATICS), ((0.3, 0.1, 1.2), Method.FAILED)])
def test_the_point_payloads_in_one_pass_are_the_publishable_points(hand_left, hand_method):
    raw, _ = conversions.skeleton_to_body(skeleton_msg(body_id=3))
    result = body_result(raw, hand_left=hand_left, hand_method=hand_method)
    for frame_id in ('', 'kinect2_ir_optical_frame'):
        prefix = conversions.cdr_header_of(1_700_000_000_123_456_789, frame_id)
        expected = [(topic, conversions.point_payload(prefix, position)) for topic, position
                    in conversions.publishable_points(result).items()]
        assert conversions.point_payloads_of(prefix, result) == expected
        assert [topic for topic, _ in expected] == (
            ['wrist_left'] if not np.isfinite(hand_left).all() or hand_method == Method.FAILED
            else ['hand_left', 'wrist_left'])


@pytest.mark.parametrize('stamp_ns, frame_id', [(0, ''), (1_700_000_000_123_456_789, 'kinect2_ir'),
                                                (2**31 * 10**9 - 1, 'a' * 7), (5, 'kamera_\u00fc')])
def test_the_header_prefix_from_a_stamp_is_the_headers(stamp_ns, frame_id):
    header = conversions.make_header(stamp_ns, frame_id)
    prefix = conversions.cdr_header_of(stamp_ns, frame_id)
    assert prefix == conversions.cdr_header(header)
    point = deserialize_message(conversions.point_payload(prefix, np.array([1.0, 2.0, 3.0])),
                                PointStamped)
    assert point.header == header and (point.point.x, point.point.z) == (1.0, 3.0)


def _edge_cases(body):
    """Variants of one body's result that exercise every branch of the output messages."""
    nan_rows = body.positions.copy()
    nan_rows[[ARMS[Side.LEFT].hand, 3]] = np.nan
    yield body
    yield dataclasses.replace(body, positions=nan_rows)
    yield dataclasses.replace(body, positions=np.zeros((3, 3)))
    yield dataclasses.replace(body, methods=np.zeros(3, np.uint8))
    yield dataclasses.replace(body, arms={})
    yield dataclasses.replace(body, body_id=2**64 - 1)
    left, right = body.arms.get(Side.LEFT), body.arms.get(Side.RIGHT)
    if left is None or right is None:
        return
    failed = JointEstimate(np.full(3, np.nan), Method.FAILED, 'no_elbow')
    yield dataclasses.replace(body, arms={Side.RIGHT: right})
    yield dataclasses.replace(body, arms={
        Side.RIGHT: dataclasses.replace(right, hand=failed, swing_table_size=2**32 - 1),
        Side.LEFT: dataclasses.replace(left, wrist=dataclasses.replace(
            left.wrist, reason='r\u00e9sum\u00e9'), hand_pixel_count=0)})


@pytest.mark.parametrize('stamp_ns, frame_id', [(1_700_000_000_123_456_789, 'kinect2_ir'),
                                                (0, ''), (2**31 * 10**9 - 1, 'a' * 7)])
def test_every_payload_of_real_results_and_edge_cases_equals_the_rclpy_message(stamp_ns, frame_id):
    corrector = HandCorrector()
    header = conversions.make_header(stamp_ns, frame_id)
    header_cdr = conversions.cdr_header(header)
    checked = 0
    for frame in read_frames(fixture_bag('two_bodies_short')):
        raws = {body.body_id: body for body in frame.skeletons}
        for body in corrector.process(frame).bodies:
            raw = raws[body.body_id]
            for result in _edge_cases(body):
                pairs = [(conversions.skeleton_payload(header_cdr, result, raw),
                          conversions.skeleton_message(header, result, raw), Skeleton),
                         (conversions.status_payload(header_cdr, result),
                          conversions.status_message(header, result), CorrectionStatus)]
                points = conversions.point_messages(header, result)
                ours = conversions.publishable_points(result)
                assert list(ours) == list(points)
                pairs += [(conversions.point_payload(header_cdr, position), points[name],
                           PointStamped) for name, position in ours.items()]
                for data, message, message_type in pairs:
                    assert deserialize_message(data, message_type) == message
                    assert len(data) == len(serialize_message(message))
                    checked += 1
    assert checked > 1000
