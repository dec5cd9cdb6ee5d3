"""conversions.skeletons: Skeleton messages to sanitised BodySkeletons, the primary body."""

import numpy as np
import pytest
from hypothesis import given
from rclpy.serialization import serialize_message

from kinhand_ros import conversions
from kinhand_ros.core.joints import JOINT_COUNT, Joint, TrackingState

from .messages import FUZZ, good_skeleton, skeleton_msg, skeletons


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


# Property-based.

@FUZZ
@given(skeletons())
def test_a_skeleton_is_sanitised_to_finite_positions_and_known_states(msg):
    body, problems = conversions.skeleton_to_body(msg)
    assert body.positions.shape == (JOINT_COUNT, 3) and body.states.shape == (JOINT_COUNT,)
    assert np.all(np.isfinite(body.positions))
    assert set(np.unique(body.states)) <= {0, 1, 2}
    seen = body.states != TrackingState.NOT_TRACKED
    assert np.all(body.positions[seen, 2] > 0)
    assert np.all(np.abs(body.positions) <= conversions.MAX_JOINT_COORDINATE_M)
    assert len(problems) == len(set(problems))
    if not seen.any():
        assert 'no_tracked_joint' in problems


def test_every_joint_not_tracked_is_reported():
    msg = good_skeleton()
    for joint in msg.joints:
        joint.tracking_state = TrackingState.NOT_TRACKED
    _, problems = conversions.skeleton_to_body(msg)
    assert problems == ['no_tracked_joint']


@FUZZ
@given(skeletons())
def test_a_serialized_skeleton_converts_exactly_as_its_message(msg):
    # The CDR reader's clean-body shortcut must give the very body and problems the full
    # sanitising path gives the rclpy message.
    from_cdr = conversions.skeleton_from_cdr(bytes(serialize_message(msg)))
    assert isinstance(from_cdr, conversions.CdrSkeleton)
    body, problems = conversions.skeleton_to_body(from_cdr)
    expected, expected_problems = conversions.skeleton_to_body(msg)
    assert problems == expected_problems and body.body_id == expected.body_id
    np.testing.assert_array_equal(body.positions, expected.positions)
    np.testing.assert_array_equal(body.states, expected.states)
    assert body.states.dtype == np.uint8 and body.positions.dtype == np.float64
    assert body.positions.flags.writeable and body.states.flags.writeable


def test_a_clean_serialized_skeleton_gets_arrays_of_its_own():
    from_cdr = conversions.skeleton_from_cdr(bytes(serialize_message(good_skeleton())))
    body, problems = conversions.skeleton_to_body(from_cdr)
    assert problems == []
    assert not np.shares_memory(body.positions, from_cdr.positions)
    assert not np.shares_memory(body.states, from_cdr.states)


def _untracked(msg):
    for joint in msg.joints:
        joint.tracking_state = TrackingState.NOT_TRACKED


@pytest.mark.parametrize('spoil', [
    lambda m: setattr(m.joints[Joint.ELBOW_LEFT].position, 'z', 0.0),
    lambda m: setattr(m.joints[Joint.ELBOW_LEFT].position, 'z', -0.4),
    lambda m: setattr(m.joints[Joint.HAND_LEFT].position, 'x', float('nan')),
    lambda m: setattr(m.joints[Joint.HAND_LEFT].position, 'y', float('-inf')),
    lambda m: setattr(m.joints[Joint.HAND_LEFT].position, 'y', 1e9),
    lambda m: setattr(m.joints[Joint.HEAD], 'tracking_state', 7),
    _untracked])
def test_each_repair_of_a_serialized_skeleton_is_made_as_for_its_message(spoil):
    msg = good_skeleton()
    spoil(msg)
    from_cdr = conversions.skeleton_from_cdr(bytes(serialize_message(msg)))
    body, problems = conversions.skeleton_to_body(from_cdr)
    expected, expected_problems = conversions.skeleton_to_body(msg)
    assert problems == expected_problems != []
    np.testing.assert_array_equal(body.positions, expected.positions)
    np.testing.assert_array_equal(body.states, expected.states)
