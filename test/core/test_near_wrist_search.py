"""Tests of kinhand_ros.core.near_wrist_search: a search hand on the wrist cut again."""

import numpy as np
import pytest

from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.near_wrist_search import (MAX_BEYOND_M, REASON, beyond,
                                                hand_beyond_search_wrist)
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

CHAIN = ARMS[Side.RIGHT]
ELBOW = np.array([0.2, 0.0, 2.0])
SEARCH_WRIST = ELBOW + np.array([0.25, 0.0, 0.0])
WRIST = SEARCH_WRIST + np.array([0.01, 0.01, 0.0])
CUT = np.array([0.53, 0.02, 2.0])


def skeleton(state: TrackingState = TrackingState.INFERRED) -> BodySkeleton:
    positions = np.zeros((25, 3))
    positions[:, 2] = 2.0
    positions[CHAIN.elbow], positions[CHAIN.wrist] = ELBOW, SEARCH_WRIST
    positions[CHAIN.hand] = SEARCH_WRIST + 0.1
    states = np.full(25, int(TrackingState.TRACKED), np.uint8)
    states[CHAIN.hand] = int(state)
    return BodySkeleton(1, positions, states)


def result(hand: np.ndarray, reason: str = '',
           method: Method = Method.DEPTH_CENTROID) -> ArmResult:
    return ArmResult(Side.RIGHT, JointEstimate(WRIST, Method.KINEMATICS, 'frozen_guess'),
                     JointEstimate(hand, method, reason), 3, 50)


class Cutter:
    """A stand-in for the paper's cut: records what it was asked, answers ``CUT``."""

    def __init__(self, answer=HandCut(CUT, 80, 0.1)) -> None:
        self.calls, self.answer = [], answer

    def __call__(self, wrist, direction):
        self.calls.append((wrist, direction))
        return self.answer


def test_beyond_measures_along_the_forearm():
    assert beyond(ELBOW, SEARCH_WRIST, SEARCH_WRIST + [0.03, 0.05, 0.0]) == pytest.approx(0.03)
    assert beyond(ELBOW, SEARCH_WRIST, SEARCH_WRIST - [0.02, 0.0, 0.0]) == pytest.approx(-0.02)
    assert beyond(ELBOW, ELBOW + 0.01, SEARCH_WRIST) is None


def test_a_search_hand_on_the_wrist_is_cut_beyond_the_search_wrist_along_the_forearm():
    cutter = Cutter()
    out = hand_beyond_search_wrist(result(SEARCH_WRIST + [0.03, 0.02, 0.0]), skeleton(),
                                   CHAIN, SEARCH_WRIST, cutter)
    assert out.hand.reason == REASON and out.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_array_equal(out.hand.position, CUT)
    assert out.hand_pixel_count == 80 and out.swing_table_size == 3
    np.testing.assert_array_equal(out.wrist.position, WRIST)
    wrist, direction = cutter.calls[-1]
    np.testing.assert_array_equal(wrist, SEARCH_WRIST)
    assert direction is None


@pytest.mark.parametrize('case', ['far_out', 'far_beyond_corrected', 'tracked', 'reason',
                                  'refined', 'no_cut'])
def test_other_hands_are_left(case):
    hand = SEARCH_WRIST + [0.03, 0.02, 0.0]
    if case == 'far_out':
        hand = SEARCH_WRIST + [MAX_BEYOND_M + 0.005, 0.0, 0.0]
    before = result(hand, 'hand_at_carried_bend' if case == 'reason' else '',
                    Method.DEPTH_REFINED if case == 'refined' else Method.DEPTH_CENTROID)
    if case == 'far_beyond_corrected':   # the corrected wrist lies 6 cm back along the arm
        before = ArmResult(Side.RIGHT, JointEstimate(SEARCH_WRIST - [0.06, 0.0, 0.0],
                                                     Method.KINEMATICS), before.hand)
    cutter = Cutter(None if case == 'no_cut' else HandCut(CUT, 80, 0.1))
    body = skeleton(TrackingState.TRACKED if case == 'tracked' else TrackingState.INFERRED)
    assert hand_beyond_search_wrist(before, body, CHAIN, SEARCH_WRIST, cutter) is before
