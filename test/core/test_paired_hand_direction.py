"""Tests of kinhand_ros.core.paired_hand_direction: hands held together cut along the bend."""

import numpy as np

from kinhand_ros.core.hand_bend import HandBend
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.hand_track import MAX_TRACK_AGE_S, HandTrack
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.paired_hand_direction import (PAIRED_HANDS_M, PAIRED_REASON,
                                                    bent_direction, paired_hands)
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

ELBOW = np.array([-0.25, 0.20, 1.50])
WRIST = np.array([-0.10, 0.10, 1.45])
UP = np.array([0.0, -1.0, 0.0])


def _arm(side: Side, wrist: np.ndarray, hand: np.ndarray) -> ArmResult:
    return ArmResult(side, JointEstimate(wrist, Method.DEPTH_REFINED),
                     JointEstimate(hand, Method.DEPTH_CENTROID), 0, 100)


def _skeleton(left: TrackingState = TrackingState.INFERRED) -> BodySkeleton:
    states = np.full(JOINT_COUNT, int(TrackingState.TRACKED), np.uint8)
    states[ARMS[Side.LEFT].hand] = int(left)
    return BodySkeleton(1, np.zeros((JOINT_COUNT, 3)), states)


def _cut(exclude: np.ndarray, wrist: np.ndarray, direction: np.ndarray) -> HandCut:
    return HandCut(wrist + 0.07 * direction, 50, 0.1)


def _pair(gap_m: float) -> dict[Side, ArmResult]:
    hand = np.array([-0.02, 0.08, 1.44])
    return {Side.LEFT: _arm(Side.LEFT, WRIST, hand),
            Side.RIGHT: _arm(Side.RIGHT, np.array([0.1, 0.1, 1.45]),
                         hand + [gap_m, 0.0, 0.0])}


def _run(arms, skeleton, direction=UP):
    return paired_hands(arms, skeleton, {Side.LEFT: _cut, Side.RIGHT: _cut},
                        np.zeros((0, 8)), lambda side: direction)


def test_a_lost_hand_held_to_the_other_is_cut_along_its_direction():
    arms = _run(_pair(0.04), _skeleton())
    assert arms[Side.LEFT].hand.reason == PAIRED_REASON
    np.testing.assert_allclose(arms[Side.LEFT].hand.position, WRIST + 0.07 * UP)
    assert arms[Side.RIGHT].hand.reason == ''     # TRACKED: kept


def test_hands_apart_tracked_or_without_direction_are_kept():
    far = _pair(PAIRED_HANDS_M + 0.01)
    assert _run(far, _skeleton()) is far
    tracked = _run(_pair(0.04), _skeleton(TrackingState.TRACKED))
    assert tracked[Side.LEFT].hand.reason == ''
    assert _run(_pair(0.04), _skeleton(), None)[Side.LEFT].hand.reason == ''


def test_only_a_recent_bend_far_off_the_forearm_gives_a_direction():
    forearm = (WRIST - ELBOW) / np.linalg.norm(WRIST - ELBOW)
    track = HandTrack(bend=HandBend(UP, forearm, 1.0))
    direction = bent_direction(track, ELBOW, WRIST, 1.1)
    np.testing.assert_allclose(direction, UP, atol=1e-9)
    assert bent_direction(track, ELBOW, WRIST, 1.0 + MAX_TRACK_AGE_S + 0.1) is None
    straight = HandTrack(bend=HandBend(forearm, forearm, 1.0))
    assert bent_direction(straight, ELBOW, WRIST, 1.1) is None
    assert bent_direction(HandTrack(), ELBOW, WRIST, 1.1) is None
