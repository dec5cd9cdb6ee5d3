"""Tests of kinhand_ros.core.other_forearm: a lost hand on the other forearm is cut again."""

import numpy as np

from kinhand_ros.core.capsules import in_capsules
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.other_forearm import (FOREARM_REASON, forearm_gap, off_other_forearm,
                                            on_other_forearm)
from kinhand_ros.core.types import ArmResult, JointEstimate, Method

# Arms crossed over the lap, unfolding: the left forearm runs from x = +0.17 to its wrist at
# x = +0.03; the right hand was found just behind that wrist, on the left forearm.
LEFT_WRIST = np.array([0.03, 0.18, 1.06])
RIGHT_WRIST = np.array([-0.03, 0.17, 1.06])
RIGHT_HAND_FOUND = np.array([0.05, 0.175, 1.09])
RIGHT_HAND_CUT = np.array([0.03, 0.18, 0.95])


def _positions() -> np.ndarray:
    positions = np.zeros((JOINT_COUNT, 3))
    positions[ARMS[Side.LEFT].elbow] = [0.17, 0.13, 1.27]
    positions[ARMS[Side.RIGHT].elbow] = [-0.17, 0.13, 1.27]
    return positions


def _states(right: TrackingState = TrackingState.INFERRED) -> np.ndarray:
    states = np.full(JOINT_COUNT, int(TrackingState.TRACKED), np.uint8)
    states[ARMS[Side.RIGHT].hand] = int(right)
    return states


def _arms(right_hand: np.ndarray = RIGHT_HAND_FOUND,
          method: Method = Method.DEPTH_CENTROID) -> dict[Side, ArmResult]:
    return {Side.LEFT: ArmResult(Side.LEFT, JointEstimate(LEFT_WRIST, Method.DEPTH_REFINED),
                                 JointEstimate(np.array([0.0, 0.2, 0.95]), Method.PASSED_THROUGH),
                                 0, 100),
            Side.RIGHT: ArmResult(Side.RIGHT, JointEstimate(RIGHT_WRIST, Method.DEPTH_REFINED),
                                  JointEstimate(right_hand, method), 0, 100)}


def test_forearm_gap_measures_from_the_segment():
    gap, along = forearm_gap(np.array([0.5, 0.1, 0.0]), np.zeros(3), np.array([1.0, 0, 0]))
    assert abs(gap - 0.1) < 1e-9 and abs(along - 0.5) < 1e-9
    gap, along = forearm_gap(np.array([2.0, 0, 0]), np.zeros(3), np.array([1.0, 0, 0]))
    assert abs(gap - 1.0) < 1e-9 and abs(along - 2.0) < 1e-9
    assert forearm_gap(np.full(3, np.nan), np.zeros(3), np.ones(3))[0] == float('inf')


def test_a_lost_hand_on_the_other_forearm_near_its_wrist_is_on_it():
    assert on_other_forearm(_arms(), _positions(), _states(), Side.RIGHT)
    # The left hand (TRACKED, passed on) is not asked about.
    assert not on_other_forearm(_arms(), _positions(), _states(), Side.LEFT)


def test_hands_off_the_forearm_tracked_or_not_found_are_not_on_it():
    assert not on_other_forearm(_arms(RIGHT_HAND_CUT), _positions(), _states(), Side.RIGHT)
    # Near the other elbow's half of the forearm: not the crossing's wrist end.
    assert not on_other_forearm(_arms(np.array([0.14, 0.14, 1.23])), _positions(), _states(),
                                Side.RIGHT)
    # Just beyond the other wrist (a clap: on the other hand), not on the forearm.
    beyond = LEFT_WRIST + 0.015 * (LEFT_WRIST - _positions()[ARMS[Side.LEFT].elbow]) / 0.257
    assert not on_other_forearm(_arms(beyond), _positions(), _states(), Side.RIGHT)
    assert not on_other_forearm(_arms(), _positions(), _states(TrackingState.TRACKED),
                                Side.RIGHT)
    assert not on_other_forearm(_arms(method=Method.KINEMATICS), _positions(), _states(),
                                Side.RIGHT)


def test_the_hand_is_cut_again_without_the_other_forearm():
    tables = []

    def cut_at(table, wrist):
        tables.append(table)
        assert np.allclose(wrist, RIGHT_WRIST)
        return HandCut(RIGHT_HAND_CUT, 80, 0.1)

    result = off_other_forearm(_arms(), _positions(), _states(),
                               {Side.LEFT: None, Side.RIGHT: cut_at}, np.zeros((0, 8)))
    assert result[Side.RIGHT].hand.reason == FOREARM_REASON
    assert np.allclose(result[Side.RIGHT].hand.position, RIGHT_HAND_CUT)
    assert result[Side.LEFT] is _arms()[Side.LEFT] or result[Side.LEFT].hand.method == \
        Method.PASSED_THROUGH
    table = tables[0]
    # The other forearm and the other hand's line are left out; the right hand is not.
    assert in_capsules(*RIGHT_HAND_FOUND, table)
    assert in_capsules(*(LEFT_WRIST + [-0.05, 0.0, -0.06]), table)
    assert not in_capsules(*RIGHT_HAND_CUT, table)


def test_no_cut_keeps_the_hand_and_no_hand_on_it_keeps_the_arms():
    arms = _arms()
    result = off_other_forearm(arms, _positions(), _states(),
                               {Side.LEFT: None, Side.RIGHT: lambda table, wrist: None},
                               np.zeros((0, 8)))
    assert result[Side.RIGHT] is arms[Side.RIGHT]
    arms = _arms(RIGHT_HAND_CUT)
    assert off_other_forearm(arms, _positions(), _states(), {}, np.zeros((0, 8))) is arms
