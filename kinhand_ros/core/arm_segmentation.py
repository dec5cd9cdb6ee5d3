"""Step 2 of the paper: the arm's depth image, split from the body by Otsu's threshold.

The body's depth is divided into uniform depth blocks by a pyramid (quadtree) segmentation;
the histogram H_d of block depths is taken; its dominant depth, the torso's, is removed
(eq. 1); Otsu's between-class variance (eq. 2-7) over what remains gives the depth T that
separates the body (region A, deeper than T) from the arm in front of it (region B). Each
arm's region is the part of B connected to that arm's elbow and forearm.
"""

from dataclasses import dataclass
from typing import Optional

import cv2
import numba
import numpy as np


@dataclass(frozen=True)
class BlockDepths:
    """The pyramid segmentation of a crop, on the grid of its finest blocks.

    Attributes:
        depth: (rows, cols) float32 depth (metres) of the uniform block each finest block
            belongs to; NaN where the block holds no body pixel.
        block_size: side of a finest block in pixels.
        origin: (row, column) of the first block's top left pixel in the crop.
    """

    depth: np.ndarray
    block_size: int
    origin: tuple[int, int] = (0, 0)


@dataclass(frozen=True)
class ArmSplit:
    """The result of step 2 for one body.

    Attributes:
        threshold_m: Otsu's depth T; region B (the arm) is the body nearer than this.
            None when the histogram could not be split.
        torso_depth_m: the dominant (torso) depth removed by eq. 1, or None.
        blocks: the block segmentation the histogram was taken from.
        front_m: where the arm's points are in front of the body when the dominant depth
            is not the torso's (``torso_front``); None: in front of ``threshold_m``.
    """

    threshold_m: Optional[float]
    torso_depth_m: Optional[float]
    blocks: BlockDepths
    front_m: Optional[float] = None


def pyramid_blocks(depth: np.ndarray, mask: np.ndarray, block_size: int, levels: int,
                   tolerance_m: float) -> BlockDepths:
    """Pyramid segmentation into uniform depth blocks.

    Starting from blocks of ``block_size * 2**(levels - 1)`` pixels, a block whose body
    pixels span more than ``tolerance_m`` in depth is split into four, down to
    ``block_size``; every block gets the mean depth of its body pixels.

    Args:
        depth: (h, w) depth in metres.
        mask: (h, w) bool, the body's pixels.
        block_size: side of the finest blocks, pixels.
        levels: pyramid levels (1 = a plain grid of finest blocks).
        tolerance_m: the largest depth spread of a uniform block.

    Returns:
        The depth of every finest block (NaN where empty); the grid covers the crop padded
        to whole blocks of the coarsest level.
    """
    return BlockDepths(_block_depths(np.ascontiguousarray(depth, dtype=np.float32),
                                     np.ascontiguousarray(mask, dtype=np.bool_),
                                     int(block_size), int(levels), np.float32(tolerance_m)),
                       block_size)


