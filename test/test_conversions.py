"""conversions: Image, CameraInfo, Skeleton in; PointStamped, Skeleton, status, markers out."""

import dataclasses

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image
from visualization_msgs.msg import Marker

from kinhand_msgs.msg import CorrectionStatus, Skeleton
from kinhand_ros import conversions
from kinhand_ros.bag_types import typestore
from kinhand_ros.conversions import ConversionError, MarkerStyle
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Joint, Side, TrackingState
from kinhand_ros.core.types import (ArmResult, BodyResult, BodySkeleton, FrameResult,
                                    JointEstimate, Method)
from kinhand_ros.sim.bag import fixture_bag, read_frames


def image(array: np.ndarray, encoding: str, big_endian: bool = False, pad: int = 0) -> Image:
    """Build an Image from an array, optionally big-endian and with row padding."""
    height, width = array.shape
    dtype = array.dtype.newbyteorder('>' if big_endian else '<')
    rows = array.astype(dtype).view(np.uint8).reshape(height, -1)
    rows = np.hstack([rows, np.full((height, pad), 0xAB, np.uint8)])
    msg = Image(height=height, width=width, encoding=encoding, is_bigendian=int(big_endian),
                step=rows.shape[1])
    msg.data = rows.tobytes()
    return msg


def depth_mm(height=6, width=5):
    return (np.arange(height * width, dtype=np.uint16).reshape(height, width) * 37 + 500)


@pytest.mark.parametrize('big_endian', [False, True])
@pytest.mark.parametrize('pad', [0, 6])
def test_16uc1_honours_step_and_byte_order(big_endian, pad):
    expected = depth_mm()
    depth, unit = conversions.depth_to_array(image(expected, '16UC1', big_endian, pad))
    assert unit == 0.001 and depth.dtype == np.uint16 and depth.dtype.isnative
    np.testing.assert_array_equal(depth, expected)


@pytest.mark.parametrize('big_endian', [False, True])
def test_32fc1_non_finite_and_negative_become_no_reading(big_endian):
    expected = depth_mm().astype(np.float32) / 1000.0
    given = expected.copy()
    given[0, 0], given[1, 1], given[2, 2], given[3, 3] = np.nan, np.inf, -np.inf, -1.0
    depth, unit = conversions.depth_to_array(image(given, '32FC1', big_endian, pad=4))
    assert unit == 1.0 and depth.dtype == np.float32
    assert np.all(np.isfinite(depth))
    expected[0, 0] = expected[1, 1] = expected[2, 2] = expected[3, 3] = 0.0
    np.testing.assert_array_equal(depth, expected)


def test_rosbags_decoded_images_convert_like_rclpy_ones():
    store = typestore()
    msg = image(depth_mm(), '16UC1', pad=2)
    decoded = store.deserialize_cdr(bytes(serialize_message(msg)), 'sensor_msgs/msg/Image')
    assert isinstance(decoded.data, np.ndarray)
    np.testing.assert_array_equal(conversions.depth_to_array(decoded)[0], depth_mm())


def test_body_index_mono8():
    index = np.full((4, 3), 255, np.uint8)
    index[1:3, 1] = 2
    np.testing.assert_array_equal(conversions.body_index_to_array(image(index, 'mono8', pad=1)),
                                  index)


@pytest.mark.parametrize('mutate, code', [
    (lambda m: setattr(m, 'encoding', 'rgb8'), 'bad_encoding'),
    (lambda m: setattr(m, 'encoding', '8UC1'), 'bad_encoding'),
    (lambda m: setattr(m, 'width', 0), 'zero_size'),
    (lambda m: setattr(m, 'height', 0), 'zero_size'),
    (lambda m: setattr(m, 'step', 4), 'bad_step'),
    (lambda m: setattr(m, 'step', m.step + 2), 'size_mismatch'),
    (lambda m: setattr(m, 'data', bytes(7)), 'size_mismatch'),
    (lambda m: (setattr(m, 'height', 16000), setattr(m, 'width', 16000),
                setattr(m, 'step', 32000)), 'size_mismatch'),
    (lambda m: (setattr(m, 'height', 2**31), setattr(m, 'step', 10)), 'too_large'),
])
def test_malformed_images_are_refused_with_a_reason_code(mutate, code):
    msg = image(depth_mm(), '16UC1')
    mutate(msg)
    with pytest.raises(ConversionError) as error:
        conversions.depth_to_array(msg)
    assert error.value.code == code
    assert str(error.value)


