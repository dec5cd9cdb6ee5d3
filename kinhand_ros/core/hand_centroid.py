"""Step 4 of the paper: the hand's pixels beyond the wrist, their centroid, back-projected.

The arm is cut at the wrist in 3D: the body's pixels are back-projected and those kept lie
beyond the wrist along the forearm (up to the hand's length) and within a narrow cylinder
parallel to the forearm through the hand's centre, found by a mean shift from guesses (the
tracker's hand, the kinematic hand, the paper's region B in front of the body). A thigh or
torso a few centimetres beside or behind the hand, and flying pixels, lie outside it. The
binary image of those pixels gives the centroid (eq. 11-12); its depth is the mean depth of
the hand's pixels near their median (robust to flying pixels); the intrinsics back-project
it to a 3D point. Pixels are measured on the unfiltered depth: a hand at 4 m is a few
pixels wide and the median filter would replace it by what lies beside it.
"""

import math
from dataclasses import dataclass
from typing import Optional

import cv2
import numpy as np

from kinhand_ros.core.medians import median
from kinhand_ros.core.types import Intrinsics


# The mean shift's radius at each step, as multiples of the final radius: wide enough at
# first to reach the hand from a guess a few centimetres off, then narrowing onto it.
_KERNEL_STEPS = np.array([2.5, 1.75, 1.25, 1.0, 1.0])
# A flying pixel may lie this far beyond the hand's kept pixels along the forearm (rounding
# only: one in the column of the hand's last pixel lies no farther along than that pixel).
_FLYING_MARGIN_M = 1e-6
_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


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
    return _robust_valid_depth(depths, inlier_m)


def _robust_valid_depth(depths: np.ndarray, inlier_m: float = 0.08) -> float:
    """``robust_depth`` of depths known to be finite and positive (at least one)."""
    middle = median(depths)
    inliers = depths[np.abs(depths - middle) <= inlier_m]
    return float(inliers.mean()) if inliers.size else middle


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


def _segment(rows: np.ndarray, cols: np.ndarray, z: np.ndarray, offset: tuple[int, int],
             intrinsics: Intrinsics, extra_rows: Optional[np.ndarray] = None,
             extra_cols: Optional[np.ndarray] = None,
             extra_z: Optional[np.ndarray] = None) -> HandSegment:
    """The segment of hand pixels; ``extra`` pixels count for the centroid, not the depth."""
    if rows.size == 0:
        return HandSegment(rows, cols, z, (np.nan, np.nan), np.full(3, np.nan))
    depth = _robust_valid_depth(z)
    if extra_rows is not None and extra_rows.size:
        rows = np.concatenate([rows, extra_rows])
        cols = np.concatenate([cols, extra_cols])
        z = np.concatenate([z, extra_z])
    # Integer sums are exact: the same as the means, without their overhead.
    u0 = float(cols.sum()) / cols.size + offset[1]
    v0 = float(rows.sum()) / rows.size + offset[0]
    position = np.array([(u0 - intrinsics.cx) * depth / intrinsics.fx,
                         (v0 - intrinsics.cy) * depth / intrinsics.fy, depth])
    return HandSegment(rows, cols, z, (u0, v0), position)


@dataclass(frozen=True)
class Capsule:
    """A body part the hand is not: the points within ``radius_m`` of a segment."""

    start: np.ndarray
    end: np.ndarray
    radius_m: float


def inside_capsules(points: np.ndarray, capsules: tuple[Capsule, ...]) -> np.ndarray:
    """(n,) bool: the points lying inside any of ``capsules``."""
    if not capsules or len(points) == 0:
        return np.zeros(len(points), dtype=bool)
    # Every capsule at once, relative to the first one's start (which keeps the squared
    # distances below free of cancellation): one product gives each point's offset along
    # every segment and from every start.
    origin = capsules[0].start
    starts = np.array([capsule.start for capsule in capsules]) - origin
    segments = np.array([capsule.end - capsule.start for capsule in capsules])
    lengths_sq = np.maximum(np.einsum('ij,ij->i', segments, segments), 1e-12)[:, None]
    relative = points - origin
    # (capsules, points) arrays: numpy's inner loops run over the points.
    products = np.concatenate([segments, starts]) @ relative.T
    count = len(capsules)
    # (p - s) . d and |p - s|^2 for every capsule (s its start, d its segment).
    along = products[:count] - np.einsum('ij,ij->i', starts, segments)[:, None]
    distance_sq = products[count:]
    distance_sq *= -2.0
    distance_sq += np.einsum('ij,ij->i', relative, relative)
    distance_sq += np.einsum('ij,ij->i', starts, starts)[:, None]
    fraction = along / lengths_sq
    np.minimum(np.maximum(fraction, 0.0, out=fraction), 1.0, out=fraction)
    # |p - s - t d|^2 with t the clipped fraction along the segment.
    distance_sq += fraction * (fraction * lengths_sq - 2.0 * along)
    radii_sq = np.array([[capsule.radius_m ** 2] for capsule in capsules])
    return (distance_sq <= radii_sq).any(axis=0)


