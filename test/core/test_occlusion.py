"""Tests of core/occlusion.py: a tracker's wrist hidden behind the body's own surface."""

import numpy as np

from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.occlusion import (HIDDEN, behind_body, depth_around, hidden_guess,
                                        surface_count)
from kinhand_ros.core.types import BodySkeleton, Intrinsics, Method

INTRINSICS = Intrinsics(365.0, 365.0, 256.0, 212.0, 512, 424)
ROI = Roi(150, 200, 270, 320)
ARM = ARMS[Side.LEFT]
GUESS = np.array([0.05, 0.02, 2.40])


def region(surface_m: float) -> BodyRegion:
    shape = (ROI.bottom - ROI.top, ROI.right - ROI.left)
    raw = np.full(shape, surface_m, dtype=np.float32)
    return BodyRegion(ROI, raw > 0, raw.copy(), 'body_index', raw)


def body_region(rng: np.random.Generator) -> BodyRegion:
    """A region of random depths, some off the body (0)."""
    shape = (ROI.bottom - ROI.top, ROI.right - ROI.left)
    raw = (rng.uniform(1.5, 2.5, shape) * (rng.uniform(size=shape) > 0.2)).astype(np.float32)
    return BodyRegion(ROI, raw > 0, raw.copy(), 'body_index', raw)


def test_a_guess_behind_the_torso_is_hidden():
    assert behind_body(region(2.20), INTRINSICS, GUESS)


def test_a_guess_on_or_just_inside_the_surface_or_off_the_body_is_not():
    for surface_m in (2.38, 2.31, 0.0):
        assert not behind_body(region(surface_m), INTRINSICS, GUESS), surface_m
    assert not behind_body(region(2.20), INTRINSICS, np.array([1.5, 0.0, 2.4]))
    assert not behind_body(region(2.20), INTRINSICS, np.array([np.nan, 0.0, 2.4]))


def test_a_hidden_guess_is_kept_only_at_the_forearm_length():
    positions = np.zeros((JOINT_COUNT, 3))
    positions[ARM.elbow] = GUESS + [0.0, -0.26, 0.0]
    positions[ARM.wrist] = GUESS
    skeleton = BodySkeleton(1, positions, np.full(JOINT_COUNT, int(TrackingState.INFERRED),
                                                  dtype=np.uint8))
    kept = hidden_guess(skeleton, ARM, 0.25)
    assert kept is not None and kept.method == Method.TRACKER_FALLBACK and kept.reason == HIDDEN
    np.testing.assert_allclose(kept.position, GUESS)
    assert hidden_guess(skeleton, ARM, 0.15) is None
    assert hidden_guess(skeleton, ARM, 0.40) is None


def test_the_window_is_the_one_around_the_projected_pixel():
    region = body_region(np.random.default_rng(1))
    intrinsics = Intrinsics(365.0, 352.0, 256.0, 212.0, 512, 424)
    rng = np.random.default_rng(2)
    for point in rng.normal(size=(500, 3)) * (0.3, 0.3, 0.5) + (0.0, 0.0, 2.0):
        u, v = intrinsics.project(point)
        row = int(round(float(v))) - region.roi.top
        column = int(round(float(u))) - region.roi.left
        window = depth_around(region, intrinsics, point)
        height, width = region.raw_depth.shape
        if not (0 <= row < height and 0 <= column < width):
            assert window is None
            continue
        want = region.raw_depth[max(0, row - 2):row + 3, max(0, column - 2):column + 3]
        assert window.shape == want.shape and np.shares_memory(window, want)
        np.testing.assert_array_equal(window, want)
    assert depth_around(region, intrinsics, np.array([np.nan, 0.0, 2.0])) is None
    assert depth_around(region, intrinsics, np.array([0.0, 0.0, -2.0])) is None


def test_surface_count_is_numpy_s_count_of_the_band_to_the_last_bit():
    rng = np.random.default_rng(7)
    for _ in range(300):
        depth = rng.uniform(0.5, 4.0, (9, 9)).astype(np.float32)
        depth[rng.uniform(size=depth.shape) < 0.3] = 0.0
        window = depth[2:7, 1:6]
        guess = rng.uniform(0.5, 4.0)
        window[0, 0], window[1, 1] = np.float32(guess - 0.04), np.float32(guess + 0.015)
        for centre in (np.float64(guess), np.float32(guess)):
            low, high = centre - 0.04, centre + 0.015
            expected = np.count_nonzero((window > 0) & (window >= low) & (window <= high))
            assert surface_count(window, float(low), float(high)) == expected