@numba.njit(cache=True, nogil=True)
def _block_depths(depth: np.ndarray, mask: np.ndarray, block_size: int, levels: int,
                  tolerance: np.float32) -> np.ndarray:
    """``pyramid_blocks`` compiled: the statistics of every finest block in one pass over the
    pixels, then the pyramid from the coarsest level down on those."""
    cell = block_size * 2 ** (levels - 1)
    height, width = depth.shape
    block_rows = -(-height // cell) * (cell // block_size)
    block_cols = -(-width // cell) * (cell // block_size)
    count = np.zeros((block_rows, block_cols), np.int64)
    total = np.zeros((block_rows, block_cols), np.float64)
    low = np.full((block_rows, block_cols), np.float32(np.inf))
    high = np.full((block_rows, block_cols), np.float32(-np.inf))
    # Each column's block looked up, not divided out per pixel.
    block_of = np.empty(width, np.int64)
    for col in range(width):
        block_of[col] = col // block_size
    for row in range(height):
        block_row = row // block_size
        row_count, row_total = count[block_row], total[block_row]
        row_low, row_high = low[block_row], high[block_row]
        for col in range(width):
            if mask[row, col]:
                block_col = block_of[col]
                value = depth[row, col]
                row_count[block_col] += 1
                row_total[block_col] += value
                row_low[block_col] = min(row_low[block_col], value)
                row_high[block_col] = max(row_high[block_col], value)
    result = np.full((block_rows, block_cols), np.float32(np.nan))
    assigned = np.zeros((block_rows, block_cols), np.bool_)
    for level in range(levels - 1, -1, -1):
        span = 2 ** level
        for top in range(0, block_rows, span):
            for left in range(0, block_cols, span):
                pixels = 0
                depth_sum = 0.0
                lowest = np.float32(np.inf)
                highest = np.float32(-np.inf)
                for row in range(top, top + span):
                    for col in range(left, left + span):
                        pixels += count[row, col]
                        depth_sum += total[row, col]
                        lowest = min(lowest, low[row, col])
                        highest = max(highest, high[row, col])
                if pixels == 0 or (level > 0 and highest - lowest > tolerance):
                    continue
                mean = np.float32(depth_sum / pixels)
                for row in range(top, top + span):
                    for col in range(left, left + span):
                        if not assigned[row, col] and count[row, col] > 0:
                            result[row, col] = mean
                            assigned[row, col] = True
    return result


def block_histogram(blocks: BlockDepths, bin_m: float) -> tuple[np.ndarray, float]:
    """The histogram H_d of block depths (one count per finest block, i.e. by area).

    Returns:
        (counts, start_m): bin i covers [start_m + i * bin_m, start_m + (i + 1) * bin_m).
    """
    counts, start = _histogram(np.ascontiguousarray(blocks.depth, dtype=np.float32),
                               np.float32(bin_m))
    return counts, float(start)


@numba.njit(cache=True, nogil=True)
def _histogram(depth: np.ndarray, bin_m: np.float32) -> tuple[np.ndarray, np.float32]:
    """``block_histogram`` of a block-depth grid, in float32 like the grid."""
    lowest = np.float32(np.inf)
    for value in depth.flat:
        if np.isfinite(value):
            lowest = min(lowest, value)
    if not np.isfinite(lowest):
        return np.zeros(0, np.int64), np.float32(0.0)
    # The small offset keeps depths that lie on a bin edge (up to rounding) in the upper bin.
    offset = np.float32(1e-6)
    start = np.float32(np.floor(lowest / bin_m + offset) * bin_m)
    indices = np.empty(depth.size, np.int64)
    count = 0
    for value in depth.flat:
        if np.isfinite(value):
            indices[count] = max(np.int64(np.floor((value - start) / bin_m + offset)), 0)
            count += 1
    return np.bincount(indices[:count]), start


def remove_dominant_depth(counts: np.ndarray, half_width_bins: int) -> tuple[np.ndarray, int]:
    """Eq. 1: remove the dominant (torso) depth from the histogram.

    The torso is the body's largest flat part, so its depth is the histogram's peak; the
    peak bin and ``half_width_bins`` on each side of it (the torso's own relief) are removed.

    Returns:
        (remaining counts, index of the dominant bin); the index is -1 for an empty input.
    """
    remaining, peak = _remove_dominant(np.asarray(counts), int(half_width_bins))
    return remaining, int(peak)


@numba.njit(cache=True, nogil=True)
def _remove_dominant(counts: np.ndarray, half_width_bins: int) -> tuple[np.ndarray, int]:
    remaining = counts.copy()
    if counts.size == 0 or counts.max() <= 0:
        return remaining, -1
    peak = int(np.argmax(counts))
    remaining[max(0, peak - half_width_bins):peak + half_width_bins + 1] = 0
    return remaining, peak


def otsu_threshold(counts: np.ndarray) -> Optional[int]:
    """Eq. 2-7: Otsu's threshold over a histogram.

    Region B holds bins 0..t and region A bins t+1..L-1; the returned t maximises the
    between-class variance sigma^2(t) = P_A (w_A - w_0)^2 + P_B (w_B - w_0)^2.

    Returns:
        t, or None when the histogram is empty.
    """
    threshold = _otsu(np.asarray(counts, dtype=np.float64).reshape(-1))
    return None if threshold < 0 else int(threshold)


@numba.njit(cache=True, nogil=True)
def _otsu(counts: np.ndarray) -> int:
    """``otsu_threshold`` with -1 for an empty histogram."""
    total = counts.sum()
    if counts.size == 0 or not total > 0:
        return -1
    best, best_variance = -1, -1.0
    p_b = 0.0
    moment_b = 0.0
    moment_all = 0.0
    for level in range(counts.size):
        moment_all += level * (counts[level] / total)
    mean_all = moment_all                              # eq. 5, w_0
    for level in range(counts.size):
        probability = counts[level] / total            # eq. 2
        p_b += probability                             # eq. 3, P_B
        p_a = 1.0 - p_b
        moment_b += level * probability
        if p_a > 1e-12 and p_b > 1e-12:
            mean_b = moment_b / p_b                    # eq. 4
            mean_a = (mean_all - moment_b) / p_a
            variance = (p_a * (mean_a - mean_all) ** 2
                        + p_b * (mean_b - mean_all) ** 2)  # eq. 6
            if variance > best_variance:               # eq. 7: the first maximum
                best, best_variance = level, variance
    if best < 0:
        # One occupied level: everything is region B.
        for level in range(counts.size - 1, -1, -1):
            if counts[level] != 0:
                return level
    return best


def split_arm_depth(depth: np.ndarray, mask: np.ndarray, block_size: int, levels: int,
                    tolerance_m: float, bin_m: float, torso_half_width_m: float,
                    box: Optional[tuple[int, int, int, int]] = None) -> ArmSplit:
    """Step 2 on one body: blocks, H_d, torso removal, Otsu.

    Args:
        depth: (h, w) median-filtered body depth, metres.
        mask: (h, w) bool body pixels.
        block_size: finest block side, pixels.
        levels: pyramid levels.
        tolerance_m: depth spread of a uniform block.
        bin_m: bin width of H_d.
        torso_half_width_m: depth removed on each side of the dominant depth.
        box: optional (top, left, bottom, right) bounding box of ``mask``; computed when
            None.

    Returns:
        The split; ``threshold_m`` is None when nothing remains after removing the torso.
    """
    if box is None:
        left, top, width, height = cv2.boundingRect(mask.view(np.uint8))
        box = (top, left, top + height, left + width)
    # The blocks outside the mask's box are empty: only the box, on the crop's own block
    # grid, is segmented.
    cell = block_size * 2 ** (levels - 1)
    top, left = box[0] - box[0] % cell, box[1] - box[1] % cell
    half_width = int(round(torso_half_width_m / bin_m))
    # The blocks, H_d, the torso's removal and Otsu in one compiled call: the same as
    # pyramid_blocks, block_histogram, remove_dominant_depth and otsu_threshold in turn.
    block_depth, start, peak, threshold = _split(
        depth[top:box[2], left:box[3]], mask[top:box[2], left:box[3]], int(block_size),
        int(levels), np.float32(tolerance_m), np.float32(bin_m), half_width)
    blocks = BlockDepths(block_depth, block_size, (top, left))
    if peak < 0:
        return ArmSplit(None, None, blocks)
    start = float(start)
    torso = start + (peak + 0.5) * bin_m
    if threshold < 0:
        return ArmSplit(None, torso, blocks)
    # Region B lies in front of the body: never let it reach into the removed torso depth.
    torso_front = start + max(peak - half_width, 0) * bin_m
    return ArmSplit(min(start + (threshold + 1) * bin_m, torso_front), torso, blocks)


@numba.njit(cache=True, nogil=True)
def _split(depth: np.ndarray, mask: np.ndarray, block_size: int, levels: int,
           tolerance: np.float32, bin_m: np.float32,
           half_width: int) -> tuple[np.ndarray, np.float32, int, int]:
    """(block depths, H_d's start, the dominant bin or -1, Otsu's bin or -1)."""
    block_depth = _block_depths(depth, mask, block_size, levels, tolerance)
    counts, start = _histogram(block_depth, bin_m)
    remaining, peak = _remove_dominant(counts, half_width)
    if peak < 0:
        return block_depth, start, -1, -1
    return block_depth, start, peak, _otsu(remaining.astype(np.float64))


def arm_region(candidates: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The part of a candidate mask connected to an arm's seed pixels.

    Args:
        candidates: (h, w) bool mask (region B inside the arm's crop).
        seeds: (n, 2) int (row, column) pixels on the elbow and forearm.

    Returns:
        (h, w) bool: the connected components of ``candidates`` touching a seed.
    """
    if len(seeds) == 0:
        return np.zeros(candidates.shape, dtype=bool)
    return _connected_to(np.ascontiguousarray(candidates, dtype=np.bool_),
                         np.ascontiguousarray(seeds, dtype=np.int64).reshape(-1, 2))


@numba.njit(cache=True, nogil=True)
def front_connected_to(mask: np.ndarray, depth: np.ndarray, threshold: np.float32,
                       seeds: np.ndarray) -> np.ndarray:
    """Region B of one arm: ``arm_region`` of the body pixels nearer than ``threshold``.

    Args:
        mask: (h, w) bool body pixels of the arm's crop.
        depth: (h, w) float32 median-filtered depth of the crop, metres.
        threshold: Otsu's split, as float32 (numpy compares a float32 depth with a float
            threshold in float32).
        seeds: (n, 2) int (row, column) pixels on the elbow and forearm; those outside the
            crop are ignored.

    Returns:
        (h, w) bool: the connected components of region B touching a seed.
    """
    height, width = mask.shape
    candidates = np.zeros((height, width), np.bool_)
    for row in range(height):
        for col in range(width):
            candidates[row, col] = mask[row, col] and depth[row, col] < threshold
    return _connected_to(candidates, seeds)


@numba.njit(cache=True, nogil=True)
def _connected_to(candidates: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The 8-connected components of ``candidates`` holding a seed: a scanline flood fill.

    A run of a row is filled whole, and the rows above and below are looked at once along
    it (its columns and one more on each side) for the runs it touches: the same pixels as a
    fill pixel by pixel, each read a few times rather than from each of its neighbours."""
    height, width = candidates.shape
    region = np.zeros((height, width), np.bool_)
    stack = np.empty((height * width + 1, 2), np.int64)     # pixels whose run is to fill
    for seed in range(seeds.shape[0]):
        row, col = seeds[seed, 0], seeds[seed, 1]
        if not (0 <= row < height and 0 <= col < width) or not candidates[row, col]:
            continue
        stack[0, 0], stack[0, 1] = row, col
        size = 1
        while size > 0:
            size -= 1
            row, col = stack[size, 0], stack[size, 1]
            if region[row, col]:
                continue
            left, right = col, col
            while left > 0 and candidates[row, left - 1] and not region[row, left - 1]:
                left -= 1
            while (right + 1 < width and candidates[row, right + 1]
                   and not region[row, right + 1]):
                right += 1
            region[row, left:right + 1] = True
            for next_row in (row - 1, row + 1):
                if 0 <= next_row < height:
                    stack, size = _push_runs(candidates[next_row], region[next_row], next_row,
                                             max(left - 1, 0), min(right + 1, width - 1),
                                             stack, size)
    return region


@numba.njit(cache=True, nogil=True)
def _push_runs(candidates: np.ndarray, region: np.ndarray, row: int, first: int, last: int,
               stack: np.ndarray, size: int) -> tuple[np.ndarray, int]:
    """The first pixel of every run of unfilled candidates of one row within columns
    ``first`` to ``last`` pushed on ``stack`` (grown when full): (stack, its size)."""
    col = first
    while col <= last:
        if not candidates[col] or region[col]:
            col += 1
            continue
        if size == stack.shape[0]:
            grown = np.empty((2 * size, 2), np.int64)
            grown[:size] = stack
            stack = grown
        stack[size, 0], stack[size, 1] = row, col
        size += 1
        while col <= last and candidates[col] and not region[col]:
            col += 1
    return stack, size


def warm_up() -> None:
    """Compile the kernels a frame uses (or load them from numba's cache).

    ``split_arm_depth`` takes views of the body's box: strided, or contiguous when the box
    spans whole rows; numba compiles each layout apart, and both are compiled here.
    """
    depth = np.full((10, 10), 2.0, dtype=np.float32)
    mask = np.ones((10, 10), dtype=bool)
    for box in ((1, 1, 9, 9), (1, 0, 9, 10)):
        split_arm_depth(depth, mask, 4, 2, 0.03, 0.02, 0.06, box)