@dataclass(frozen=True)
class HandSearch:
    """Where the hand is looked for: a 3D capsule beyond the wrist along the forearm.

    Attributes:
        wrist: (3,) where the arm is cut.
        axis: (3,) unit direction of the forearm (elbow toward wrist).
        length_m: the capsule reaches this far beyond the wrist.
        radius_m: and this far from its axis (where the guess from region B is taken).
        kernel_m: the final radius of the mean shift around the hand's own axis.
        exclude: other body parts (thighs, the other forearm) whose pixels are never hand.
        cut_m: the arm is cut this far beyond the wrist (the forearm's rounded end reaches
            past the wrist joint and is not hand).
        grow_radius_m: the hand is grown from the mean shift's core to the pixels within
            this distance of its line (0 = no growth)...
        grow_depth_m: ...and within this depth of the core's median depth.
        recover_flying: also count, for the centroid only, the flying pixels next to the
            hand: pixels whose depth lies behind the hand but whose ray, taken at the hand's
            depth, falls inside its cylinder.
    """

    wrist: np.ndarray
    axis: np.ndarray
    length_m: float
    radius_m: float
    kernel_m: float
    exclude: tuple[Capsule, ...] = ()
    cut_m: float = 0.0
    grow_radius_m: float = 0.0
    grow_depth_m: float = 0.04
    recover_flying: bool = False


def find_hand(depth: np.ndarray, candidates: np.ndarray, offset: tuple[int, int],
              intrinsics: Intrinsics, search: HandSearch, starts: list[np.ndarray],
              front: Optional[np.ndarray] = None) -> HandSegment:
    """Segment the hand in 3D and take its centroid.

    The crop's body pixels are back-projected. The pixels kept lie beyond the wrist (up to
    the hand's length along the forearm) and near a line parallel to the forearm through
    the hand's current centre; the centre starts at a guess and moves to the centroid of
    the pixels kept, with a narrowing radius (a mean shift with a hand-shaped kernel). A
    thigh or torso beside or behind the hand, and flying pixels, lie outside the final
    cylinder. Of several guesses, the one whose cylinder ends with the most pixels wins.

    Args:
        depth: (h, w) float32 crop depth, metres (0 = none), unfiltered.
        candidates: (h, w) bool, the body's pixels in the crop.
        offset: (top, left) of the crop in the image.
        intrinsics: the depth image's intrinsics.
        search: the cut and the first capsule.
        starts: (3,) guesses of the hand's centre.
        front: optional (h, w) bool, the arm's region in front of the body (the paper's
            region B); the centroid of its pixels inside the capsule is one more guess.

    Returns:
        The hand segment (empty when no pixel is left).
    """
    rows, cols = np.nonzero(candidates & (depth > 0))
    z = depth[rows, cols].astype(np.float64)
    points = np.empty((rows.size, 3))
    np.multiply(cols + (offset[1] - intrinsics.cx), z, out=points[:, 0])
    points[:, 0] /= intrinsics.fx
    np.multiply(rows + (offset[0] - intrinsics.cy), z, out=points[:, 1])
    points[:, 1] /= intrinsics.fy
    points[:, 2] = z
    axis = search.axis
    # The kernel is a cylinder along the forearm: only the part of a point across the
    # forearm matters, held as one complex number (two coordinates) per point.
    across = _across_axis(axis)
    along = points @ axis - float(search.wrist @ axis)
    beyond = (along > search.cut_m) & (along <= search.length_m)
    if search.exclude:
        beyond[beyond] = ~inside_capsules(points[beyond], search.exclude)
    plane = points @ across
    centres = [complex(np.asarray(start, dtype=np.float64) @ across) for start in starts]
    if front is not None:
        wrist = complex(search.wrist @ across)
        in_front = beyond & front[rows, cols]
        in_front[in_front] = np.abs(plane[in_front] - wrist) <= search.radius_m
        if in_front.any():
            centres.append(complex(plane[in_front].mean()))
    kept = np.flatnonzero(beyond)
    plane = plane[kept]
    best, best_count, best_centre = None, 0, 0j
    for centre in centres:
        keep, count = None, 0
        for radius in search.kernel_m * _KERNEL_STEPS:
            inside = np.abs(plane - centre) <= radius
            inside_count = int(np.count_nonzero(inside))
            if inside_count == 0:
                break
            keep, count = inside, inside_count
            centre = complex(plane[inside].sum()) / count
        if count > best_count:
            best, best_count, best_centre = keep, count, centre
    if best is None:
        kept = kept[:0]
    else:
        if search.grow_radius_m > 0:
            best = _grow(plane, z[kept], best, best_centre, search)
        kept = kept[best]
        if search.recover_flying:
            extra = _flying_pixels(depth, points, rows, cols, kept, axis, across,
                                   best_centre, search)
            return _segment(rows[kept], cols[kept], z[kept], offset, intrinsics,
                            rows[extra], cols[extra], z[extra])
    return _segment(rows[kept], cols[kept], z[kept], offset, intrinsics)


