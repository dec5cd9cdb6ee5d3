"""Tests of core/hand_ahead_of_elbow.py: a hand put back at the wrist, found ahead of the elbow."""

import numpy as np

from kinhand_ros.core.arm_reach import FROZEN, REASON as OUT_OF_REACH
from kinhand_ros.core.hand_ahead_of_elbow import (AHEAD_M, REASON, hand_ahead_of_elbow,
                                                  toward_camera)
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

CHAIN = ARMS[Side.LEFT]
ELBOW = np.array([0.0, 0.0, 2.5])
WRIST = ELBOW + [0.0, 0.22, 0.0]
# The hand seen end-on: a forearm and half a hand nearer the camera than the elbow.
HAND = ELBOW - [0.0, 0.0, 0.27]


def skeleton(elbow_state: int = TrackingState.TRACKED) -> BodySkeleton:
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 2.6
    positions[CHAIN.elbow], positions[CHAIN.wrist] = ELBOW, WRIST
    states = np.full(JOINT_COUNT, TrackingState.TRACKED, dtype=np.uint8)
    states[CHAIN.hand] = states[CHAIN.wrist] = TrackingState.INFERRED
    states[CHAIN.elbow] = elbow_state
    return BodySkeleton(1, positions, states)


def result(reason: str = OUT_OF_REACH) -> ArmResult:
    return ArmResult(Side.LEFT, JointEstimate(WRIST.copy(), Method.KINEMATICS, 'frozen_guess'),
                     JointEstimate(WRIST + [0.0, 0.07, 0.0], Method.KINEMATICS, reason))


class Cuts:
    """A cut that finds HAND where cut from ahead of the elbow toward the camera."""

    def __init__(self, found: bool = True):
        self.found, self.calls = found, []

    def __call__(self, wrist, direction):
        self.calls.append((np.asarray(wrist), np.asarray(direction)))
        return HandCut(HAND.copy(), 60, 0.08) if self.found else None


def test_toward_camera_points_from_the_elbow_at_the_origin():
    np.testing.assert_allclose(toward_camera(ELBOW), [0.0, 0.0, -1.0])
    assert toward_camera(np.zeros(3)) is None


def test_a_hand_put_back_out_of_reach_is_the_cut_ahead_of_the_elbow():
    cuts = Cuts()
    moved = hand_ahead_of_elbow(result(), skeleton(), CHAIN, cuts)
    assert moved.hand.reason == REASON and moved.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_array_equal(moved.hand.position, HAND)
    assert moved.hand_pixel_count == 60 and moved.wrist.reason == 'frozen_guess'
    wrist, direction = cuts.calls[0]
    np.testing.assert_allclose(wrist, ELBOW - [0.0, 0.0, AHEAD_M])
    np.testing.assert_allclose(direction, [0.0, 0.0, -1.0])


def test_a_frozen_guess_put_back_at_the_wrist_is_cut_too():
    assert hand_ahead_of_elbow(result(FROZEN), skeleton(), CHAIN, Cuts()).hand.reason == REASON


def test_no_hand_ahead_of_the_elbow_keeps_the_hand_put_back():
    kept = hand_ahead_of_elbow(result(), skeleton(), CHAIN, Cuts(found=False))
    assert kept.hand.reason == OUT_OF_REACH


def test_other_hands_and_an_untracked_elbow_are_left_alone():
    cuts = Cuts()
    assert hand_ahead_of_elbow(result('arm_end'), skeleton(), CHAIN, cuts).hand.reason == 'arm_end'
    kept = hand_ahead_of_elbow(result(), skeleton(TrackingState.INFERRED), CHAIN, cuts)
    assert kept.hand.reason == OUT_OF_REACH and not cuts.calls
