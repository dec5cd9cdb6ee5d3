"""Tests of core/arm_reach.py: a lost hand beyond the arm's reach from its TRACKED elbow."""

import numpy as np

from kinhand_ros.core.arm_reach import FROZEN as FROZEN_REASON, PREDICTED, REASON, within_reach
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

CHAIN = ARMS[Side.RIGHT]
ELBOW = np.array([0.2, 0.0, 2.0])
# The corrected wrist, a forearm (0.24 m) below the elbow.
WRIST = ELBOW + [0.0, 0.24, 0.0]
# Forearm plus hand: the farthest a hand lies from its elbow.
REACH_M = 0.24 + 0.22
OFFSET_M = 0.07
# The tracker's guess, frozen where the arm was: 0.55 m from the elbow.
FROZEN = ELBOW + [0.0, 0.55, 0.0]


def skeleton(hand_state: int = TrackingState.INFERRED,
             elbow_state: int = TrackingState.TRACKED) -> BodySkeleton:
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 2.0
    positions[CHAIN.elbow], positions[CHAIN.wrist] = ELBOW, WRIST
    positions[CHAIN.hand] = FROZEN
    states = np.full(JOINT_COUNT, TrackingState.TRACKED, dtype=np.uint8)
    states[CHAIN.hand], states[CHAIN.wrist], states[CHAIN.elbow] = (
        hand_state, TrackingState.INFERRED, elbow_state)
    return BodySkeleton(1, positions, states)


def result(hand: np.ndarray, method: Method = Method.TRACKER_FALLBACK,
           wrist_reason: str = 'frozen_guess') -> ArmResult:
    return ArmResult(Side.RIGHT, JointEstimate(WRIST.copy(), Method.KINEMATICS, wrist_reason),
                     JointEstimate(np.asarray(hand, np.float64), method, 'hand_too_few_pixels'))


def run(arm: ArmResult, body: BodySkeleton = None, predicted=None) -> ArmResult:
    body = body or skeleton()
    return within_reach(arm, body, CHAIN, np.ones(JOINT_COUNT, bool), REACH_M, OFFSET_M,
                        predicted)


def test_a_hand_out_of_reach_is_the_kinematic_hand_at_the_corrected_wrist():
    placed = run(result(FROZEN))
    assert placed.hand.method == Method.KINEMATICS and placed.hand.reason == REASON
    np.testing.assert_allclose(placed.hand.position, WRIST + [0.0, OFFSET_M, 0.0])
    assert placed.wrist.reason == 'frozen_guess'


def test_a_prediction_within_reach_is_taken_first():
    predicted = ELBOW + [0.05, 0.3, 0.0]
    placed = run(result(FROZEN), predicted=predicted)
    assert placed.hand.reason == PREDICTED
    np.testing.assert_array_equal(placed.hand.position, predicted)


def test_a_prediction_out_of_reach_is_not():
    placed = run(result(FROZEN), predicted=FROZEN + [0.0, 0.01, 0.0])
    assert placed.hand.reason == REASON


def test_the_offset_never_carries_the_hand_beyond_reach():
    placed = within_reach(result(FROZEN), skeleton(), CHAIN, np.ones(JOINT_COUNT, bool),
                          0.27, OFFSET_M, None)
    assert np.linalg.norm(placed.hand.position - ELBOW) <= 0.27 + 1e-9


def test_a_hand_within_reach_is_kept():
    hand = ELBOW + [0.0, REACH_M - 0.01, 0.0]
    arm = result(hand, Method.DEPTH_CENTROID)
    assert run(arm) is arm


def test_tracked_hands_and_untracked_elbows_are_left_alone():
    arm = result(FROZEN)
    assert run(arm, skeleton(hand_state=TrackingState.TRACKED)) is arm
    assert run(arm, skeleton(elbow_state=TrackingState.INFERRED)) is arm


def test_a_frozen_guess_passed_on_within_reach_is_the_kinematic_hand_at_the_wrist():
    guess = ELBOW + [0.0, 0.35, 0.0]
    predicted = ELBOW + [0.05, 0.3, 0.0]
    for reason in ('frozen_guess', 'frozen_guess_carried'):
        placed = run(result(guess, wrist_reason=reason), predicted=predicted)
        assert placed.hand.method == Method.KINEMATICS and placed.hand.reason == FROZEN_REASON
        np.testing.assert_allclose(placed.hand.position, WRIST + [0.0, OFFSET_M, 0.0])


def test_a_guess_passed_on_within_reach_and_not_frozen_is_kept():
    guess = ELBOW + [0.0, 0.35, 0.0]
    arm = result(guess, wrist_reason='tracker_wrist_unpulled')
    assert run(arm) is arm
    arm = result(guess, Method.DEPTH_CENTROID)
    assert run(arm) is arm