def _flying_pixels(depth: np.ndarray, points: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                   kept: np.ndarray, axis: np.ndarray, across: np.ndarray,
                   centre: complex, search: 'HandSearch') -> np.ndarray:
    """Indices of the hand's flying pixels: the hand's silhouette the depth lost.

    At a thin hand's silhouette the sensor mixes the hand's depth with what lies behind it;
    those pixels still show the hand but back-project far behind it, out of the cylinder,
    and the centroid moves along the hand. A pixel next to the hand (8-connected), behind
    it in depth, outside the excluded parts, whose ray at the hand's depth falls inside the
    hand's cylinder, is one of them; the depth is mixed per pixel, so none has a neighbour
    of its own depth.
    """
    if kept.size == 0:
        return kept
    hand_depth = _robust_valid_depth(points[kept, 2])
    hand = np.zeros(depth.shape, dtype=np.uint8)
    hand[rows[kept], cols[kept]] = 1
    near = cv2.dilate(hand, np.ones((3, 3), np.uint8)).view(bool)
    z = points[:, 2]
    margin = search.grow_depth_m
    candidate = near[rows, cols] & (z > hand_depth + margin)
    candidate[kept] = False
    index = np.flatnonzero(candidate)
    if index.size == 0:
        return index
    # Only the few pixels next to the hand need their 3x3 neighbourhood (centre included).
    padded = cv2.copyMakeBorder(depth.astype(np.float32), 1, 1, 1, 1, cv2.BORDER_CONSTANT,
                                value=0.0)
    r, c = rows[index] + 1, cols[index] + 1
    around = np.stack([padded[r + dr, c + dc] for dr, dc in _NEIGHBOURS])
    centre_depth = padded[r, c]
    readings = np.where(around > 0, around, np.float32(np.inf))
    nearest = np.minimum(readings.min(axis=0),
                         np.where(centre_depth > 0, centre_depth, np.float32(np.inf)))
    farthest = np.maximum(around.max(axis=0), centre_depth)
    own = z[index]
    # A mixed pixel lies in depth between its neighbours, clear of both, and has no
    # neighbour of its own depth; a pixel of a surface behind the hand (a thigh) has.
    twin = (np.abs(around - own) <= margin).any(axis=0)
    mixed = (own > nearest + margin) & (own < farthest - margin) & ~twin
    index = index[mixed]
    if index.size == 0:
        return index
    # The same ray at the hand's depth.
    moved = points[index] * (hand_depth / points[index, 2])[:, None]
    along = moved @ axis
    # Within the hand's own extent along the forearm: a mixed pixel past the fingertips
    # shows what lies beyond the hand, not the hand.
    hand_along = points[kept] @ axis
    radius = max(search.grow_radius_m, search.kernel_m)
    inside = ((along >= hand_along.min() - _FLYING_MARGIN_M)
              & (along <= hand_along.max() + _FLYING_MARGIN_M)
              & (np.abs(moved @ across - centre) <= radius))
    if search.exclude:
        inside &= ~inside_capsules(points[index], search.exclude)
    return index[inside]


def _across_axis(axis: np.ndarray) -> np.ndarray:
    """(3,) complex: two unit vectors orthogonal to ``axis`` and each other, as re + 1j im."""
    x, y, z = np.asarray(axis, dtype=np.float64).tolist()
    norm = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / norm, y / norm, z / norm
    # Crossed with the coordinate axis least aligned with the forearm.
    if abs(x) <= abs(y) and abs(x) <= abs(z):
        first = (0.0, z, -y)
    elif abs(y) <= abs(z):
        first = (-z, 0.0, x)
    else:
        first = (y, -x, 0.0)
    length = math.sqrt(first[0] ** 2 + first[1] ** 2 + first[2] ** 2)
    first = [v / length for v in first]
    second = [y * first[2] - z * first[1], z * first[0] - x * first[2],
              x * first[1] - y * first[0]]
    return np.array([complex(re, im) for re, im in zip(first, second)])


def _grow(plane: np.ndarray, z: np.ndarray, core: np.ndarray, centre: complex,
          search: 'HandSearch') -> np.ndarray:
    """The whole hand around the mean shift's narrow core.

    The core is only the middle strip of the hand; a hand seen flat is wider, and a strip
    parallel to the forearm misses part of a bent hand, which moves the centroid. The hand
    is every pixel within ``grow_radius_m`` of the core's line and within ``grow_depth_m``
    of the core's depth (the torso behind the hand and the wall lie farther back).

    Args:
        plane: (n,) complex, every candidate's position across the forearm.
        z: (n,) their depths.
        core: (n,) bool, the mean shift's pixels.
        centre: the core's centre across the forearm.
        search: the grow radius and depth.
    """
    core_depth = median(z[core])
    return ((np.abs(plane - centre) <= search.grow_radius_m)
            & (np.abs(z - core_depth) <= search.grow_depth_m)) | core
