"""conversions.outputs: PointStamped, corrected Skeleton, status and markers out."""

import numpy as np
from visualization_msgs.msg import Marker

from kinhand_msgs.msg import CorrectionStatus
from kinhand_ros import conversions
from kinhand_ros.conversions import MarkerStyle
from kinhand_ros.core.joints import ARMS, Joint, Side
from kinhand_ros.core.types import FrameResult, Method

from .messages import body_result, skeleton_msg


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
