"""Tests of kinhand_ros.core.hand_assignment: a lost hand on the other arm's hand is cut again."""

import numpy as np

from kinhand_ros.core.capsules import Capsule, capsule_table, in_capsules
from kinhand_ros.core.hand_assignment import (LOSER_FROM_WRIST_M, OWNER_HAND_RADIUS_M,
                                              PAIR_LINE_RADIUS_M, SPLIT_BEHIND_M, SPLIT_PLANE_M,
                                              SPLIT_REASON, TAKEN_REASON, assign, reassigned,
                                              shared_pair, split_pair, swapped, taken_hand,
                                              without_hand)
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

# Clap: the right hand found at its wrist's end; the left arm's search took that hand too,
# 20 cm beyond its own wrist.
RIGHT_WRIST = np.array([0.05, 0.10, 1.5])
SHARED_HAND = np.array([-0.03, 0.10, 1.45])
LEFT_WRIST = np.array([-0.23, 0.12, 1.47])
LEFT_HAND = np.array([-0.15, 0.11, 1.46])


def _arm(side: Side, wrist: np.ndarray, hand: np.ndarray,
         method: Method = Method.DEPTH_CENTROID) -> ArmResult:
    return ArmResult(side, JointEstimate(wrist, Method.DEPTH_REFINED),
                     JointEstimate(hand, method), 0, 100)


def _states(left: TrackingState = TrackingState.INFERRED,
            right: TrackingState = TrackingState.TRACKED) -> np.ndarray:
    states = np.full(JOINT_COUNT, int(TrackingState.TRACKED), np.uint8)
    states[ARMS[Side.LEFT].hand] = int(left)
    states[ARMS[Side.RIGHT].hand] = int(right)
    return states


def _clap(left_hand: np.ndarray = SHARED_HAND, right_hand: np.ndarray = SHARED_HAND
          ) -> dict[Side, ArmResult]:
    return {Side.LEFT: _arm(Side.LEFT, LEFT_WRIST, left_hand),
            Side.RIGHT: _arm(Side.RIGHT, RIGHT_WRIST, right_hand)}


def test_lost_hand_on_the_other_hand_far_from_its_wrist_is_taken():
    assert taken_hand(_clap(), _states()) == Side.LEFT


def test_hands_apart_or_near_their_own_wrists_are_not_taken():
    assert taken_hand(_clap(left_hand=LEFT_HAND), _states()) is None
    # Both hands together, each near its own wrist (hands clasped): nothing taken.
    near = {Side.LEFT: _arm(Side.LEFT, SHARED_HAND - [0.09, 0, 0], SHARED_HAND),
            Side.RIGHT: _arm(Side.RIGHT, RIGHT_WRIST, SHARED_HAND)}
    assert taken_hand(near, _states()) is None


def test_a_tracked_or_fallback_hand_is_not_taken():
    assert taken_hand(_clap(), _states(left=TrackingState.TRACKED)) is None
    arms = _clap()
    arms[Side.LEFT] = _arm(Side.LEFT, LEFT_WRIST, SHARED_HAND, Method.TRACKER_FALLBACK)
    assert taken_hand(arms, _states()) is None


def test_the_owner_must_lie_near_its_own_wrist():
    arms = _clap()
    arms[Side.RIGHT] = _arm(Side.RIGHT, RIGHT_WRIST + [0.2, 0, 0], SHARED_HAND)
    assert taken_hand(arms, _states(right=TrackingState.INFERRED)) is None


def test_without_hand_adds_a_ball_around_the_other_hand():
    thigh = capsule_table((Capsule(np.zeros(3), np.ones(3), 0.05),))
    table = without_hand(thigh, SHARED_HAND)
    assert table.shape == (2, 8) and np.array_equal(table[0], thigh[0])
    near = SHARED_HAND + [OWNER_HAND_RADIUS_M * 0.9, 0, 0]
    far = SHARED_HAND + [OWNER_HAND_RADIUS_M * 1.1, 0, 0]
    assert in_capsules(*near, table) and not in_capsules(*far, table)


