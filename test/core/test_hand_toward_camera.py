"""Tests of kinhand_ros.core.hand_toward_camera: a hand bent toward the camera at its wrist."""

import numpy as np
import pytest

from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.hand_toward_camera import (AT_TRACKED_WRIST, NEARER_M, REASON, TILT_DEG,
                                                 hand_toward_camera, toward_camera)
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

CHAIN = ARMS[Side.RIGHT]
ELBOW = np.array([-0.1, 0.0, 2.7])
WRIST = np.array([0.15, 0.0, 2.7])      # the forearm across the body, square to the camera
FOREARM_CUT = WRIST + np.array([0.07, 0.0, 0.0])


def skeleton() -> BodySkeleton:
    positions = np.zeros((25, 3))
    positions[:, 2] = 2.8
    positions[CHAIN.elbow], positions[CHAIN.wrist] = ELBOW, WRIST
    positions[CHAIN.hand] = WRIST + np.array([0.0, 0.1, 0.0])
    states = np.full(25, int(TrackingState.TRACKED), np.uint8)
    states[CHAIN.hand] = int(TrackingState.INFERRED)
    return BodySkeleton(1, positions, states)


def result(reason: str = AT_TRACKED_WRIST) -> ArmResult:
    return ArmResult(Side.RIGHT, JointEstimate(WRIST, Method.PASSED_THROUGH),
                     JointEstimate(FOREARM_CUT, Method.DEPTH_CENTROID, reason), 3, 60)


class Cutter:
    """A stand-in for the paper's cut: records what it was asked, answers a cut ``nearer``
    less deep than the forearm's."""

    def __init__(self, nearer: float) -> None:
        self.calls = []
        self.answer = HandCut(WRIST + np.array([0.02, 0.0, -nearer]), 50, 0.08)

    def __call__(self, wrist, direction):
        self.calls.append((np.array(wrist), None if direction is None else np.array(direction)))
        return self.answer


def test_the_forearm_is_turned_toward_the_camera_by_the_tilt():
    direction = toward_camera(ELBOW, WRIST)
    assert np.linalg.norm(direction) == pytest.approx(1.0)
    assert direction[2] < 0.0 and direction[1] == pytest.approx(0.0, abs=1e-9)
    forearm = (WRIST - ELBOW) / np.linalg.norm(WRIST - ELBOW)
    assert np.degrees(np.arccos(direction @ forearm)) == pytest.approx(TILT_DEG)


def test_a_forearm_already_pointing_at_the_camera_is_not_turned():
    assert toward_camera(WRIST + np.array([0.0, 0.0, 0.25]), WRIST) is None
    assert toward_camera(WRIST, WRIST + np.array([0.01, 0.0, 0.0])) is None   # too short


def test_a_nearer_tilted_cut_takes_the_hand_over():
    cutter = Cutter(NEARER_M + 0.01)
    out = hand_toward_camera(result(), skeleton(), CHAIN, cutter)
    assert out.hand.reason == REASON and out.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_array_equal(out.hand.position, cutter.answer.position)
    assert out.hand_pixel_count == 50 and out.swing_table_size == 3
    np.testing.assert_array_equal(out.wrist.position, WRIST)
    wrist, direction = cutter.calls[-1]
    np.testing.assert_array_equal(wrist, WRIST)
    np.testing.assert_allclose(direction, toward_camera(ELBOW, WRIST))


def test_a_tilted_cut_not_nearer_by_the_margin_leaves_the_forearm_cut():
    before = result()
    out = hand_toward_camera(before, skeleton(), CHAIN, Cutter(NEARER_M - 0.005))
    assert out is before


@pytest.mark.parametrize('reason', ['', 'hand_at_corrected_wrist', 'arm_end_in_front'])
def test_only_hands_cut_at_a_tracked_wrist_are_looked_at(reason):
    cutter = Cutter(0.1)
    before = result(reason)
    assert hand_toward_camera(before, skeleton(), CHAIN, cutter) is before
    assert cutter.calls == []


def test_no_tilted_cut_leaves_the_hand():
    before = result()
    assert hand_toward_camera(before, skeleton(), CHAIN, lambda wrist, direction: None) is before
