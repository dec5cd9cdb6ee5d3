"""Tests of kinhand_ros.core.arm_segmentation: blocks, H_d, eq. 1, Otsu (eq. 2-7), regions."""

import cv2
import numpy as np
import pytest

from kinhand_ros.core import arm_segmentation as seg


def brute_force_otsu(counts: np.ndarray) -> int:
    """Eq. 2-7 written out term by term, for every t."""
    counts = counts.astype(np.float64)
    probability = counts / counts.sum()
    levels = np.arange(len(counts))
    best, best_t = -1.0, 0
    for t in range(len(counts) - 1):
        p_b = probability[:t + 1].sum()
        p_a = probability[t + 1:].sum()
        if p_a <= 0 or p_b <= 0:
            continue
        w_b = (levels[:t + 1] * probability[:t + 1]).sum() / p_b
        w_a = (levels[t + 1:] * probability[t + 1:]).sum() / p_a
        w_0 = (levels * probability).sum()
        variance = p_a * (w_a - w_0) ** 2 + p_b * (w_b - w_0) ** 2
        if variance > best:
            best, best_t = variance, t
    return best_t


def test_otsu_splits_a_bimodal_block_histogram_between_its_modes():
    levels = np.arange(60)
    counts = (1 + np.rint(200 * np.exp(-0.5 * ((levels - 15) / 3.0) ** 2))
              + np.rint(120 * np.exp(-0.5 * ((levels - 42) / 4.0) ** 2))).astype(np.int64)
    threshold = seg.otsu_threshold(counts)
    assert 20 <= threshold <= 36
    assert threshold == brute_force_otsu(counts)