def test_reassigned_cuts_beyond_its_own_wrist_without_the_other_hand():
    calls = []

    def cut_at(exclude, wrist):
        calls.append((exclude, wrist))
        return HandCut(LEFT_HAND, 80, 0.1)

    arm = reassigned(_clap(), Side.LEFT, cut_at, np.zeros((0, 8)))
    assert np.allclose(calls[0][1], LEFT_WRIST) and calls[0][0].shape == (1, 8)
    assert np.allclose(arm.hand.position, LEFT_HAND)
    assert arm.hand.reason == TAKEN_REASON and arm.hand_pixel_count == 80


def test_reassigned_keeps_the_hand_where_no_other_cut_is_found():
    arms = _clap()
    assert reassigned(arms, Side.LEFT, lambda exclude, wrist: None, np.zeros((0, 8))) \
        is arms[Side.LEFT]
    on_other = reassigned(arms, Side.LEFT, lambda e, w: HandCut(SHARED_HAND, 80, 0.1),
                          np.zeros((0, 8)))
    assert on_other is arms[Side.LEFT]


# Arms crossed over the lap: both hands lost, both searches on the one blob between them, each
# hand 12 cm beyond its own wrist.
LAP_HAND = np.array([0.0, 0.30, 1.40])
CROSS_WRIST = {Side.LEFT: np.array([0.10, 0.30, 1.40]),
               Side.RIGHT: np.array([-0.10, 0.30, 1.40])}
CROSS_ELBOW = {Side.LEFT: np.array([0.30, 0.25, 1.45]),
               Side.RIGHT: np.array([-0.30, 0.25, 1.45])}
OWN_HAND = {Side.LEFT: np.array([-0.03, 0.30, 1.40]), Side.RIGHT: np.array([0.03, 0.30, 1.40])}


def _crossed() -> dict[Side, ArmResult]:
    return {side: _arm(side, CROSS_WRIST[side], LAP_HAND + [0.01 * (side == Side.LEFT), 0, 0])
            for side in Side}


def _positions() -> np.ndarray:
    positions = np.zeros((JOINT_COUNT, 3))
    for side in Side:
        positions[ARMS[side].elbow] = CROSS_ELBOW[side]
        positions[ARMS[side].wrist] = CROSS_WRIST[side]
    return positions


def test_shared_pair_needs_two_lost_found_hands_together():
    both_lost = _states(right=TrackingState.INFERRED)
    assert shared_pair(_crossed(), both_lost)
    assert not shared_pair(_crossed(), _states())          # the right hand TRACKED
    apart = _crossed()
    apart[Side.LEFT] = _arm(Side.LEFT, CROSS_WRIST[Side.LEFT], OWN_HAND[Side.LEFT] - [0.1, 0, 0])
    assert not shared_pair(apart, both_lost)
    # Two searches 5.5 cm apart are one blob; 6.5 cm apart, two hands.
    for gap, shared in ((0.055, True), (0.065, False)):
        pair = _crossed()
        pair[Side.LEFT] = _arm(Side.LEFT, CROSS_WRIST[Side.LEFT],
                               pair[Side.RIGHT].hand.position + [gap, 0, 0])
        assert shared_pair(pair, both_lost) == shared


def test_two_searches_crossed_over_far_from_their_wrists_are_one_pair():
    # Folded arms, forearms toward the camera (matrix desk_cross): the wrists 14 cm apart, each
    # search 19 cm beyond its own wrist and 15-16 cm from the other's, 8 cm from each other.
    wrists = {Side.LEFT: np.array([0.07, 0.16, 1.04]), Side.RIGHT: np.array([-0.08, 0.18, 1.03])}
    hands = {Side.LEFT: np.array([-0.04, 0.21, 0.89]), Side.RIGHT: np.array([0.04, 0.21, 0.89])}
    assert swapped(hands[Side.LEFT], hands[Side.RIGHT], wrists[Side.LEFT], wrists[Side.RIGHT])
    arms = {side: _arm(side, wrists[side], hands[side]) for side in Side}
    assert shared_pair(arms, _states(right=TrackingState.INFERRED))
    assert not shared_pair(arms, _states())                 # the right hand TRACKED
    # Each on its own side: not crossed over.
    assert not swapped(hands[Side.RIGHT], hands[Side.LEFT], wrists[Side.LEFT],
                       wrists[Side.RIGHT])
    # Crossed over but near their own wrists (a clap): not taken for crossed searches.
    mid = 0.5 * (wrists[Side.LEFT] + wrists[Side.RIGHT])
    near_left, near_right = mid + [-0.02, 0, -0.05], mid + [0.02, 0, -0.05]
    assert np.linalg.norm(near_left - wrists[Side.LEFT]) < LOSER_FROM_WRIST_M
    assert not swapped(near_left, near_right, wrists[Side.LEFT], wrists[Side.RIGHT])
    assert not swapped(np.full(3, np.nan), hands[Side.RIGHT], wrists[Side.LEFT],
                       wrists[Side.RIGHT])


