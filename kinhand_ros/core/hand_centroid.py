"""Step 4 of the paper: the hand's pixels beyond the wrist, their centroid, back-projected.

The arm's region is cut at the wrist: the pixels kept lie beyond the wrist along the
forearm, within a cylinder around its axis, and within a depth window around the expected
hand (so the body behind a hand, or a leg in front of it, is not taken for the hand). The
binary image of those pixels gives the centroid (eq. 11-12); its depth is the mean depth of
the hand's pixels near their median (robust to flying pixels); the intrinsics back-project
it to a 3D point. Pixels are measured on the unfiltered depth: a hand at 4 m is a few
pixels wide and the median filter would replace it by what lies beside it.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from kinhand_ros.core.types import Intrinsics


@dataclass(frozen=True)
class HandSegment:
    """The hand's pixels in a crop and what they give.

    Attributes:
        rows: (n,) crop row of every hand pixel.
        cols: (n,) crop column of every hand pixel.
        depth: (n,) depth of every hand pixel, metres.
        centroid: (u0, v0) image coordinates of the centroid (eq. 12); NaN when empty.
        position: (3,) back-projected centroid; NaN when empty.
    """

    rows: np.ndarray
    cols: np.ndarray
    depth: np.ndarray
    centroid: tuple[float, float]
    position: np.ndarray

    @property
    def count(self) -> int:
        """The number of hand pixels."""
        return int(self.rows.size)


def binary_centroid(mask: np.ndarray) -> Optional[tuple[float, float, int]]:
    """Eq. 11-12: the centroid (x0, y0) of a binary image and its pixel count.

    Args:
        mask: (h, w) bool or 0/1 image I(x, y); x is the column, y the row.

    Returns:
        (x0, y0, count), or None when the image holds no target pixel.
    """
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return None
    return float(cols.mean()), float(rows.mean()), int(rows.size)


def robust_depth(depths: np.ndarray, inlier_m: float = 0.08) -> Optional[float]:
    """The hand's depth: the mean of the depths within ``inlier_m`` of their median.

    Flying pixels at the hand's silhouette lie between the hand and what is behind it, far
    from the median; they are left out.

    Returns:
        The depth in metres, or None without a valid depth.
    """
    depths = depths[np.isfinite(depths) & (depths > 0)]
    if depths.size == 0:
        return None
    median = float(np.median(depths))
    inliers = depths[np.abs(depths - median) <= inlier_m]
    return float(inliers.mean()) if inliers.size else median


def centroid_position(rows: np.ndarray, cols: np.ndarray, depth: np.ndarray,
                      offset: tuple[int, int], intrinsics: Intrinsics) -> Optional[np.ndarray]:
    """The back-projected centroid of hand pixels.

    Args:
        rows: crop rows of the hand pixels.
        cols: crop columns of the hand pixels.
        depth: their depths, metres.
        offset: (top, left) of the crop in the image.
        intrinsics: the depth image's intrinsics.

    Returns:
        (3,) point, or None when there is no pixel or no valid depth.
    """
    if rows.size == 0:
        return None
    z = robust_depth(depth)
    if z is None:
        return None
    u0 = float(cols.mean()) + offset[1]
    v0 = float(rows.mean()) + offset[0]
    return intrinsics.back_project(u0, v0, z)


def segment_hand(depth: np.ndarray, candidates: np.ndarray, offset: tuple[int, int],
                 intrinsics: Intrinsics, wrist: np.ndarray, axis: np.ndarray,
                 expected: Optional[np.ndarray], hand_length_m: float, hand_radius_m: float,
                 hand_depth_m: float,
                 refine_radius_m: float) -> HandSegment:
    """Cut the arm at the wrist, keep the hand, take its centroid.

    Args:
        depth: (h, w) crop depth, metres (0 = none).
        candidates: (h, w) bool, the arm's region in the crop.
        offset: (top, left) of the crop in the image.
        intrinsics: the depth image's intrinsics.
        wrist: (3,) the wrist, where the arm is cut.
        axis: (3,) unit forearm direction (elbow toward wrist).
        expected: (3,) where the hand is expected, or None when nothing can lie in front
            of the hand (the arm's region B): then the hand's front surface is kept.
        hand_length_m: pixels are kept up to this far beyond the wrist along the axis.
        hand_radius_m: and within this distance of the axis.
        hand_depth_m: and at most this far in depth from the expected hand (or behind
            the front surface).
        refine_radius_m: the centroid is refined on the pixels within this 3D distance.

    Returns:
        The hand segment (empty when no pixel is left).
    """
    rows, cols = np.nonzero(candidates)
    z = depth[rows, cols].astype(np.float64)
    points = intrinsics.back_project(cols + offset[1], rows + offset[0], z)
    relative = points - wrist
    along = relative @ axis
    radial = np.linalg.norm(relative - along[:, None] * axis, axis=1)
    beyond_wrist = (along > 0) & (along <= hand_length_m)
    cylinder = beyond_wrist & (radial <= hand_radius_m)
    if expected is not None:
        # A depth window around the expected hand: a leg or the torso in front of or behind
        # the hand, even when touching it in the image, lies outside it.
        in_window = np.abs(z - expected[2]) <= hand_depth_m
    elif cylinder.any():
        # Nothing in front of the hand (region B): keep its front surface.
        in_window = z <= np.percentile(z[cylinder], 10) + hand_depth_m
    else:
        in_window = cylinder
    beyond_wrist &= in_window
    keep = cylinder & in_window
    for _ in range(2):
        if not keep.any():
            break
        position = centroid_position(rows[keep], cols[keep], z[keep], offset, intrinsics)
        if position is None:
            break
        near = beyond_wrist & (np.linalg.norm(points - position, axis=1) <= refine_radius_m)
        if not near.any() or np.array_equal(near, keep):
            break
        keep = near
    return _segment(rows[keep], cols[keep], z[keep], offset, intrinsics)


def _segment(rows: np.ndarray, cols: np.ndarray, z: np.ndarray, offset: tuple[int, int],
             intrinsics: Intrinsics) -> HandSegment:
    position = centroid_position(rows, cols, z, offset, intrinsics)
    if position is None:
        return HandSegment(rows, cols, z, (np.nan, np.nan), np.full(3, np.nan))
    centroid = (float(cols.mean()) + offset[1], float(rows.mean()) + offset[0])
    return HandSegment(rows, cols, z, centroid, position)