def camera_info(k, width=512, height=424):
    return CameraInfo(width=width, height=height, k=[float(v) for v in k])


def test_camera_info_to_intrinsics_reads_k():
    intrinsics = conversions.camera_info_to_intrinsics(
        camera_info([366.0, 0, 250.5, 0, 367.0, 204.25, 0, 0, 1]))
    assert (intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy) == (
        366.0, 367.0, 250.5, 204.25)
    assert (intrinsics.width, intrinsics.height) == (512, 424)


@pytest.mark.parametrize('k, width', [([0.0] * 9, 512), ([366, 0, 250, 0, np.nan, 204, 0, 0, 1],
                                                        512), ([366, 0, 250, 0, 366, 204, 0, 0, 1],
                                                               0)])
def test_bad_camera_info_is_refused(k, width):
    with pytest.raises(ConversionError) as error:
        conversions.camera_info_to_intrinsics(camera_info(k, width=width))
    assert error.value.code == 'bad_camera_info'


def test_check_image_size_reports_both_sizes():
    intrinsics = conversions.camera_info_to_intrinsics(
        camera_info([366.0, 0, 250.5, 0, 367.0, 204.25, 0, 0, 1]))
    conversions.check_image_size(intrinsics, np.zeros((424, 512)))
    with pytest.raises(ConversionError, match='640x576.*512x424') as error:
        conversions.check_image_size(intrinsics, np.zeros((576, 640)))
    assert error.value.code == 'camera_info_size_mismatch'


def skeleton_msg(body_id=3) -> Skeleton:
    msg = Skeleton(body_id=body_id)
    for index, joint in enumerate(msg.joints):
        joint.position.x = 0.01 * index - 0.1
        joint.position.y = -0.02 * index
        joint.position.z = 1.5 + 0.001 * index
        joint.tracking_state = TrackingState.TRACKED
    return msg


def test_skeleton_to_body_round_trips_positions_and_states():
    msg = skeleton_msg(body_id=2**40 + 1)
    msg.joints[Joint.HAND_LEFT].tracking_state = TrackingState.INFERRED
    body, problems = conversions.skeleton_to_body(msg)
    assert problems == [] and body.body_id == 2**40 + 1
    assert body.positions.shape == (25, 3) and body.states.dtype == np.uint8
    assert body.positions[Joint.HEAD, 2] == pytest.approx(1.503)
    assert body.states[Joint.HAND_LEFT] == TrackingState.INFERRED


def test_skeleton_to_body_sanitises_corrupt_joints():
    msg = skeleton_msg()
    msg.joints[Joint.HAND_LEFT].position.x = float('nan')
    msg.joints[Joint.HAND_RIGHT].position.z = float('inf')
    msg.joints[Joint.WRIST_RIGHT].position.y = 1e9
    msg.joints[Joint.ELBOW_LEFT].position.z = -0.4
    msg.joints[Joint.HEAD].tracking_state = 7
    body, problems = conversions.skeleton_to_body(msg)
    assert set(problems) == {'nonfinite_joint', 'joint_behind_camera', 'bad_tracking_state'}
    assert np.all(np.isfinite(body.positions))
    for joint in (Joint.HAND_LEFT, Joint.HAND_RIGHT, Joint.WRIST_RIGHT):
        assert body.states[joint] == TrackingState.NOT_TRACKED
        assert np.all(body.positions[joint] == 0.0)
    assert body.states[Joint.ELBOW_LEFT] == TrackingState.NOT_TRACKED
    assert body.states[Joint.HEAD] == TrackingState.NOT_TRACKED
    assert body.states[Joint.SPINE_MID] == TrackingState.TRACKED


