"""Tests of core/pose_bend.py: a frozen wrist drawn toward the nearest upper-arm pose's bend."""

import numpy as np
import pytest

from kinhand_ros.core import kinematics
from kinhand_ros.core.inferred_wrist import FROZEN, WristMemory
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.pose_bend import _POSE_WEIGHT, PoseBends, toward_pose_bend
from kinhand_ros.core.types import BodySkeleton, JointEstimate, Method

ARM = ARMS[Side.LEFT]
ELBOW = np.array([0.2, 0.0, 2.0])
FOREARM_M = 0.25


def frame(toward):
    """The upper-arm frame of a left upper arm from the shoulder ``toward`` the elbow."""
    toward = np.asarray(toward, dtype=np.float64)
    return kinematics.upper_arm_frame(ELBOW - 0.3 * toward / np.linalg.norm(toward), ELBOW,
                                      np.eye(3))


def skeleton(elbow_state=TrackingState.TRACKED):
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 2.0
    positions[ARM.elbow] = ELBOW
    states = np.full(JOINT_COUNT, int(TrackingState.TRACKED), dtype=np.uint8)
    states[ARM.wrist] = int(TrackingState.INFERRED)
    states[ARM.elbow] = int(elbow_state)
    return BodySkeleton(1, positions, states)


HANGING, RAISED = frame([0.0, 1.0, 0.0]), frame([1.0, 0.0, 0.0])
BENT_UP, STRAIGHT = np.array([0.0, 0.6, -0.8]), np.array([1.0, 0.0, 0.0])


def bends_of(*poses):
    bends = PoseBends()
    for upper, local in poses:
        bends.add(upper, local)
    return bends


def test_the_bend_of_the_nearest_upper_arm_pose_is_taken():
    bends = bends_of(*[(HANGING, BENT_UP)] * 5, *[(RAISED, STRAIGHT)] * 5)
    np.testing.assert_allclose(bends.nearest_bend(HANGING), BENT_UP, atol=1e-12)
    np.testing.assert_allclose(bends.nearest_bend(RAISED), STRAIGHT, atol=1e-12)
    assert PoseBends().nearest_bend(HANGING) is None


def test_only_the_last_poses_are_remembered():
    bends = bends_of(*[(HANGING, BENT_UP)] * 5, *[(RAISED, STRAIGHT)] * 5)
    small = PoseBends(capacity=3)
    for upper, local in [(HANGING, BENT_UP)] * 5 + [(RAISED, STRAIGHT)] * 5:
        small.add(upper, local)
    assert len(small) == 3 and len(bends) == 10
    np.testing.assert_allclose(small.nearest_bend(HANGING), STRAIGHT, atol=1e-12)


def test_a_frozen_wrist_is_drawn_toward_the_pose_bend():
    bends = bends_of(*[(HANGING, BENT_UP)] * 5)
    frozen = JointEstimate(ELBOW + np.array([0.0, 0.25, 0.0]), Method.KINEMATICS, FROZEN)
    drawn = toward_pose_bend(frozen, skeleton(), ARM, bends, HANGING, FOREARM_M, FROZEN)
    bent = kinematics.wrist_from_local(ELBOW, HANGING, BENT_UP, FOREARM_M)
    np.testing.assert_allclose(drawn.position, (1 - _POSE_WEIGHT) * frozen.position
                               + _POSE_WEIGHT * bent, atol=1e-12)
    assert drawn.reason == FROZEN and drawn.method == Method.KINEMATICS


@pytest.mark.parametrize('case', ['other_reason', 'inferred_elbow', 'no_length', 'no_pose'])
def test_only_a_frozen_wrist_from_a_tracked_elbow_is_drawn(case):
    bends = PoseBends() if case == 'no_pose' else bends_of((HANGING, BENT_UP))
    reason = 'frozen_guess_bend' if case == 'other_reason' else FROZEN
    wrist = JointEstimate(ELBOW + np.array([0.0, 0.25, 0.0]), Method.KINEMATICS, reason)
    body = skeleton(TrackingState.INFERRED if case == 'inferred_elbow'
                    else TrackingState.TRACKED)
    length = None if case == 'no_length' else FOREARM_M
    assert toward_pose_bend(wrist, body, ARM, bends, HANGING, length, FROZEN) is wrist


def test_the_wrist_memory_remembers_the_tracked_poses():
    memory = WristMemory()
    tracked = skeleton()
    tracked.states[ARM.wrist] = int(TrackingState.TRACKED)
    tracked.positions[ARM.wrist] = ELBOW + FOREARM_M * BENT_UP
    memory.observe(tracked, ARM, HANGING)
    assert len(memory.poses) == 1
    np.testing.assert_allclose(HANGING.T @ memory.poses.nearest_bend(HANGING), BENT_UP,
                               atol=1e-12)