def test_otsu_agrees_with_opencv():
    rng = np.random.default_rng(3)
    values = np.concatenate([rng.normal(60, 10, 3000), rng.normal(170, 15, 2000)])
    image = np.clip(np.rint(values), 0, 255).astype(np.uint8).reshape(50, 100)
    expected, _ = cv2.threshold(image, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    counts = np.bincount(image.ravel(), minlength=256)
    assert seg.otsu_threshold(counts) == int(expected)


def test_otsu_of_two_spikes_and_of_nothing():
    counts = np.zeros(10, dtype=np.int64)
    assert seg.otsu_threshold(counts) is None
    counts[[2, 7]] = 50
    assert 2 <= seg.otsu_threshold(counts) < 7
    single = np.zeros(10, dtype=np.int64)
    single[4] = 9
    assert seg.otsu_threshold(single) == 4


def test_torso_removal_removes_the_dominant_depth_and_its_relief():
    counts = np.array([3, 4, 0, 1, 10, 40, 12, 2, 5])
    remaining, peak = seg.remove_dominant_depth(counts, half_width_bins=1)
    assert peak == 5
    np.testing.assert_array_equal(remaining, [3, 4, 0, 1, 0, 0, 0, 2, 5])
    np.testing.assert_array_equal(counts, [3, 4, 0, 1, 10, 40, 12, 2, 5])  # input untouched
    empty, peak = seg.remove_dominant_depth(np.zeros(0, dtype=np.int64), 1)
    assert peak == -1 and empty.size == 0


def synthetic_body() -> tuple[np.ndarray, np.ndarray]:
    """A torso plane at 2.0 m with an arm bar at 1.6 m in front of it and a leg at 2.3 m."""
    depth = np.zeros((96, 64), dtype=np.float32)
    depth[8:88, 8:56] = 2.0
    depth[40:56, 20:44] = 1.6
    depth[80:96, 8:20] = 2.3
    return depth, depth > 0


def test_pyramid_blocks_are_uniform_in_depth():
    depth, mask = synthetic_body()
    blocks = seg.pyramid_blocks(depth, mask, block_size=4, levels=3, tolerance_m=0.03)
    assert blocks.depth.shape == (24, 16)
    values = blocks.depth[np.isfinite(blocks.depth)]
    # Blocks never mix the arm with the torso: every block depth is one of the surfaces.
    assert np.all(np.isclose(values[:, None], [1.6, 2.0, 2.3], atol=1e-6).any(axis=1))
    assert blocks.depth[12, 8] == pytest.approx(1.6)
    assert blocks.depth[5, 5] == pytest.approx(2.0)
    assert np.isnan(blocks.depth[0, 0])


def test_pyramid_blocks_of_an_odd_sized_crop():
    depth = np.full((37, 23), 1.5, dtype=np.float32)
    blocks = seg.pyramid_blocks(depth, depth > 0, block_size=4, levels=2, tolerance_m=0.03)
    assert blocks.depth.shape == (10, 6)
    assert np.nanmax(np.abs(blocks.depth - 1.5)) < 1e-6


def test_block_histogram_counts_blocks_by_depth():
    depth, mask = synthetic_body()
    blocks = seg.pyramid_blocks(depth, mask, 4, 1, 0.03)
    counts, start = seg.block_histogram(blocks, bin_m=0.1)
    assert start == pytest.approx(1.6)
    assert counts.sum() == np.isfinite(blocks.depth).sum()
    assert counts[0] == 4 * 6          # the arm: 16 x 24 pixels in 4-pixel blocks
    assert counts.argmax() == 4        # the torso, at 2.0 m


def test_split_puts_the_arm_in_region_b_and_the_torso_in_region_a():
    depth, mask = synthetic_body()
    split = seg.split_arm_depth(depth, mask, 4, 2, 0.03, 0.02, 0.06)
    assert split.torso_depth_m == pytest.approx(2.0, abs=0.02)
    assert 1.6 < split.threshold_m <= 1.94
    region_b = mask & (depth < split.threshold_m)
    np.testing.assert_array_equal(region_b, depth == np.float32(1.6))


def test_split_of_a_body_without_an_arm_in_front_never_takes_the_torso():
    depth = np.zeros((64, 64), dtype=np.float32)
    depth[:, :] = 2.0
    depth[50:, :] = 2.4
    split = seg.split_arm_depth(depth, depth > 0, 4, 2, 0.03, 0.02, 0.06)
    assert split.threshold_m is not None
    assert not (depth < split.threshold_m).any()


def test_arm_region_keeps_only_what_touches_the_forearm():
    candidates = np.zeros((30, 30), dtype=bool)
    candidates[2:10, 2:10] = True       # the arm
    candidates[20:28, 20:28] = True     # something else in front of the body
    region = seg.arm_region(candidates, np.array([[5, 5]]))
    np.testing.assert_array_equal(region[2:10, 2:10], True)
    assert not region[20:28, 20:28].any()
    assert not seg.arm_region(candidates, np.zeros((0, 2), dtype=np.int64)).any()
    assert not seg.arm_region(candidates, np.array([[15, 15]])).any()


def test_split_on_the_mask_box_equals_the_split_on_the_whole_crop():
    depth, mask = synthetic_body()
    # The same body inside a wider, mostly empty crop, off the block grid.
    wide_depth = np.zeros((130, 150), dtype=np.float32)
    wide_depth[13:13 + 96, 37:37 + 64] = depth
    wide_mask = wide_depth > 0
    wide = seg.split_arm_depth(wide_depth, wide_mask, 4, 2, 0.03, 0.02, 0.06)
    boxed = seg.split_arm_depth(wide_depth, wide_mask, 4, 2, 0.03, 0.02, 0.06,
                                box=(21, 45, 109, 93))
    full_grid = seg.pyramid_blocks(wide_depth, wide_mask, 4, 2, 0.03)
    for split in (wide, boxed):
        top, left = split.blocks.origin
        assert top % 8 == 0 and left % 8 == 0
        rows, cols = split.blocks.depth.shape
        window = full_grid.depth[top // 4:top // 4 + rows, left // 4:left // 4 + cols]
        np.testing.assert_array_equal(split.blocks.depth, window)
        assert np.isfinite(window).sum() == np.isfinite(full_grid.depth).sum()
    assert wide.threshold_m is not None and wide.threshold_m == boxed.threshold_m
    # The threshold of the blocks of the whole crop, taken directly.
    counts, start = seg.block_histogram(full_grid, 0.02)
    remaining, peak = seg.remove_dominant_depth(counts, 3)
    threshold = start + (seg.otsu_threshold(remaining) + 1) * 0.02
    assert wide.threshold_m == pytest.approx(min(threshold, start + (peak - 3) * 0.02))


def test_split_of_an_empty_mask_has_no_threshold():
    depth = np.zeros((40, 40), dtype=np.float32)
    split = seg.split_arm_depth(depth, depth > 0, 4, 2, 0.03, 0.02, 0.06)
    assert split.threshold_m is None and split.torso_depth_m is None


def test_arm_region_equals_opencvs_connected_components_touching_the_seeds():
    rng = np.random.default_rng(5)
    for trial in range(20):
        candidates = rng.random((30, 41)) < 0.45
        seeds = np.stack([rng.integers(-2, 32, 6), rng.integers(-2, 43, 6)], axis=1)
        count, labels = cv2.connectedComponents(candidates.view(np.uint8), connectivity=8)
        inside = ((seeds[:, 0] >= 0) & (seeds[:, 0] < 30)
                  & (seeds[:, 1] >= 0) & (seeds[:, 1] < 41))
        touched = set(labels[seeds[inside, 0], seeds[inside, 1]].tolist()) - {0}
        expected = np.isin(labels, sorted(touched)) & candidates
        np.testing.assert_array_equal(seg.arm_region(candidates, seeds), expected,
                                      err_msg=f'trial {trial}')


def test_region_b_is_the_arm_region_of_the_body_pixels_in_front_of_the_threshold():
    rng = np.random.default_rng(8)
    for trial in range(20):
        # A crop of a larger image (not contiguous), as the corrector passes it.
        depth = rng.uniform(1.0, 3.0, (40, 50)).astype(np.float32)[3:33, 4:45]
        mask = (rng.random((40, 50)) < 0.8)[3:33, 4:45]
        # A threshold that a float32 depth equals after rounding, in a few trials.
        threshold = float(depth[5, 5]) + (1e-9 if trial % 2 else 0.0)
        seeds = np.stack([rng.integers(-2, 32, 6), rng.integers(-2, 43, 6)], axis=1)
        expected = seg.arm_region(mask & (depth < threshold), seeds)
        np.testing.assert_array_equal(
            seg.front_connected_to(mask, depth, np.float32(threshold), seeds), expected,
            err_msg=f'trial {trial}')
    assert not seg.front_connected_to(mask, depth, np.float32(2.0),
                                      np.zeros((0, 2), dtype=np.int64)).any()
