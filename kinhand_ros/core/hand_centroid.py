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
from typing import Optional, Sequence

import numba
import numpy as np

from kinhand_ros.core.arm_segmentation import front_connected_to
from kinhand_ros.core.types import Intrinsics


# The mean shift's radius at each step, as multiples of the final radius: wide enough at
# first to reach the hand from a guess a few centimetres off, then narrowing onto it.
_KERNEL_STEPS = np.array([2.5, 1.75, 1.25, 1.0, 1.0])
# A flying pixel may lie this far beyond the hand's kept pixels along the forearm (rounding
# only: one in the column of the hand's last pixel lies no farther along than that pixel).
_FLYING_MARGIN_M = 1e-6
# The hand's depth is the mean of its pixels' depths within this of their median.
_HAND_INLIER_M = 0.08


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


def robust_depth(depths: np.ndarray, inlier_m: float = _HAND_INLIER_M) -> Optional[float]:
    """The hand's depth: the mean of the depths within ``inlier_m`` of their median.

    Flying pixels at the hand's silhouette lie between the hand and what is behind it, far
    from the median; they are left out.

    Returns:
        The depth in metres, or None without a valid depth.
    """
    depths = depths[np.isfinite(depths) & (depths > 0)]
    if depths.size == 0:
        return None
    return float(_robust_depth_of(depths.astype(np.float64), float(inlier_m)))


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


@dataclass(frozen=True)
class Capsule:
    """A body part the hand is not: the points within ``radius_m`` of a segment."""

    start: np.ndarray
    end: np.ndarray
    radius_m: float


def inside_capsules(points: np.ndarray, capsules: tuple[Capsule, ...]) -> np.ndarray:
    """(n,) bool: the points (n, 3) lying inside any of ``capsules``."""
    points = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    return _inside_each(points, _capsule_table(capsules))


def capsule_table(capsules: tuple[Capsule, ...]) -> np.ndarray:
    """The capsules as the compiled searches take them (see ``ArmHand.exclude``)."""
    return _capsule_table(capsules)


def _capsule_table(capsules: tuple[Capsule, ...]) -> np.ndarray:
    """(m, 8) the capsules as rows: start (3), segment (3), its squared length, squared radius."""
    rows = []
    for capsule in capsules:
        start = np.asarray(capsule.start, dtype=np.float64)
        segment = np.asarray(capsule.end, dtype=np.float64) - start
        rows.append([*start.tolist(), *segment.tolist(), max(float(segment @ segment), 1e-12),
                     capsule.radius_m ** 2])
    return np.array(rows, dtype=np.float64).reshape(len(rows), 8)


@numba.njit(cache=True, nogil=True)
def _inside_each(points: np.ndarray, capsules: np.ndarray) -> np.ndarray:
    """``_in_capsules`` of every row of ``points`` (n, 3)."""
    inside = np.zeros(points.shape[0], np.bool_)
    for index in range(points.shape[0]):
        inside[index] = _in_capsules(points[index, 0], points[index, 1], points[index, 2],
                                     capsules)
    return inside


@numba.njit(cache=True, nogil=True)
def _in_capsules(x: float, y: float, z: float, capsules: np.ndarray) -> bool:
    """Whether the point (x, y, z) lies inside any row of ``_capsule_table``."""
    for capsule in range(capsules.shape[0]):
        row = capsules[capsule]
        relative_x, relative_y, relative_z = x - row[0], y - row[1], z - row[2]
        fraction = (relative_x * row[3] + relative_y * row[4] + relative_z * row[5]) / row[6]
        fraction = min(max(fraction, 0.0), 1.0)
        relative_x -= fraction * row[3]
        relative_y -= fraction * row[4]
        relative_z -= fraction * row[5]
        if relative_x * relative_x + relative_y * relative_y + relative_z * relative_z <= row[7]:
            return True
    return False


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


