"""Tests of kinhand_ros.core.frozen_guess_end: a frozen guess's hand, an arm reaching forward."""

import numpy as np
import pytest

from kinhand_ros.core.arm_following import ArmEnd
from kinhand_ros.core.arm_work import DepthHand
from kinhand_ros.core.frozen_guess_end import AHEAD_M, REASON, end_over_frozen_guess
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

CHAIN = ARMS[Side.LEFT]
ELBOW = np.array([0.2, 0.1, 2.8])
FROZEN = np.array([0.25, 0.35, 2.8])          # the guess, frozen at the hip


def skeleton(elbow_state: TrackingState = TrackingState.TRACKED,
             hand_state: TrackingState = TrackingState.INFERRED) -> BodySkeleton:
    positions = np.zeros((25, 3))
    positions[:, 2] = 2.9
    positions[CHAIN.elbow], positions[CHAIN.wrist], positions[CHAIN.hand] = (
        ELBOW, FROZEN - [0.0, 0.05, 0.0], FROZEN)
    states = np.full(25, int(TrackingState.TRACKED), np.uint8)
    states[CHAIN.wrist] = int(TrackingState.INFERRED)
    states[CHAIN.hand] = int(hand_state)
    states[CHAIN.elbow] = int(elbow_state)
    return BodySkeleton(1, positions, states)


def result(wrist_reason: str = 'frozen_guess',
           method: Method = Method.TRACKER_FALLBACK) -> ArmResult:
    return ArmResult(Side.LEFT, JointEstimate(FROZEN - [0.0, 0.05, 0.0], Method.KINEMATICS,
                                              wrist_reason),
                     JointEstimate(FROZEN, method, 'hand_too_few_pixels'), 4, 0)


def end(ahead_m: float, in_front: bool = True) -> DepthHand:
    """An arm end whose hand lies ``ahead_m`` nearer the camera than the elbow."""
    hand = ELBOW + np.array([0.05, -0.05, -ahead_m])
    arm_end = ArmEnd(hand, hand + [0.0, 0.0, 0.07], np.array([0.0, 0.0, -1.0]), 40, in_front)
    return DepthHand(HandCut(hand, 40, 0.06), arm_end, None, in_front)


class Follow:
    """A stand-in for the trackless follow: counts its calls, answers ``answer``."""

    def __init__(self, answer):
        self.answer, self.calls = answer, 0

    def __call__(self):
        self.calls += 1
        return self.answer


def test_a_frozen_guess_passed_on_gives_way_to_an_arm_reaching_forward():
    follow = Follow(end(AHEAD_M + 0.05))
    out = end_over_frozen_guess(result(), skeleton(), CHAIN, follow)
    assert out.hand.reason == REASON and out.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_array_equal(out.hand.position, follow.answer.cut.position)
    assert out.hand_pixel_count == 40 and out.wrist.reason == 'frozen_guess'
    np.testing.assert_array_equal(out.wrist.position, result().wrist.position)


@pytest.mark.parametrize('answer', [None, end(AHEAD_M - 0.01), end(0.2, in_front=False)])
def test_an_end_not_reaching_forward_in_front_of_the_body_leaves_the_guess(answer):
    before = result()
    assert end_over_frozen_guess(before, skeleton(), CHAIN, Follow(answer)) is before


@pytest.mark.parametrize('before, body', [
    (result('tracker_wrist_unpulled'), skeleton()),           # the guess is not frozen
    (result(method=Method.DEPTH_CENTROID), skeleton()),      # the depth gave a hand
    (result(), skeleton(elbow_state=TrackingState.INFERRED)),
    (result(), skeleton(hand_state=TrackingState.TRACKED)),
])
def test_only_a_frozen_guess_passed_on_beside_a_tracked_elbow_is_looked_at(before, body):
    follow = Follow(end(0.2))
    assert end_over_frozen_guess(before, body, CHAIN, follow) is before
    assert follow.calls == 0


def test_no_follow_leaves_the_guess():
    before = result()
    assert end_over_frozen_guess(before, skeleton(), CHAIN, None) is before