def test_all_not_tracked_is_reported():
    msg = skeleton_msg()
    for joint in msg.joints:
        joint.tracking_state = TrackingState.NOT_TRACKED
    assert conversions.skeleton_to_body(msg)[1] == ['no_tracked_joint']


def body_result(raw: BodySkeleton, hand_left=(0.3, 0.1, 1.2), wrist_method=Method.KINEMATICS,
                hand_method=Method.DEPTH_CENTROID) -> BodyResult:
    positions = raw.positions.copy()
    methods = np.zeros(JOINT_COUNT, np.uint8)
    positions[Joint.HAND_LEFT] = hand_left
    positions[Joint.WRIST_LEFT] = (0.25, 0.05, 1.25)
    methods[Joint.HAND_LEFT], methods[Joint.WRIST_LEFT] = hand_method, wrist_method
    arms = {Side.LEFT: ArmResult(
        Side.LEFT, JointEstimate(positions[Joint.WRIST_LEFT], wrist_method, 'wrist_note'),
        JointEstimate(positions[Joint.HAND_LEFT], hand_method, ''), swing_table_size=12,
        hand_pixel_count=340)}
    return BodyResult(raw.body_id, positions, raw.states.copy(), methods, arms)


def test_skeleton_message_replaces_corrected_joints_and_passes_the_rest():
    raw, _ = conversions.skeleton_to_body(skeleton_msg())
    result = body_result(raw)
    header = conversions.make_header(1_700_000_000_123_456_789, 'depth_optical')
    msg = conversions.skeleton_message(header, result, raw)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_700_000_000, 123_456_789)
    assert msg.header.frame_id == 'depth_optical' and msg.body_id == raw.body_id
    hand = msg.joints[Joint.HAND_LEFT].position
    assert (hand.x, hand.y, hand.z) == (0.3, 0.1, 1.2)
    head = msg.joints[Joint.HEAD].position
    assert (head.x, head.y, head.z) == tuple(raw.positions[Joint.HEAD])
    assert [j.tracking_state for j in msg.joints] == list(raw.states)


def test_skeleton_message_never_publishes_non_finite_values():
    raw, _ = conversions.skeleton_to_body(skeleton_msg())
    result = body_result(raw, hand_left=(np.nan, 0.0, 1.0))
    msg = conversions.skeleton_message(conversions.make_header(0, 'f'), result, raw)
    hand = msg.joints[Joint.HAND_LEFT].position
    assert (hand.x, hand.y, hand.z) == tuple(raw.positions[Joint.HAND_LEFT])


def test_status_message_carries_methods_reasons_and_sizes():
    raw, _ = conversions.skeleton_to_body(skeleton_msg())
    msg = conversions.status_message(conversions.make_header(5, 'f'), body_result(raw))
    assert isinstance(msg, CorrectionStatus) and msg.body_id == raw.body_id
    assert msg.methods[Joint.HAND_LEFT] == CorrectionStatus.DEPTH_CENTROID
    assert msg.methods[Joint.WRIST_LEFT] == CorrectionStatus.KINEMATICS
    assert msg.methods[Joint.HEAD] == CorrectionStatus.PASSED_THROUGH
    assert msg.reasons[Joint.WRIST_LEFT] == 'wrist_note'
    assert (msg.swing_table_size_left, msg.hand_pixels_left) == (12, 340)
    assert (msg.swing_table_size_right, msg.hand_pixels_right) == (0, 0)


def test_status_constants_equal_the_core_method_codes():
    for method in Method:
        assert getattr(CorrectionStatus, method.name) == method.value


def test_point_messages_skip_failed_and_non_finite_estimates():
    raw, _ = conversions.skeleton_to_body(skeleton_msg())
    header = conversions.make_header(5, 'f')
    points = conversions.point_messages(header, body_result(raw))
    assert set(points) == {'hand_left', 'wrist_left'}
    assert points['hand_left'].point.x == 0.3 and points['hand_left'].header.frame_id == 'f'
    failed = body_result(raw, wrist_method=Method.FAILED, hand_left=(np.inf, 0, 1))
    assert conversions.point_messages(header, failed) == {}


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


