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

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from kinhand_ros.core.capsules import Capsule, capsule_table
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.hand_kernels import (HAND_INLIER_M, arm_hand_kernel, basis_of,
                                           hand_kernel, robust_depth_of)
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.core.vector3 import all_finite, norm


# The mean shift's radius at each step, as multiples of the final radius: wide enough at
# first to reach the hand from a guess a few centimetres off, then narrowing onto it.
_KERNEL_STEPS = np.array([2.5, 1.75, 1.25, 1.0, 1.0])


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


def robust_depth(depths: np.ndarray, inlier_m: float = HAND_INLIER_M) -> Optional[float]:
    """The hand's depth: the mean of the depths within ``inlier_m`` of their median.

    Flying pixels at the hand's silhouette lie between the hand and what is behind it, far
    from the median; they are left out.

    Returns:
        The depth in metres, or None without a valid depth.
    """
    depths = depths[np.isfinite(depths) & (depths > 0)]
    if depths.size == 0:
        return None
    return float(robust_depth_of(depths.astype(np.float64), float(inlier_m)))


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
    found, rows, cols, depths, hand_count, hand_depth, u0, v0 = arm_hand_kernel(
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
    basis = basis_of(np.asarray(search.axis, dtype=np.float64))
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
    rows, cols, depth, hand_count, hand_depth = hand_kernel(
        np.ascontiguousarray(query.depth, dtype=np.float32),
        np.ascontiguousarray(query.candidates, dtype=np.bool_), front, basis, wrist, starts,
        capsule_table(search.exclude), settings, _KERNEL_STEPS)
    u0 = v0 = np.nan
    if hand_count:
        # Integer sums are exact: the same as the means, without their overhead.
        u0 = float(cols.sum()) / cols.size + query.offset[1]
        v0 = float(rows.sum()) / rows.size + query.offset[0]
    return _segment(rows, cols, depth, hand_count, hand_depth, u0, v0, intrinsics)


# The paper's search found a hand farther than this from the end of the arm followed beside
# the body: it took another body part, and the arm's end is the hand.
BESIDE_END_M = 0.15


def segment_problem(segment: HandSegment, kinematic_hand: np.ndarray, config: CorrectorConfig,
                    beside_end: Optional[HandCut] = None) -> str:
    """Why the hand segment cannot be used, or ''.

    Args:
        segment: the hand search's segment.
        kinematic_hand: (3,) the kinematic hand the correction is bounded around.
        config: ``min_hand_pixels`` (fewer segment pixels are too few) and
            ``max_correction_m`` (a segment farther from ``kinematic_hand`` is refused).
        beside_end: the hand cut at the end of the arm followed beside the body, or None.
    """
    min_pixels, max_correction_m = config.min_hand_pixels, config.max_correction_m
    if segment.count < min_pixels:
        return 'hand_too_few_pixels'
    if not all_finite(segment.position):
        return 'hand_no_depth'
    if norm(segment.position - kinematic_hand) > max_correction_m:
        return 'hand_correction_too_large'
    if beside_end is not None:
        # The search took another body part (a torso beside a drifted wrist).
        if norm(segment.position - beside_end.position) > BESIDE_END_M:
            return 'hand_off_the_arm_end'
    return ''
