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
    """

    threshold_m: Optional[float]
    torso_depth_m: Optional[float]
    blocks: BlockDepths


def _block_stats(depth: np.ndarray, mask: np.ndarray, size: int):
    """Pixel count, depth sum, min and max of the body pixels of every size x size block."""
    rows, cols = depth.shape[0] // size, depth.shape[1] // size
    area = float(size * size)
    valid = mask.astype(np.float32)
    masked = np.where(mask, depth, np.float32(0)).astype(np.float32, copy=False)
    # INTER_AREA on an exact multiple averages each block (one pass, vectorised in OpenCV).
    count = np.rint(cv2.resize(valid, (cols, rows), interpolation=cv2.INTER_AREA) * area)
    total = cv2.resize(masked, (cols, rows), interpolation=cv2.INTER_AREA).astype(
        np.float64) * area
    kernel = np.ones((size, size), np.uint8)
    far = np.float32(1e6)
    low = cv2.erode(np.where(mask, masked, far), kernel, anchor=(0, 0),
                    borderType=cv2.BORDER_REPLICATE)[::size, ::size][:rows, :cols]
    high = cv2.dilate(np.where(mask, masked, -far), kernel, anchor=(0, 0),
                      borderType=cv2.BORDER_REPLICATE)[::size, ::size][:rows, :cols]
    empty = count == 0
    low[empty] = np.inf
    high[empty] = -np.inf
    return count.astype(np.int64), total, low, high


def _merge_2x2(count, total, low, high):
    # The four quarters of every 2 x 2 group as strided views: a few whole-array operations.
    def quarters(values):
        return values[0::2, 0::2], values[1::2, 0::2], values[0::2, 1::2], values[1::2, 1::2]
    count_00, count_10, count_01, count_11 = quarters(count)
    total_00, total_10, total_01, total_11 = quarters(total)
    low_00, low_10, low_01, low_11 = quarters(low)
    high_00, high_10, high_01, high_11 = quarters(high)
    return (count_00 + count_10 + count_01 + count_11,
            total_00 + total_10 + total_01 + total_11,
            np.minimum(np.minimum(low_00, low_10), np.minimum(low_01, low_11)),
            np.maximum(np.maximum(high_00, high_10), np.maximum(high_01, high_11)))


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
        The depth of every finest block (NaN where empty).
    """
    cell = block_size * 2 ** (levels - 1)
    height, width = depth.shape
    pad_rows, pad_cols = (-height) % cell, (-width) % cell
    if pad_rows or pad_cols:
        padded_depth = np.zeros((height + pad_rows, width + pad_cols), dtype=depth.dtype)
        padded_depth[:height, :width] = depth
        padded_mask = np.zeros(padded_depth.shape, dtype=bool)
        padded_mask[:height, :width] = mask
        depth, mask = padded_depth, padded_mask
    if depth.size == 0:
        shape = (depth.shape[0] // block_size, depth.shape[1] // block_size)
        return BlockDepths(np.full(shape, np.nan, dtype=np.float32), block_size)
    stats = [_block_stats(depth, mask, block_size)]
    for _ in range(levels - 1):
        stats.append(_merge_2x2(*stats[-1]))
    fine_count = stats[0][0]
    result = np.full(fine_count.shape, np.nan, dtype=np.float32)
    assigned = np.zeros(fine_count.shape, dtype=bool)
    for level in range(levels - 1, -1, -1):
        count, total, low, high = stats[level]
        occupied = count > 0
        uniform = occupied & ((high - low) <= tolerance_m) if level else occupied
        with np.errstate(invalid='ignore', divide='ignore'):
            mean = np.where(occupied, total / np.maximum(count, 1), np.nan)
        scale = 2 ** level
        if scale > 1:
            uniform = uniform.repeat(scale, axis=0).repeat(scale, axis=1)
            mean = mean.repeat(scale, axis=0).repeat(scale, axis=1)
        take = uniform & ~assigned & (fine_count > 0)
        result[take] = mean[take]
        assigned |= take
    return BlockDepths(result, block_size)


def block_histogram(blocks: BlockDepths, bin_m: float) -> tuple[np.ndarray, float]:
    """The histogram H_d of block depths (one count per finest block, i.e. by area).

    Returns:
        (counts, start_m): bin i covers [start_m + i * bin_m, start_m + (i + 1) * bin_m).
    """
    values = blocks.depth[np.isfinite(blocks.depth)]
    if values.size == 0:
        return np.zeros(0, dtype=np.int64), 0.0
    # The small offset keeps depths that lie on a bin edge (up to rounding) in the upper bin.
    start = np.floor(values.min() / bin_m + 1e-6) * bin_m
    indices = np.maximum(np.floor((values - start) / bin_m + 1e-6), 0).astype(np.int64)
    return np.bincount(indices), float(start)


def remove_dominant_depth(counts: np.ndarray, half_width_bins: int) -> tuple[np.ndarray, int]:
    """Eq. 1: remove the dominant (torso) depth from the histogram.

    The torso is the body's largest flat part, so its depth is the histogram's peak; the
    peak bin and ``half_width_bins`` on each side of it (the torso's own relief) are removed.

    Returns:
        (remaining counts, index of the dominant bin); the index is -1 for an empty input.
    """
    if counts.size == 0 or counts.max() <= 0:
        return counts.copy(), -1
    peak = int(np.argmax(counts))
    remaining = counts.copy()
    remaining[max(0, peak - half_width_bins):peak + half_width_bins + 1] = 0
    return remaining, peak


def otsu_threshold(counts: np.ndarray) -> Optional[int]:
    """Eq. 2-7: Otsu's threshold over a histogram.

    Region B holds bins 0..t and region A bins t+1..L-1; the returned t maximises the
    between-class variance sigma^2(t) = P_A (w_A - w_0)^2 + P_B (w_B - w_0)^2.

    Returns:
        t, or None when the histogram is empty.
    """
    counts = np.asarray(counts, dtype=np.float64)
    total = counts.sum()
    if counts.size == 0 or total <= 0:
        return None
    probability = counts / total                       # eq. 2
    levels = np.arange(counts.size, dtype=np.float64)
    p_b = np.cumsum(probability)                       # eq. 3, P_B for t = 0..L-1
    p_a = 1.0 - p_b
    moment_b = np.cumsum(levels * probability)
    mean_all = moment_b[-1]                            # eq. 5, w_0
    with np.errstate(invalid='ignore', divide='ignore'):
        mean_b = moment_b / p_b                        # eq. 4
        mean_a = (mean_all - moment_b) / p_a
        variance = p_a * (mean_a - mean_all) ** 2 + p_b * (mean_b - mean_all) ** 2  # eq. 6
    variance = np.where((p_a > 1e-12) & (p_b > 1e-12), variance, -1.0)
    if variance.max() < 0:
        # One occupied level: everything is region B.
        return int(np.flatnonzero(counts)[-1])
    return int(np.argmax(variance))                    # eq. 7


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
    inner = (slice(top, box[2]), slice(left, box[3]))
    blocks = pyramid_blocks(depth[inner], mask[inner], block_size, levels, tolerance_m)
    blocks = BlockDepths(blocks.depth, blocks.block_size, (top, left))
    counts, start = block_histogram(blocks, bin_m)
    remaining, peak = remove_dominant_depth(counts, int(round(torso_half_width_m / bin_m)))
    if peak < 0:
        return ArmSplit(None, None, blocks)
    half_width = int(round(torso_half_width_m / bin_m))
    torso = start + (peak + 0.5) * bin_m
    threshold = otsu_threshold(remaining)
    if threshold is None:
        return ArmSplit(None, torso, blocks)
    # Region B lies in front of the body: never let it reach into the removed torso depth.
    torso_front = start + max(peak - half_width, 0) * bin_m
    return ArmSplit(min(start + (threshold + 1) * bin_m, torso_front), torso, blocks)


def arm_region(candidates: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The part of a candidate mask connected to an arm's seed pixels.

    Args:
        candidates: (h, w) bool mask (region B inside the arm's crop).
        seeds: (n, 2) int (row, column) pixels on the elbow and forearm.

    Returns:
        (h, w) bool: the connected components of ``candidates`` touching a seed.
    """
    if len(seeds) == 0 or not candidates.any():
        return np.zeros(candidates.shape, dtype=bool)
    count, labels = cv2.connectedComponents(candidates.view(np.uint8), connectivity=8)
    keep = np.zeros(count, dtype=bool)
    keep[labels[seeds[:, 0], seeds[:, 1]]] = True
    keep[0] = False
    return keep[labels]