def bodies_at(depths, ids):
    bodies = []
    for depth, body_id in zip(depths, ids):
        msg = skeleton_msg(body_id)
        for joint in msg.joints:
            joint.position.z = depth
        bodies.append(conversions.skeleton_to_body(msg)[0])
    return bodies


@pytest.mark.parametrize('policy, expected', [
    ('closest', 1), ('first', 0), ('largest_id', 2), ('smallest_id', 1), ('most_tracked', 0)])
def test_select_primary_body(policy, expected):
    bodies = bodies_at([2.0, 1.2, 3.0], [5, 1, 9])
    assert conversions.select_primary_body(bodies, policy) == expected
    assert conversions.select_primary_body([], policy) is None


def test_closest_ignores_untracked_spines():
    bodies = bodies_at([2.0, 1.2], [5, 1])
    bodies[1].states[:] = TrackingState.NOT_TRACKED
    assert conversions.select_primary_body(bodies, 'closest') == 0


def test_marker_array_has_stable_ids_namespaces_colours_and_lifetimes():
    raw, _ = conversions.skeleton_to_body(skeleton_msg(body_id=4))
    frame = FrameResult(7, (body_result(raw),))
    style = MarkerStyle(lifetime_s=0.25, raw_colour='red', corrected_colour='green')
    header = conversions.make_header(7, 'f')
    first = conversions.marker_array(header, frame, {4: raw}, style)
    second = conversions.marker_array(header, frame, {4: raw}, style)
    ids = [(m.ns, m.id) for m in first.markers]
    assert ids == [(m.ns, m.id) for m in second.markers]
    assert len(set(ids)) == len(ids) == 5
    assert {m.ns for m in first.markers} == {'body_4'}
    spheres = [m for m in first.markers if m.type == Marker.SPHERE]
    strips = [m for m in first.markers if m.type == Marker.LINE_STRIP]
    assert len(spheres) == 4 and len(strips) == 1 and len(strips[0].points) == 3
    assert {(m.color.r, m.color.g) for m in spheres} == {(0.9, 0.1), (0.1, 0.8)}
    assert all(m.lifetime.sec == 0 and m.lifetime.nanosec == 250_000_000
               for m in first.markers)
    assert all(m.header.stamp.nanosec == 7 for m in first.markers)
    corrected_hand = [m for m in spheres if m.id == conversions.CORRECTED_HAND][0]
    assert corrected_hand.pose.position.x == 0.3


def test_arm_chains_match_the_marker_slots():
    assert ARMS[Side.LEFT].hand == Joint.HAND_LEFT
    assert conversions.MARKER_SIDE_OFFSET[Side.RIGHT] > conversions.ARM_SEGMENT


def test_state_json_round_trips():
    state = {'version': 1, 'bodies': {'7': {'left': {'table': {'bins': 90, 'entries': []}}}}}
    assert conversions.state_from_json(conversions.state_to_json(state), 1) == state


@pytest.mark.parametrize('text, words', [
    ('{ not json', 'not JSON'),
    ('[1, 2]', 'not a kinhand_ros.swing_tables file'),
    ('{"format": "someone.else", "state": {}}', 'not a kinhand_ros.swing_tables file'),
    ('{"format": "kinhand_ros.swing_tables", "state": {"version": 999}}', 'state version 999'),
    ('{"format": "kinhand_ros.swing_tables", "state": 5}', 'state version None'),
])
def test_corrupt_or_foreign_state_files_are_refused(text, words):
    with pytest.raises(ConversionError, match=words) as error:
        conversions.state_from_json(text, 1)
    assert error.value.code == 'bad_state_file'


def test_repaired_depth_problems_are_reported():
    metres = depth_mm().astype(np.float32) / 1000.0
    metres[0, 0] = np.nan
    assert conversions.depth_with_problems(image(metres, '32FC1'))[2] == ['depth_nonfinite']
    zeros = np.zeros((6, 5), np.uint16)
    assert conversions.depth_with_problems(image(zeros, '16UC1'))[2] == ['depth_all_zero']
    assert conversions.depth_with_problems(image(depth_mm(), '16UC1'))[2] == []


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
