"""Tests of kinhand_ros.core.body_region: region of interest, body index, depth band, filter."""

import cv2
import numpy as np
import pytest

from kinhand_ros.core import body_region as br
from kinhand_ros.core.joints import Joint
from kinhand_ros.core.types import BodySkeleton, Intrinsics

INTRINSICS = Intrinsics(fx=200.0, fy=200.0, cx=80.0, cy=60.0, width=160, height=120)


def skeleton_at(z: float) -> BodySkeleton:
    positions = np.zeros((25, 3))
    positions[:, 2] = z
    positions[Joint.SPINE_BASE] = (0.0, 0.25, z)
    positions[Joint.SPINE_SHOULDER] = (0.0, -0.2, z)
    positions[Joint.NECK] = (0.0, -0.25, z)
    positions[Joint.SHOULDER_LEFT] = (0.15, -0.18, z)
    positions[Joint.SHOULDER_RIGHT] = (-0.15, -0.18, z)
    positions[Joint.HIP_LEFT] = (0.08, 0.25, z)
    positions[Joint.HIP_RIGHT] = (-0.08, 0.25, z)
    return BodySkeleton(5, positions, np.full(25, 2, dtype=np.uint8))


def scene() -> tuple[np.ndarray, np.ndarray]:
    """A torso at 2 m (pixels 20..99 x 55..104), a wall at 4 m, an object at 2 m aside."""
    depth = np.full((120, 160), 4000, dtype=np.uint16)
    index = np.full((120, 160), 255, dtype=np.uint8)
    depth[20:100, 55:105] = 2000
    index[20:100, 55:105] = 3
    depth[30:60, 130:150] = 2000     # not the body: same depth, not connected
    depth[50, 70] = 3500             # a flying pixel on the torso
    return depth, index


def test_roi_covers_the_joints_and_stays_in_the_image():
    roi = br.body_roi(skeleton_at(2.0), INTRINSICS, margin_m=0.1, reach_m=0.5)
    assert roi.top <= 25 and roi.left >= 0 and roi.bottom <= 120 and roi.right <= 160
    assert roi.left <= 80 - 0.15 * 100 - 10 and roi.right >= 80 + 0.15 * 100 + 10
    nothing = BodySkeleton(1, np.full((25, 3), np.nan), np.zeros(25, dtype=np.uint8))
    assert br.body_roi(nothing, INTRINSICS, 0.1, 0.5) is None


def test_body_index_region_is_the_index_mask_and_the_filter_removes_the_flying_pixel():
    depth, index = scene()
    roi = br.Roi(0, 0, 120, 160)
    region = br.extract_body_region(depth, 0.001, skeleton_at(2.0), INTRINSICS, roi, 5, 0.4,
                                    index, None)
    assert region.source == 'body_index'
    np.testing.assert_array_equal(region.mask, index == 3)
    assert region.depth[50, 70] == pytest.approx(2.0)
    assert region.raw_depth[50, 70] == pytest.approx(3.5)
    # The filter keeps the edges: the torso's outer pixels keep their depth.
    assert region.depth[20, 55] == pytest.approx(2.0)
    assert np.all(region.depth[~region.mask] == 0)


def test_depth_band_region_keeps_the_connected_torso_only():
    depth, _ = scene()
    roi = br.Roi(0, 0, 120, 160)
    region = br.extract_body_region(depth, 0.001, skeleton_at(2.0), INTRINSICS, roi, 5, 0.4)
    assert region.source == 'depth_band'
    assert region.mask[20:100, 55:105].mean() > 0.99
    assert not region.mask[30:60, 130:150].any()    # same depth, not connected
    assert not region.mask[0:10, :].any()           # the wall


def test_body_index_value_is_matched_from_the_skeleton():
    _, index = scene()
    roi = br.Roi(0, 0, 120, 160)
    assert br.match_body_index(index, skeleton_at(2.0), INTRINSICS, roi) == 3
    assert br.match_body_index(np.full((120, 160), 255, np.uint8), skeleton_at(2.0), INTRINSICS,
                               roi) is None


def reference_roi(skeleton, intrinsics, margin_m, reach_m):
    """``body_roi`` in numpy, as it was written before it was compiled."""
    positions = skeleton.positions
    usable = (np.all(np.isfinite(positions), axis=1) & (positions[:, 2] > 0.1)
              & (skeleton.states >= 1))
    if not usable.any():
        return None
    elbows = [joint for joint in (Joint.ELBOW_LEFT, Joint.ELBOW_RIGHT) if usable[joint]]
    points = np.concatenate([positions[usable], positions[elbows]])
    radii = np.full(len(points), margin_m)
    radii[len(points) - len(elbows):] = reach_m
    z = points[:, 2]
    u = intrinsics.fx * points[:, 0] / z + intrinsics.cx
    v = intrinsics.fy * points[:, 1] / z + intrinsics.cy
    radius = radii * intrinsics.fx / z
    width, height = intrinsics.width, intrinsics.height

    def bounded(value, limit):
        return min(max(value, -2.0), limit + 2.0)
    left = int(np.floor(bounded(float((u - radius).min()), width)))
    right = int(np.ceil(bounded(float((u + radius).max()), width))) + 1
    top = int(np.floor(bounded(float((v - radius).min()), height)))
    bottom = int(np.ceil(bounded(float((v + radius).max()), height))) + 1
    roi = br.Roi(min(max(top, 0), height), min(max(left, 0), width),
                 min(max(bottom, 0), height), min(max(right, 0), width))
    return None if roi.is_empty() else roi