@dataclass(frozen=True)
class HandQuery:
    """One arm's hand search: the arguments of ``find_hand`` but the intrinsics.

    Attributes:
        depth: (h, w) float32 crop depth, metres (0 = none), unfiltered.
        candidates: (h, w) bool, the body's pixels in the crop.
        offset: (top, left) of the crop in the image.
        search: the cut and the first capsule.
        starts: (3,) guesses of the hand's centre.
        front: optional (h, w) bool, the arm's region in front of the body (the paper's
            region B); the centroid of its pixels inside the capsule is one more guess.
    """

    depth: np.ndarray
    candidates: np.ndarray
    offset: tuple[int, int]
    search: HandSearch
    starts: Sequence[np.ndarray]
    front: Optional[np.ndarray] = None


def find_hand(depth: np.ndarray, candidates: np.ndarray, offset: tuple[int, int],
              intrinsics: Intrinsics, search: HandSearch, starts: Sequence[np.ndarray],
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
    return find_hand_in(HandQuery(depth, candidates, offset, search, starts, front),
                        intrinsics)


_NO_FRONT = np.zeros((0, 0), dtype=np.bool_)
_NO_THRESHOLD = np.float32(np.nan)


@dataclass(frozen=True)
class ArmHand:
    """One arm's hand search straight from its body region, as the corrector runs it.

    Attributes:
        elbow: (3,) the elbow.
        wrist: (3,) where the arm is cut.
        axis: (3,) unit direction of the forearm (elbow toward wrist).
        kinematic_hand: (3,) the hand by forward kinematics: it must project into the image,
            and the seeds of region B lie on the way to it from the elbow.
        starts: (n, 3) guesses of the hand's centre.
        exclude: ``capsule_table`` of the body parts whose pixels are never hand.
        settings: ``search_settings`` of the search's constants.
    """

    elbow: np.ndarray
    wrist: np.ndarray
    axis: np.ndarray
    kinematic_hand: np.ndarray
    starts: np.ndarray
    exclude: np.ndarray
    settings: np.ndarray


def search_settings(length_m: float, radius_m: float, kernel_m: float, cut_m: float,
                    grow_radius_m: float, grow_depth_m: float, recover_flying: bool,
                    crop_radius_m: float, seed_fractions: Sequence[float]) -> np.ndarray:
    """The constants of ``find_arm_hand``, as one array (built once per configuration).

    The first seven are those of ``HandSearch``; ``crop_radius_m`` is the margin of the
    hand's crop around the capsule and the guesses; ``seed_fractions`` place region B's seeds
    between the elbow (0) and the kinematic hand (1).
    """
    return np.array([length_m, radius_m, kernel_m, cut_m, grow_radius_m, grow_depth_m,
                     1.0 if recover_flying else 0.0, crop_radius_m, *seed_fractions],
                    dtype=np.float64)


def find_arm_hand(arm: ArmHand, mask: np.ndarray, depth: np.ndarray, raw_depth: np.ndarray,
                  origin: tuple[int, int], intrinsics: Intrinsics,
                  threshold_m: Optional[float]) -> Optional[HandSegment]:
    """Steps 2 (per arm) and 4 in one compiled call: the hand's crop of the body region, the
    arm's region B in it, and ``find_hand`` there.

    The crop holds the capsule beyond the wrist and every guess, with a margin; region B is
    the body in front of ``threshold_m`` connected to seeds along the forearm (none without
    a threshold). The same as building a ``HandQuery`` of that crop and calling
    ``find_hand_in``, without the Python between the steps.

    Args:
        arm: the arm's geometry and the search's constants.
        mask: (h, w) bool body pixels of the body's crop.
        depth: (h, w) float32 median-filtered depth of the crop, metres (region B's).
        raw_depth: (h, w) float32 unfiltered depth of the crop, metres (the hand's).
        origin: (top, left) of the body's crop in the image.
        intrinsics: the depth image's intrinsics.
        threshold_m: Otsu's split of the body, or None.

    Returns:
        The hand segment, or None when the kinematic hand or the crop falls outside the image.
    """
    wrist = np.asarray(arm.wrist, dtype=np.float64)
    axis = np.asarray(arm.axis, dtype=np.float64)
    # numpy's dot, as find_hand_in takes it (a compiled sum would round differently).
    wrist_along = float(wrist @ axis)
    threshold = _NO_THRESHOLD if threshold_m is None else np.float32(threshold_m)
    camera = np.array([intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy,
                       float(intrinsics.width), float(intrinsics.height), float(origin[0]),
                       float(origin[1]), wrist_along])
    found, rows, cols, depths, hand_count, hand_depth, u0, v0 = _arm_hand_kernel(
        mask, depth, raw_depth, camera, np.asarray(arm.elbow, dtype=np.float64), wrist, axis,
        np.asarray(arm.kinematic_hand, dtype=np.float64), arm.starts, arm.exclude,
        arm.settings, threshold, _KERNEL_STEPS)
    if not found:
        return None
    return _segment(rows, cols, depths, hand_count, hand_depth, u0, v0, intrinsics)


def _segment(rows: np.ndarray, cols: np.ndarray, depths: np.ndarray, hand_count: int,
             hand_depth: float, u0: float, v0: float, intrinsics: Intrinsics) -> HandSegment:
    """The segment of a hand kernel's pixels, its centroid back-projected (empty: NaN)."""
    if hand_count == 0:
        return HandSegment(rows, cols, depths, (np.nan, np.nan), np.full(3, np.nan))
    position = np.array([(u0 - intrinsics.cx) * hand_depth / intrinsics.fx,
                         (v0 - intrinsics.cy) * hand_depth / intrinsics.fy, hand_depth])
    return HandSegment(rows, cols, depths, (u0, v0), position)


@numba.njit(cache=True, nogil=True)
def _arm_hand_kernel(mask: np.ndarray, depth: np.ndarray, raw_depth: np.ndarray,
                     camera: np.ndarray, elbow: np.ndarray, wrist: np.ndarray,
                     axis: np.ndarray, kinematic_hand: np.ndarray, starts: np.ndarray,
                     exclude: np.ndarray, settings: np.ndarray, threshold: np.float32,
                     kernel_steps: np.ndarray):
    """``find_arm_hand`` compiled: (found, rows, cols, depth, hand count, hand depth, u0, v0)."""
    fx, fy, cx, cy = camera[0], camera[1], camera[2], camera[3]
    image_width, image_height, origin_top, origin_left = camera[4], camera[5], camera[6], camera[7]
    length = settings[0]
    crop_radius_m = settings[7]
    fractions = settings[8:]
    empty_rows = np.empty(0, np.int64)
    nothing = (False, empty_rows, empty_rows, np.empty(0, np.float64), 0, np.nan, np.nan, np.nan)
    # The points to project: the kinematic hand, the reach of the search (the wrist, the
    # capsule's far end and every guess), the seeds of region B.
    n_reach = 2 + starts.shape[0]
    points = np.empty((1 + n_reach + fractions.size, 3))
    for axis_index in range(3):
        points[0, axis_index] = kinematic_hand[axis_index]
        points[1, axis_index] = wrist[axis_index]
        points[2, axis_index] = wrist[axis_index] + length * axis[axis_index]
        for start in range(starts.shape[0]):
            points[3 + start, axis_index] = starts[start, axis_index]
        for seed in range(fractions.size):
            points[1 + n_reach + seed, axis_index] = elbow[axis_index] + fractions[seed] * (
                kinematic_hand[axis_index] - elbow[axis_index])
    for point in range(points.shape[0]):
        if not points[point, 2] > 0.1:
            return nothing
    pixels = np.empty((points.shape[0], 2))
    for point in range(points.shape[0]):
        pixels[point, 0] = fx * points[point, 0] / points[point, 2] + cx
        pixels[point, 1] = fy * points[point, 1] / points[point, 2] + cy
    if not (0 <= pixels[0, 0] < image_width and 0 <= pixels[0, 1] < image_height):
        return nothing
    # The hand's crop: around the reach's projections, a margin of the crop radius at the
    # nearest of them, clipped to the body's crop.
    nearest = points[1, 2]
    low_u, low_v, high_u, high_v = pixels[1, 0], pixels[1, 1], pixels[1, 0], pixels[1, 1]
    for point in range(1, 1 + n_reach):
        nearest = min(nearest, points[point, 2])
        if not (np.isfinite(pixels[point, 0]) and np.isfinite(pixels[point, 1])):
            return nothing
        low_u, high_u = min(low_u, pixels[point, 0]), max(high_u, pixels[point, 0])
        low_v, high_v = min(low_v, pixels[point, 1]), max(high_v, pixels[point, 1])
    radius = crop_radius_m * fx / nearest
    low_u, high_u, low_v, high_v = low_u - radius, high_u + radius, low_v - radius, high_v + radius
    if not (np.isfinite(low_u) and np.isfinite(high_u) and np.isfinite(low_v)
            and np.isfinite(high_v)):
        return nothing
    body_height, body_width = mask.shape
    left = max(int(math.floor(max(low_u, -1.0))) - int(origin_left), 0)
    right = min(int(math.ceil(min(high_u, image_width + 1.0))) + 1 - int(origin_left), body_width)
    top = max(int(math.floor(max(low_v, -1.0))) - int(origin_top), 0)
    bottom = min(int(math.ceil(min(high_v, image_height + 1.0))) + 1 - int(origin_top),
                 body_height)
    if bottom <= top or right <= left:
        return nothing
    crop_mask = mask[top:bottom, left:right]
    offset_top, offset_left = origin_top + top, origin_left + left
    front = np.zeros((0, 0), np.bool_)
    if not np.isnan(threshold):
        seeds = np.empty((fractions.size, 2), np.int64)
        for seed in range(fractions.size):
            pixel = pixels[1 + n_reach + seed]
            seeds[seed, 0] = np.int64(np.rint(pixel[1])) - np.int64(offset_top)
            seeds[seed, 1] = np.int64(np.rint(pixel[0])) - np.int64(offset_left)
        front = front_connected_to(crop_mask, depth[top:bottom, left:right], threshold, seeds)
    basis = _basis_of(axis)
    search = np.array([fx, fy, cx, cy, offset_top, offset_left, camera[8], settings[0],
                       settings[1], settings[2], settings[3], settings[4], settings[5],
                       settings[6]])
    rows, cols, depths, hand_count, hand_depth = _hand_kernel(
        raw_depth[top:bottom, left:right], crop_mask, front, basis, wrist, starts, exclude,
        search, kernel_steps)
    if hand_count == 0:
        return True, rows, cols, depths, hand_count, hand_depth, np.nan, np.nan
    # Integer sums are exact: the same as the means.
    u0 = float(cols.sum()) / cols.size + offset_left
    v0 = float(rows.sum()) / rows.size + offset_top
    return True, rows, cols, depths, hand_count, hand_depth, u0, v0


def warm_up() -> None:
    """Compile the hand kernel a frame uses (or load it from numba's on-disk cache) now.

    The first call in a process takes about a second with the cache, ten without (the first
    run after installing); later calls cost microseconds. The corrector calls it when it is
    created, so no frame pays for it.
    """
    depth = np.zeros((3, 4), dtype=np.float32)
    depth[1, 1:3] = 1.0
    depth[0, 1] = 1.2
    intrinsics = Intrinsics(100.0, 100.0, 2.0, 1.0, 4, 3)
    axis = np.array([1.0, 0.0, 0.0])
    settings = search_settings(0.2, 0.1, 0.02, 0.0, 0.04, 0.03, True, 0.07, (0.5, 1.0))
    exclude = capsule_table((Capsule(np.zeros(3), axis, 0.01),))
    arm = ArmHand(np.array([-0.05, 0.0, 1.0]), np.array([-0.02, 0.0, 1.0]), axis,
                  np.array([0.0, 0.0, 1.0]), np.array([[0.0, 0.0, 1.0]]), exclude, settings)
    for threshold in (None, 1.1):
        find_arm_hand(arm, depth > 0, depth, depth, (0, 0), intrinsics, threshold)


def find_hand_in(query: HandQuery, intrinsics: Intrinsics) -> HandSegment:
    """``find_hand`` of the arguments held by ``query``."""
    search = query.search
    basis = _basis_of(np.asarray(search.axis, dtype=np.float64))
    starts = np.array([np.asarray(start, dtype=np.float64) for start in query.starts],
                      dtype=np.float64).reshape(-1, 3)
    front = _NO_FRONT if query.front is None else np.ascontiguousarray(query.front,
                                                                         dtype=np.bool_)
    settings = np.array([intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy,
                         float(query.offset[0]), float(query.offset[1]),
                         float(np.asarray(search.wrist, dtype=np.float64) @ basis[0]),
                         search.length_m, search.radius_m, search.kernel_m, search.cut_m,
                         search.grow_radius_m, search.grow_depth_m,
                         1.0 if search.recover_flying else 0.0], dtype=np.float64)
    wrist = np.asarray(search.wrist, dtype=np.float64)
    rows, cols, depth, hand_count, hand_depth = _hand_kernel(
        np.ascontiguousarray(query.depth, dtype=np.float32),
        np.ascontiguousarray(query.candidates, dtype=np.bool_), front, basis, wrist, starts,
        _capsule_table(search.exclude), settings, _KERNEL_STEPS)
    u0 = v0 = np.nan
    if hand_count:
        # Integer sums are exact: the same as the means, without their overhead.
        u0 = float(cols.sum()) / cols.size + query.offset[1]
        v0 = float(rows.sum()) / rows.size + query.offset[0]
    return _segment(rows, cols, depth, hand_count, hand_depth, u0, v0, intrinsics)


@numba.njit(cache=True, nogil=True)
def _hand_kernel(depth: np.ndarray, candidates: np.ndarray, front: np.ndarray,
                 basis: np.ndarray, wrist: np.ndarray, starts: np.ndarray,
                 capsules: np.ndarray, settings: np.ndarray, kernel_steps: np.ndarray):
    """The hand of one arm's crop: ``find_hand`` compiled, one pass per step over its pixels.

    Returns:
        (rows, cols, depth) of the hand's pixels then its flying pixels, the number of hand
        pixels (0 = no hand), and the hand's robust depth.
    """
    fx, fy, cx, cy, top, left, wrist_along = (settings[0], settings[1], settings[2],
                                              settings[3], settings[4], settings[5],
                                              settings[6])
    length, radius, kernel, cut = settings[7], settings[8], settings[9], settings[10]
    grow_radius, grow_depth, recover = settings[11], settings[12], settings[13] > 0.5
    height, width = depth.shape
    has_front = front.shape[0] == height and front.shape[1] == width
    # Every candidate pixel with a reading: back-projected, along and across the forearm.
    capacity = height * width
    pixel_row = np.empty(capacity, np.int64)
    pixel_col = np.empty(capacity, np.int64)
    pixel_z = np.empty(capacity, np.float64)
    pixel_along = np.empty(capacity, np.float64)
    pixel_re = np.empty(capacity, np.float64)
    pixel_im = np.empty(capacity, np.float64)
    pixel_x = np.empty(capacity, np.float64)
    pixel_y = np.empty(capacity, np.float64)
    kept = np.empty(capacity, np.int64)
    count = 0
    kept_count = 0
    front_count = 0
    front_re = 0.0
    front_im = 0.0
    wrist_re = basis[1, 0] * wrist[0] + basis[1, 1] * wrist[1] + basis[1, 2] * wrist[2]
    wrist_im = basis[2, 0] * wrist[0] + basis[2, 1] * wrist[1] + basis[2, 2] * wrist[2]
    for row in range(height):
        for col in range(width):
            if not candidates[row, col] or not depth[row, col] > 0:
                continue
            z = np.float64(depth[row, col])
            x = (col + (left - cx)) * z / fx
            y = (row + (top - cy)) * z / fy
            pixel_row[count] = row
            pixel_col[count] = col
            pixel_z[count] = z
            pixel_x[count] = x
            pixel_y[count] = y
            along = basis[0, 0] * x + basis[0, 1] * y + basis[0, 2] * z
            re = basis[1, 0] * x + basis[1, 1] * y + basis[1, 2] * z
            im = basis[2, 0] * x + basis[2, 1] * y + basis[2, 2] * z
            pixel_along[count] = along
            pixel_re[count] = re
            pixel_im[count] = im
            beyond = along - wrist_along
            if cut < beyond <= length and not _in_capsules(x, y, z, capsules):
                kept[kept_count] = count
                kept_count += 1
                if has_front and front[row, col] and math.hypot(re - wrist_re,
                                                                im - wrist_im) <= radius:
                    front_count += 1
                    front_re += re
                    front_im += im
            count += 1
    # The guesses: every start, then region B's centroid.
    guesses = starts.shape[0] + (1 if front_count > 0 else 0)
    guess_re = np.empty(guesses, np.float64)
    guess_im = np.empty(guesses, np.float64)
    for guess in range(starts.shape[0]):
        start = starts[guess]
        guess_re[guess] = basis[1, 0] * start[0] + basis[1, 1] * start[1] + basis[1, 2] * start[2]
        guess_im[guess] = basis[2, 0] * start[0] + basis[2, 1] * start[1] + basis[2, 2] * start[2]
    if front_count > 0:
        guess_re[guesses - 1] = front_re / front_count
        guess_im[guesses - 1] = front_im / front_count
    # The mean shift of every guess; the first to end on the most pixels wins.
    inside = np.zeros(kept_count, np.bool_)
    hand = np.zeros(kept_count, np.bool_)
    best_count = 0
    best_re = 0.0
    best_im = 0.0
    for guess in range(guesses):
        centre_re, centre_im = guess_re[guess], guess_im[guess]
        last_count = 0
        for step in range(kernel_steps.size):
            reach = kernel * kernel_steps[step]
            step_count = 0
            sum_re = 0.0
            sum_im = 0.0
            for index in range(kept_count):
                pixel = kept[index]
                near = math.hypot(pixel_re[pixel] - centre_re,
                                  pixel_im[pixel] - centre_im) <= reach
                if near:
                    step_count += 1
                    sum_re += pixel_re[pixel]
                    sum_im += pixel_im[pixel]
            if step_count == 0:
                break
            # This step's pixels are the guess's until a later step finds some.
            for index in range(kept_count):
                pixel = kept[index]
                inside[index] = math.hypot(pixel_re[pixel] - centre_re,
                                           pixel_im[pixel] - centre_im) <= reach
            last_count = step_count
            centre_re, centre_im = sum_re / step_count, sum_im / step_count
        if last_count > best_count:
            best_count = last_count
            best_re, best_im = centre_re, centre_im
            hand[:] = inside
    empty_rows = np.empty(0, np.int64)
    if best_count == 0:
        return empty_rows, empty_rows.copy(), np.empty(0, np.float64), 0, np.nan
    # The whole hand around the narrow core: within the grow radius of the core's line and
    # the grow depth of the core's median depth.
    if grow_radius > 0:
        core_depths = np.empty(best_count, np.float64)
        filled = 0
        for index in range(kept_count):
            if hand[index]:
                core_depths[filled] = pixel_z[kept[index]]
                filled += 1
        core_depth = np.median(core_depths)
        for index in range(kept_count):
            pixel = kept[index]
            if (not hand[index]
                    and math.hypot(pixel_re[pixel] - best_re,
                                   pixel_im[pixel] - best_im) <= grow_radius
                    and abs(pixel_z[pixel] - core_depth) <= grow_depth):
                hand[index] = True
    hand_count = 0
    for index in range(kept_count):
        if hand[index]:
            hand_count += 1
    hand_pixels = np.empty(hand_count, np.int64)
    filled = 0
    for index in range(kept_count):
        if hand[index]:
            hand_pixels[filled] = kept[index]
            filled += 1
    hand_depth = _robust_depth_of(pixel_z[hand_pixels], _HAND_INLIER_M)
    flying = np.empty(0, np.int64)
    if recover:
        flying = _flying_kernel(depth, pixel_row, pixel_col, pixel_z, pixel_x, pixel_y,
                                pixel_along, pixel_re, pixel_im, count, hand_pixels,
                                hand_depth, best_re, best_im, max(grow_radius, kernel),
                                grow_depth, capsules)
    total = hand_count + flying.size
    rows = np.empty(total, np.int64)
    cols = np.empty(total, np.int64)
    depths = np.empty(total, np.float64)
    for index in range(total):
        pixel = hand_pixels[index] if index < hand_count else flying[index - hand_count]
        rows[index] = pixel_row[pixel]
        cols[index] = pixel_col[pixel]
        depths[index] = pixel_z[pixel]
    return rows, cols, depths, hand_count, hand_depth


@numba.njit(cache=True, nogil=True)
def _robust_depth_of(depths: np.ndarray, inlier_m: float) -> float:
    """``robust_depth`` of depths known to be finite and positive (at least one)."""
    middle = np.median(depths)
    total = 0.0
    inliers = 0
    for value in depths:
        if abs(value - middle) <= inlier_m:
            total += value
            inliers += 1
    return total / inliers if inliers else middle


@numba.njit(cache=True, nogil=True)
def _flying_kernel(depth, pixel_row, pixel_col, pixel_z, pixel_x, pixel_y, pixel_along,
                   pixel_re, pixel_im, count, hand_pixels, hand_depth, centre_re, centre_im,
                   radius, margin, capsules):
    """The hand's flying pixels: the hand's silhouette the depth lost.

    At a thin hand's silhouette the sensor mixes the hand's depth with what lies behind it;
    those pixels still show the hand but back-project far behind it, out of the cylinder,
    and the centroid moves along the hand. A pixel next to the hand (8-connected), behind
    it in depth, outside the excluded parts, whose ray at the hand's depth falls inside the
    hand's cylinder, is one of them; the depth is mixed per pixel, so none has a neighbour
    of its own depth, and it lies between its neighbours in depth, clear of both.
    """
    height, width = depth.shape
    is_hand = np.zeros((height, width), np.bool_)
    lowest = np.inf
    highest = -np.inf
    for pixel in hand_pixels:
        is_hand[pixel_row[pixel], pixel_col[pixel]] = True
        lowest = min(lowest, pixel_along[pixel])
        highest = max(highest, pixel_along[pixel])
    found = np.empty(count, np.int64)
    found_count = 0
    for pixel in range(count):
        own = pixel_z[pixel]
        row, col = pixel_row[pixel], pixel_col[pixel]
        if is_hand[row, col] or not own > hand_depth + margin:
            continue
        near = False
        nearest = np.float32(depth[row, col])
        farthest = nearest
        twin = False
        for row_step in range(-1, 2):
            for col_step in range(-1, 2):
                if row_step == 0 and col_step == 0:
                    continue
                around_row, around_col = row + row_step, col + col_step
                reading = np.float32(0.0)
                if 0 <= around_row < height and 0 <= around_col < width:
                    reading = depth[around_row, around_col]
                    near = near or is_hand[around_row, around_col]
                if reading > 0:
                    nearest = min(nearest, reading)
                farthest = max(farthest, reading)
                twin = twin or abs(reading - own) <= margin
        if not near or twin or not (own > nearest + margin and own < farthest - margin):
            continue
        # The same ray at the hand's depth, within the hand's extent along the forearm (a
        # mixed pixel past the fingertips shows what lies beyond the hand) and its cylinder.
        scale = hand_depth / own
        along = pixel_along[pixel] * scale
        if not (lowest - _FLYING_MARGIN_M <= along <= highest + _FLYING_MARGIN_M):
            continue
        if math.hypot(pixel_re[pixel] * scale - centre_re,
                      pixel_im[pixel] * scale - centre_im) > radius:
            continue
        if _in_capsules(pixel_x[pixel], pixel_y[pixel], own, capsules):
            continue
        found[found_count] = pixel
        found_count += 1
    return found[:found_count]


@numba.njit(cache=True, nogil=True)
def _basis_of(axis: np.ndarray) -> np.ndarray:
    """(3, 3) rows: the forearm's direction as given, and two unit vectors across it,
    orthogonal to it and each other (crossed with the coordinate axis least aligned with
    the forearm)."""
    basis = np.empty((3, 3))
    x, y, z = axis[0], axis[1], axis[2]
    basis[0, 0], basis[0, 1], basis[0, 2] = x, y, z
    norm = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / norm, y / norm, z / norm
    if abs(x) <= abs(y) and abs(x) <= abs(z):
        first_x, first_y, first_z = 0.0, z, -y
    elif abs(y) <= abs(z):
        first_x, first_y, first_z = -z, 0.0, x
    else:
        first_x, first_y, first_z = y, -x, 0.0
    length = math.sqrt(first_x ** 2 + first_y ** 2 + first_z ** 2)
    first_x, first_y, first_z = first_x / length, first_y / length, first_z / length
    basis[1, 0], basis[1, 1], basis[1, 2] = first_x, first_y, first_z
    basis[2, 0] = y * first_z - z * first_y
    basis[2, 1] = z * first_x - x * first_z
    basis[2, 2] = x * first_y - y * first_x
    return basis