def test_split_pair_cuts_each_hand_at_its_own_wrist_without_the_other_line():
    calls = {}

    def cutter(side):
        def cut_at(exclude, wrist, behind_m=None):
            calls.setdefault(side, []).append((exclude, wrist))
            return HandCut(OWN_HAND[side], 60, 0.1)
        return cut_at

    arms = split_pair(_crossed(), _positions(), {side: cutter(side) for side in Side},
                      np.zeros((0, 8)))
    for side in Side:
        other = side.other
        exclude, wrist = calls[side][0]
        assert np.allclose(wrist, CROSS_WRIST[side])
        # The other hand's line runs on from its wrist away from its elbow.
        forearm = CROSS_WRIST[other] - CROSS_ELBOW[other]
        beyond = CROSS_WRIST[other] + 0.05 * forearm / np.linalg.norm(forearm)
        assert in_capsules(*beyond, exclude)
        assert not in_capsules(*(beyond + [0, PAIR_LINE_RADIUS_M * 1.5, 0]), exclude)
        assert np.allclose(arms[side].hand.position, OWN_HAND[side])
        assert arms[side].hand.reason == SPLIT_REASON


def test_split_pair_cuts_both_again_without_the_other_hands_side():
    calls = {}

    def cutter(side):
        def cut_at(exclude, wrist, behind_m=None):
            calls.setdefault(side, []).append(exclude)
            behinds.setdefault(side, []).append(behind_m)
            return HandCut(OWN_HAND[side], 60, 0.1)
        return cut_at

    behinds = {}

    split_pair(_crossed(), _positions(), {side: cutter(side) for side in Side},
               np.zeros((0, 8)))
    # The first cuts lie at x = -0.03 (left) and +0.03 (right), their midpoint at x = 0.
    toward = {Side.LEFT: np.array([1.0, 0, 0]), Side.RIGHT: np.array([-1.0, 0, 0])}
    for side in Side:
        assert len(calls[side]) == 2
        second = calls[side][1]
        middle = 0.5 * (OWN_HAND[Side.LEFT] + OWN_HAND[Side.RIGHT])
        assert in_capsules(*(middle + (SPLIT_PLANE_M + 0.01) * toward[side]), second)
        assert in_capsules(*(middle + (SPLIT_PLANE_M + 0.01) * toward[side] + [0, 0.08, 0]),
                           second)
        assert not in_capsules(*(middle + (SPLIT_PLANE_M - 0.01) * toward[side]), second)
        assert not in_capsules(*OWN_HAND[side], second)
        # The first cut keeps the even band; the second only a thin layer behind the hand.
        assert behinds[side] == [None, SPLIT_BEHIND_M]


def test_split_pair_with_one_cut_only_cuts_no_second_time():
    calls = []

    def cut_left(exclude, wrist):
        calls.append(exclude)
        return HandCut(OWN_HAND[Side.LEFT], 60, 0.1)

    arms = split_pair(_crossed(), _positions(),
                      {Side.LEFT: cut_left, Side.RIGHT: lambda exclude, wrist: None},
                      np.zeros((0, 8)))
    assert len(calls) == 1
    assert arms[Side.LEFT].hand.reason == SPLIT_REASON
    assert np.allclose(arms[Side.RIGHT].hand.position, _crossed()[Side.RIGHT].hand.position)


def test_assign_leaves_apart_hands_alone_and_reassigns_a_taken_one():
    skeleton = BodySkeleton(1, _positions(), _states())
    arms = _clap(left_hand=LEFT_HAND)
    cut = {side: (lambda exclude, wrist: HandCut(LEFT_HAND, 60, 0.1)) for side in Side}
    assert assign(arms, skeleton, cut, np.zeros((0, 8))) is arms
    taken = assign(_clap(), skeleton, cut, np.zeros((0, 8)))
    assert taken[Side.LEFT].hand.reason == TAKEN_REASON
    assert np.allclose(taken[Side.RIGHT].hand.position, SHARED_HAND)
