"""Tests of core/pulled_hand_direction.py: the hand's direction of a guess pulled toward the hip."""

from dataclasses import replace

import numpy as np

from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.pulled_hand_direction import (MAX_GUESS_GAP_M, MIN_GUESS_GAP_M, REASON,
                                                    cut_along_guess, hand_along_pulled_guess,
                                                    pulled_hand_direction)
from kinhand_ros.core.pulled_wrist import UNPULLED
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

ARM = ARMS[Side.LEFT]
HIP = np.array([-0.10, 0.45, 2.05])
WRIST = np.array([-0.45, -0.10, 1.90])
HAND = np.array([-0.48, -0.15, 1.87])     # bent up and toward the camera, off the forearm


def body(share: float, wrist_state=TrackingState.INFERRED,
         hand_state=TrackingState.INFERRED) -> BodySkeleton:
    """The arm's hand and wrist both pulled ``share`` of the way toward the hip."""
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 2.0
    positions[ARM.elbow] = [-0.20, 0.0, 2.0]
    positions[ARM.wrist] = WRIST + share * (HIP - WRIST)
    positions[ARM.hand] = HAND + share * (HIP - HAND)
    states = np.full(JOINT_COUNT, int(TrackingState.TRACKED), np.uint8)
    states[ARM.wrist], states[ARM.hand] = int(wrist_state), int(hand_state)
    return BodySkeleton(1, positions, states)


UNPULLED_WRIST = JointEstimate(WRIST, Method.KINEMATICS, UNPULLED)
USABLE = np.ones(JOINT_COUNT, bool)


def test_a_pulled_guess_keeps_the_true_hand_direction():
    true = (HAND - WRIST) / np.linalg.norm(HAND - WRIST)
    for share in (0.0, 0.3, 0.7):
        direction = pulled_hand_direction(body(share), USABLE, ARM, UNPULLED_WRIST, True)
        np.testing.assert_allclose(direction, true, atol=1e-9)


def test_only_for_a_wrist_taken_back_from_the_pull():
    frozen = JointEstimate(WRIST, Method.KINEMATICS, 'frozen_guess')
    assert pulled_hand_direction(body(0.3), USABLE, ARM, frozen, True) is None


def test_not_where_the_hand_or_the_wrist_is_tracked():
    for states in ((TrackingState.TRACKED, TrackingState.INFERRED),
                   (TrackingState.INFERRED, TrackingState.TRACKED)):
        skeleton = body(0.3, *states)
        assert pulled_hand_direction(skeleton, USABLE, ARM, UNPULLED_WRIST, True) is None


def test_not_from_guesses_on_top_of_each_other_or_unusable():
    gap = (1.0 - MIN_GUESS_GAP_M / np.linalg.norm(HAND - WRIST)) + 0.01
    assert pulled_hand_direction(body(gap), USABLE, ARM, UNPULLED_WRIST, True) is None
    usable = USABLE.copy()
    usable[ARM.hand] = False
    assert pulled_hand_direction(body(0.3), usable, ARM, UNPULLED_WRIST, True) is None


def test_not_from_guesses_farther_apart_than_a_pull_leaves_a_hand():
    skeleton = body(0.0)
    wrist = skeleton.positions[ARM.wrist]
    skeleton.positions[ARM.hand] = wrist + [0.0, -(MAX_GUESS_GAP_M + 0.005), 0.0]
    assert pulled_hand_direction(skeleton, USABLE, ARM, UNPULLED_WRIST, True) is None
    skeleton.positions[ARM.hand] = wrist + [0.0, -(MAX_GUESS_GAP_M - 0.005), 0.0]
    assert pulled_hand_direction(skeleton, USABLE, ARM, UNPULLED_WRIST, True) is not None


class _Cut:
    """A stand-in for HandCut: where the cut was made and along what."""

    def __init__(self, wrist, direction):
        self.position = wrist + (np.array([0.0, 0.0, 0.05]) if direction is None
                                 else 0.07 * direction)
        self.count = 40


def _cut_along(found=True):
    calls = []

    def cut(wrist, direction):
        calls.append(direction)
        return _Cut(wrist, direction) if found or direction is None else None
    return cut, calls


def _result(reason: str) -> ArmResult:
    hand = JointEstimate(np.array([-0.30, 0.20, 2.0]), Method.DEPTH_CENTROID, reason)
    return ArmResult(Side.LEFT, UNPULLED_WRIST, hand, 0, 10)


def test_a_lost_hand_beside_an_unpulled_wrist_is_cut_along_the_guess():
    cut, calls = _cut_along()
    out = hand_along_pulled_guess(_result('search_slid_past_hand'), body(0.4), USABLE, ARM,
                                  cut, True)
    true = (HAND - WRIST) / np.linalg.norm(HAND - WRIST)
    assert out.hand.reason == REASON and out.hand_pixel_count == 40
    np.testing.assert_allclose(out.hand.position, WRIST + 0.07 * true, atol=1e-9)
    np.testing.assert_allclose(calls[0], true, atol=1e-9)


def test_a_searched_hand_one_cut_at_the_wrist_or_one_without_a_direction_is_kept():
    cut, calls = _cut_along()
    for reason in ('hand_at_corrected_wrist', REASON, ''):     # '': the paper's search
        given = _result(reason)
        assert hand_along_pulled_guess(given, body(0.4), USABLE, ARM, cut, True) is given
    frozen = replace(_result('search_at_carried_bend'),
                     wrist=JointEstimate(WRIST, Method.KINEMATICS, 'frozen_guess'))
    assert hand_along_pulled_guess(frozen, body(0.4), USABLE, ARM, cut, True) is frozen
    assert not calls


def test_the_wrist_cut_falls_back_to_the_forearm_without_a_cut_along_the_guess():
    at = (WRIST, 'hand_at_corrected_wrist')
    cut, calls = _cut_along(found=False)
    found, reason = cut_along_guess(at, body(0.4), USABLE, ARM, UNPULLED_WRIST, cut, True)
    assert reason == 'hand_at_corrected_wrist' and calls[-1] is None and found is not None
    cut, _ = _cut_along()
    found, reason = cut_along_guess(at, body(0.4), USABLE, ARM, UNPULLED_WRIST, cut, True)
    assert reason == REASON


def test_no_direction_from_a_pair_that_did_not_move_as_one():
    assert pulled_hand_direction(body(0.3), USABLE, ARM, UNPULLED_WRIST, False) is None
    cut, calls = _cut_along()
    given = _result('search_slid_past_hand')
    assert hand_along_pulled_guess(given, body(0.4), USABLE, ARM, cut, False) is given
    found, reason = cut_along_guess((WRIST, 'hand_at_corrected_wrist'), body(0.4), USABLE, ARM,
                                    UNPULLED_WRIST, cut, False)
    assert reason == 'hand_at_corrected_wrist' and calls == [None]
