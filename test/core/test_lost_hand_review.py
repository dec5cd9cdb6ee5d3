"""Tests of kinhand_ros.core.lost_hand_review: each step has its say, in the documented order."""

import numpy as np

from kinhand_ros.core import lost_hand_review
from kinhand_ros.core.arm_work import ArmWork
from kinhand_ros.core.joints import ARMS, Side
from kinhand_ros.core.types import ArmResult, JointEstimate, Method

STEPS = ('hand_at_wrist', 'hand_toward_camera', 'end_over_search_behind', 'pull_unshown',
         'guess_over_arm_end', 'guess_over_misplaced_search', 'end_on_track', 'hand_at_bend',
         'hand_beyond_search_wrist', 'hand_slid_past', 'hanging_hand_at_bend',
         'end_over_frozen_guess', 'raised_end', 'hand_along_pulled_guess', 'within_reach',
         'hand_ahead_of_elbow')


def _result(reason: str) -> ArmResult:
    joint = JointEstimate(np.zeros(3), Method.DEPTH_CENTROID, reason)
    return ArmResult(Side.LEFT, joint, joint, 0, 0)


def _work() -> ArmWork:
    pair = type('Pair', (), {'observe': lambda self, *args: False})()
    state = type('State', (), {'track': type('Track', (), {'bend': None})(), 'guess_pair': pair})()
    work = ArmWork(state, ARMS[Side.LEFT], object(), np.ones(1, dtype=bool),
                   wrist=np.zeros(3), kinematic_hand=np.array([0.0, 0.0, 0.1]), stamp_s=1.0)
    work.view = (object(), object(), np.zeros((0, 7)))
    return work


def test_each_step_sees_the_one_before_it_and_the_last_one_decides(monkeypatch):
    seen = []

    def step(name):
        def run(*args):
            given = next(arg for arg in args if isinstance(arg, ArmResult))
            seen.append((name, given.hand.reason))
            return _result(name)
        return run

    for name in STEPS:
        monkeypatch.setattr(lost_hand_review, name, step(name))
    out = lost_hand_review.review_lost_hand(_result('search'), _work(), lambda *a: None,
                                            lambda: True, 0.5, None)
    assert [name for name, _ in seen] == list(STEPS)
    assert [given for _, given in seen] == ['search', *STEPS[:-1]]
    assert out.hand.reason == 'hand_ahead_of_elbow'


def test_the_reach_step_gets_the_kinematic_hand_offset(monkeypatch):
    offsets = []

    def reach(result, skeleton, chain, usable, reach_m, hand_offset_m, predicted):
        offsets.append((reach_m, hand_offset_m))
        return result

    for name in STEPS:
        monkeypatch.setattr(lost_hand_review, name, lambda *args: next(
            arg for arg in args if isinstance(arg, ArmResult)))
    monkeypatch.setattr(lost_hand_review, 'within_reach', reach)
    lost_hand_review.review_lost_hand(_result('search'), _work(), lambda *a: None,
                                      lambda: True, 0.5, None)
    assert offsets == [(0.5, 0.1)]


def test_a_wrist_is_rechecked_only_where_the_end_replaced_the_searched_hand(monkeypatch):
    calls = []
    for name in STEPS:
        monkeypatch.setattr(lost_hand_review, name, lambda *args: next(
            arg for arg in args if isinstance(arg, ArmResult)))
    monkeypatch.setattr(lost_hand_review, 'pull_unshown',
                        lambda result, *args: calls.append(result.hand.reason) or result)
    lost_hand_review.review_lost_hand(_result('search'), _work(), lambda *a: None,
                                      lambda: True, 0.5, None)
    assert calls == []
    monkeypatch.setattr(lost_hand_review, 'end_over_search_behind',
                        lambda *args: _result('arm_end_behind_search'))
    lost_hand_review.review_lost_hand(_result('search'), _work(), lambda *a: None,
                                      lambda: True, 0.5, None)
    assert calls == ['arm_end_behind_search']
