"""Tests of kinhand_ros.core.raised_hand_end: a hand left below a frozen guess, a raised arm."""

import numpy as np
import pytest

from kinhand_ros.core.arm_following import ArmEnd
from kinhand_ros.core.arm_work import DepthHand
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import Side, TrackingState
from kinhand_ros.core.raised_hand_end import (AHEAD_M, BELOW_ELBOW_M, DROP_M, OUTWARD_M, REASON,
                                              WRIST_REASON, raised_end)
from kinhand_ros.core.types import ArmResult, JointEstimate, Method
from test_frozen_guess_end import CHAIN, ELBOW, FROZEN, Follow, skeleton

# The skeleton of test_frozen_guess_end: a TRACKED elbow at ELBOW (optical frame: y points
# down), the hand's guess frozen at the hip (FROZEN), its wrist 5 cm above it.


def result(wrist_reason: str = 'frozen_guess', hand_reason: str = 'hanging_hand_at_bend',
           hand: np.ndarray = FROZEN) -> ArmResult:
    return ArmResult(Side.LEFT, JointEstimate(FROZEN - [0.0, 0.05, 0.0], Method.KINEMATICS,
                                              wrist_reason),
                     JointEstimate(hand, Method.DEPTH_CENTROID, hand_reason), 4, 30)


def end(below_elbow_m: float, outward_m: float = 0.2, ahead_m: float = 0.15) -> DepthHand:
    """An arm end beside the body whose hand lies ``below_elbow_m`` below the elbow, outward
    of it and ahead of it (toward the camera) by the given lengths."""
    hand = ELBOW + np.array([outward_m, below_elbow_m, -ahead_m])
    arm_end = ArmEnd(hand, hand - [0.07, 0.0, 0.0], np.array([1.0, 0.0, 0.0]), 40, False)
    return DepthHand(HandCut(hand, 40, 0.06), arm_end, None, False)


def test_a_hand_left_below_a_frozen_guess_gives_way_to_a_raised_arm_end():
    follow = Follow(end(0.0))
    out = raised_end(result(), skeleton(), CHAIN, follow)
    assert out.hand.reason == REASON and out.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_array_equal(out.hand.position, follow.answer.cut.position)
    assert out.hand_pixel_count == 40
    assert out.wrist.reason == WRIST_REASON and out.wrist.method == Method.DEPTH_REFINED
    np.testing.assert_array_equal(out.wrist.position, follow.answer.end.wrist)


def test_a_tracked_wrist_is_kept():
    body = skeleton()
    body.states[CHAIN.wrist] = int(TrackingState.TRACKED)
    before = result()
    out = raised_end(before, body, CHAIN, Follow(end(0.0)))
    assert out.hand.reason == REASON and out.wrist is before.wrist


@pytest.mark.parametrize('answer, before', [
    (None, result()),
    (end(BELOW_ELBOW_M + 0.03), result()),                   # the end hangs: thigh or hand
    (end(0.0, outward_m=OUTWARD_M - 0.03), result()),        # inward of the elbow: the chest
    (end(0.0, ahead_m=AHEAD_M - 0.03), result()),            # not ahead of the elbow
    (end(0.0), result(hand=ELBOW + [0.3, DROP_M - 0.02, 0.0])),   # the hand is near the end
])
def test_an_end_not_raised_above_the_hand_leaves_it(answer, before):
    assert raised_end(before, skeleton(), CHAIN, Follow(answer)) is before


@pytest.mark.parametrize('before, body', [
    (result('tracker_wrist_unpulled'), skeleton()),           # the guess is not frozen
    (result(hand_reason='arm_end_in_front'), skeleton()),     # already the arm's end
    (result(), skeleton(elbow_state=TrackingState.INFERRED)),
    (result(), skeleton(hand_state=TrackingState.TRACKED)),
])
def test_only_a_lost_hand_beside_a_frozen_guess_and_a_tracked_elbow_is_looked_at(before, body):
    follow = Follow(end(0.0))
    assert raised_end(before, body, CHAIN, follow) is before
    assert follow.calls == 0


def test_no_follow_leaves_the_hand():
    before = result()
    assert raised_end(before, skeleton(), CHAIN, None) is before