def test_the_compiled_roi_and_usable_joints_equal_numpy():
    rng = np.random.default_rng(10)
    for trial in range(300):
        positions = skeleton_at(rng.uniform(0.5, 5.0)).positions
        positions = positions + rng.normal(0, 0.2 + trial % 3, positions.shape)
        positions[rng.random(25) < 0.05, rng.integers(0, 3)] = np.nan
        states = rng.choice([0, 1, 2], size=25, p=[0.3, 0.3, 0.4]).astype(np.uint8)
        skeleton = BodySkeleton(5, positions, states)
        usable = br.usable_joints(skeleton)
        np.testing.assert_array_equal(
            usable, np.all(np.isfinite(positions), axis=1) & (positions[:, 2] > 0.1)
            & np.all(np.abs(positions) < br.MAX_JOINT_M, axis=1) & (states >= 1))
        assert br.body_roi(skeleton, INTRINSICS, 0.1, 0.55) == reference_roi(
            skeleton, INTRINSICS, 0.1, 0.55), trial


def test_a_joint_beyond_any_depth_camera_is_not_usable():
    skeleton = skeleton_at(2.0)
    positions = skeleton.positions.copy()
    positions[3] = (0.1, 0.2, 1e200)       # its square would overflow
    positions[4] = (-1e160, 0.2, 2.0)
    positions[5] = (0.1, 60.0, 2.0)
    usable = br.usable_joints(BodySkeleton(5, positions, skeleton.states))
    assert not usable[3:6].any() and usable[6:].all() and usable[:3].all()


def reference_match(crop, seeds):
    """The body index value under most seed pixels, with numpy (None for background only)."""
    if len(seeds) == 0:
        return None
    values = crop[seeds[:, 0], seeds[:, 1]]
    values = values[values != br.NO_BODY]
    return int(np.bincount(values).argmax()) if values.size else None


def test_the_compiled_match_equals_the_bincount_of_the_joint_pixels():
    rng = np.random.default_rng(9)
    for trial in range(200):
        index = rng.choice([0, 1, 2, 255], size=(140, 180), p=[0.2, 0.2, 0.1, 0.5]).astype(
            np.uint8)
        skeleton = skeleton_at(rng.uniform(1.0, 4.0))
        positions = skeleton.positions + rng.normal(0, 0.3, skeleton.positions.shape)
        states = rng.choice([0, 1, 2], size=25).astype(np.uint8)
        skeleton = BodySkeleton(5, positions, states)
        roi = br.Roi(int(rng.integers(0, 30)), int(rng.integers(0, 30)), 120, 160)
        crop = index[roi.top:roi.bottom, roi.left:roi.right]
        usable = br.usable_joints(skeleton)
        want = reference_match(crop, br.joint_pixels(skeleton, br._SEED_JOINTS, INTRINSICS, roi,
                                                     usable))
        assert br.match_body_index(crop, skeleton, INTRINSICS, roi, usable) == want, trial


def test_float_depth_with_nan_is_accepted():
    depth, index = scene()
    metres = depth.astype(np.float32) * 0.001
    metres[25, 60] = np.nan
    region = br.extract_body_region(metres, 1.0, skeleton_at(2.0), INTRINSICS,
                                    br.Roi(0, 0, 120, 160), 7, 0.4, index, 3)
    assert np.all(np.isfinite(region.depth))
    assert not region.mask[25, 60]
    assert region.depth[50, 70] == pytest.approx(2.0)


def test_filtering_only_the_body_box_equals_filtering_the_whole_crop():
    depth, index = scene()
    rng = np.random.default_rng(6)
    noisy = depth.astype(np.int64) + rng.integers(-40, 40, depth.shape)
    noisy[rng.random(depth.shape) < 0.05] = 0
    noisy = noisy.astype(np.uint16)
    roi = br.Roi(5, 10, 118, 150)
    region = br.extract_body_region(noisy, 0.001, skeleton_at(2.0), INTRINSICS, roi, 5, 0.4,
                                    index, 3)
    # The same steps on the whole crop, written out.
    raw = noisy[roi.slices]
    mask = (index[roi.slices] == 3) & (raw > 0)
    masked = np.where(mask, raw, 0).astype(np.uint16)
    filtered = cv2.medianBlur(masked, 5)
    filtered = np.where(filtered > 0, filtered, masked)
    expected = np.where(mask, filtered.astype(np.float32) * np.float32(0.001), 0)
    np.testing.assert_array_equal(region.mask, mask)
    np.testing.assert_array_equal(region.depth, expected)
    np.testing.assert_array_equal(region.raw_depth, masked.astype(np.float32) * np.float32(0.001))
    box = region.box
    assert mask[box.top:box.bottom, box.left:box.right].sum() == mask.sum()


def test_a_region_without_body_pixels_is_empty():
    depth, index = scene()
    region = br.extract_body_region(depth, 0.001, skeleton_at(2.0), INTRINSICS,
                                    br.Roi(0, 0, 120, 160), 5, 0.4, index, 7)
    assert not region.mask.any() and not region.depth.any() and region.box.is_empty()
