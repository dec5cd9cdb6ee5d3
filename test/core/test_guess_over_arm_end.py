"""Tests of core/guess_over_arm_end.py: a borne-out guess over the arm's end on a thigh."""

import math

import numpy as np
import pytest

from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.capsules import Capsule, capsule_table
from kinhand_ros.core.guess_over_arm_end import (REASON, THIGH_GAP_M, guess_over_arm_end,
                                                 thigh_gap)
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, Intrinsics, JointEstimate, Method

INTRINSICS = Intrinsics(365.0, 365.0, 256.0, 212.0, 512, 424)
ROI = Roi(150, 200, 270, 320)
CHAIN = ARMS[Side.LEFT]
GUESS = np.array([0.05, 0.02, 1.5])
GUESS_WRIST = GUESS + [0.0, -0.08, 0.0]
# The arm's end, 3 cm low and toward the camera of the guess (on the thigh's surface).
END = GUESS + [0.0, 0.03, -0.03]
THIGH_RADIUS_M = 0.075


def thighs(gap_m: float) -> np.ndarray:
    """A thigh along x whose capsule's surface lies ``gap_m`` below the arm's end."""
    below = END + [0.0, THIGH_RADIUS_M + gap_m, 0.0]
    return capsule_table((Capsule(below - [0.2, 0.0, 0.0], below + [0.2, 0.0, 0.0],
                                  THIGH_RADIUS_M),))


def region(surface_m: float = 1.48) -> BodyRegion:
    """A body whose surface lies at ``surface_m`` over its whole region of interest."""
    shape = (ROI.bottom - ROI.top, ROI.right - ROI.left)
    raw = np.full(shape, surface_m, dtype=np.float32)
    return BodyRegion(ROI, raw > 0, raw.copy(), 'body_index', raw)


def skeleton(hand_state: int = TrackingState.INFERRED) -> BodySkeleton:
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 2.0
    positions[CHAIN.hand] = GUESS
    positions[CHAIN.wrist] = GUESS_WRIST
    positions[CHAIN.elbow] = GUESS_WRIST + [0.0, -0.25, 0.0]
    states = np.full(JOINT_COUNT, TrackingState.TRACKED, dtype=np.uint8)
    states[CHAIN.hand], states[CHAIN.wrist] = hand_state, TrackingState.INFERRED
    return BodySkeleton(1, positions, states)


def end_result(reason: str = 'arm_end_in_front', end=END) -> ArmResult:
    wrist = JointEstimate(GUESS_WRIST + [0.0, 0.01, -0.01], Method.DEPTH_REFINED, 'wrist_on_arm')
    return ArmResult(Side.LEFT, wrist, JointEstimate(np.array(end, np.float64),
                                                     Method.DEPTH_CENTROID, reason), 3, 120)


def run(result=None, gap_m=0.01, surface_m=1.48, fits=True, body=None):
    calls = []

    def wrist_fits_arm() -> bool:
        calls.append(1)
        return fits
    out = guess_over_arm_end(result or end_result(), body or skeleton(), CHAIN,
                             np.ones(JOINT_COUNT, dtype=bool), region(surface_m), INTRINSICS,
                             wrist_fits_arm, thighs(gap_m))
    return out, calls


@pytest.mark.parametrize('reason', ['arm_end_in_front', 'arm_end', 'arm_end_behind_search'])
def test_an_arm_end_on_a_thigh_gives_way_to_a_borne_out_guess_and_its_wrist(reason):
    out, calls = run(end_result(reason))
    np.testing.assert_array_equal(out.hand.position, GUESS)
    assert out.hand.method == Method.DEPTH_REFINED and out.hand.reason == REASON
    np.testing.assert_array_equal(out.wrist.position, GUESS_WRIST)
    assert out.wrist.reason == 'tracker_wrist_on_arm'
    assert (out.swing_table_size, out.hand_pixel_count) == (3, 120)
    assert calls == [1]


def test_an_arm_end_off_the_thighs_keeps_its_hand():
    result = end_result()
    out, calls = run(result, gap_m=THIGH_GAP_M + 0.02)
    assert out is result and calls == []


@pytest.mark.parametrize('surface_m', [0.0, 1.43, 1.53])
def test_a_guess_the_depth_does_not_bear_out_is_not_taken(surface_m):
    result = end_result()
    out, calls = run(result, surface_m=surface_m)
    assert out is result and calls == []


def test_a_guess_far_from_the_end_a_wrist_off_the_arm_or_another_hand_are_not_taken():
    far = end_result(end=GUESS + [0.0, 0.05, 0.0])
    assert run(far)[0] is far
    result = end_result()
    out, calls = run(result, fits=False)
    assert out is result and calls == [1]
    searched = end_result('')
    assert run(searched)[0] is searched
    tracked = end_result()
    assert run(tracked, body=skeleton(TrackingState.TRACKED))[0] is tracked


def test_thigh_gap_is_the_distance_outside_the_nearest_capsule():
    assert thigh_gap(END, thighs(0.03)) == pytest.approx(0.03)
    assert thigh_gap(END, np.zeros((0, 8))) == math.inf
