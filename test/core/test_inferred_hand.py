"""Tests of core/inferred_hand.py: the tracker's INFERRED hand where the depth bears it out."""

import numpy as np
import pytest

from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.inferred_hand import agreed_hand, guess_on_hand
from kinhand_ros.core.types import Intrinsics

INTRINSICS = Intrinsics(365.0, 365.0, 256.0, 212.0, 512, 424)
ROI = Roi(150, 200, 270, 320)
HAND = np.array([0.05, 0.02, 1.5])
WRIST = HAND + [0.0, -0.08, 0.0]


def region(surface_m: float) -> BodyRegion:
    """A body whose surface lies at ``surface_m`` over its whole region of interest."""
    shape = (ROI.bottom - ROI.top, ROI.right - ROI.left)
    raw = np.full(shape, surface_m, dtype=np.float32)
    return BodyRegion(ROI, raw > 0, raw.copy(), 'body_index', raw)


def fits(value: bool = True):
    calls = []

    def wrist_fits_arm() -> bool:
        calls.append(1)
        return value
    return wrist_fits_arm, calls


def test_a_guess_just_behind_the_surface_near_its_wrist_is_on_the_hand():
    assert guess_on_hand(region(1.48), INTRINSICS, HAND, WRIST)


@pytest.mark.parametrize('surface_m', [0.0, 1.40, 1.53])
def test_a_guess_in_mid_air_inside_the_body_or_in_front_of_it_is_not(surface_m):
    # No surface (mid-air), a surface 10 cm in front (a guess inside the torso), or one
    # behind it (the guess floats in front of what is seen).
    assert not guess_on_hand(region(surface_m), INTRINSICS, HAND, WRIST)


def test_a_guess_far_from_its_wrist_or_outside_the_region_is_not():
    assert not guess_on_hand(region(1.48), INTRINSICS, HAND, HAND + [0.0, -0.25, 0.0])
    outside = np.array([1.0, 0.0, 1.5])   # projects right of the region
    assert not guess_on_hand(region(1.48), INTRINSICS, outside, outside + [0.0, -0.08, 0.0])


def test_an_agreeing_guess_borne_out_by_the_depth_is_averaged_with_the_depth():
    found = HAND + [0.02, -0.01, 0.03]
    wrist_fits_arm, calls = fits()
    mean = agreed_hand(region(1.48), INTRINSICS, HAND, found, WRIST, wrist_fits_arm)
    np.testing.assert_allclose(mean, (HAND + found) / 2)
    assert calls == [1]


def test_a_guess_the_depth_does_not_bear_out_is_not_used():
    found = HAND + [0.02, -0.01, 0.03]
    assert agreed_hand(region(1.48), INTRINSICS, HAND, found, WRIST, fits(False)[0]) is None
    # A guess 5 cm from the depth's hand on one axis: not checked any further.
    wrist_fits_arm, calls = fits()
    assert agreed_hand(region(1.48), INTRINSICS, HAND, HAND + [0.05, 0.0, 0.0], WRIST,
                       wrist_fits_arm) is None
    assert calls == []
    # Inside the body: the arm's points are never gathered.
    assert agreed_hand(region(1.40), INTRINSICS, HAND, found, WRIST, wrist_fits_arm) is None
    assert calls == []
    assert agreed_hand(region(1.48), INTRINSICS, HAND, np.full(3, np.nan), WRIST,
                       wrist_fits_arm) is None
