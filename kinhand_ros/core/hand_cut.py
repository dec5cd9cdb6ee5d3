"""The paper's hand on real hands: the arm's pixels beyond the wrist, along the hand itself.

Eq. 11-12 of the paper take the hand as the centroid of the arm's pixels beyond the wrist.
Real wrists bend (up to 70 degrees), so "beyond" is measured along the hand's own direction
(wrist to hand), not along the forearm. Real hands are fists or open hands, 8-20 cm long,
so the pixels kept are those within a generous box beyond the wrist, at the depth of the
hand: a torso, thigh or face behind the hand is a depth step away and is left out, and the
body parts the hand is not (thighs, head) are excluded as capsules.

``arm_points`` gathers the body's pixels around an arm once, back-projected; both the arm
following and the hand cut work on those points.
"""

import math
from dataclasses import dataclass
from typing import Optional

import numba
import numpy as np

from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.capsules import in_capsules
from kinhand_ros.core.point_buffers import BUFFERS
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.core.vector3 import all_finite, norm

# Pixels within this of the hand's seed give the hand's depth.
_SEED_RADIUS_M = 0.06
# Fewer seed pixels than this: the hand is not at the seed.
_MIN_SEED_PIXELS = 3
# A hand cut at the end of an arm followed because the search beyond the wrist found no hand
# lies at most this far from the tracker's guess. Farther, the arm ran onto another body part
# (sim two_bodies: a second person in front of the hidden hand, 45-55 cm off); a hand held
# at the face lies 12-20 cm from a drifted guess (matrix desk_face). 0.35 against 0.25: real
# depth s1-4 two more INFERRED hands right, the rest identical.
LOST_HAND_REACH_M = 0.35
# A trusted swing table's wrist farther than this from the tracker's own INFERRED wrist is of
# another pose (the table knows the upper arm's angle only: a hand raised to the face from the
# desk, matrix desk_face, puts it 25-33 cm off): the arm is followed through the depth all the
# same. 0.25 against 0.15: the desk waves' INFERRED hands stay (0.15: 75.0 -> 56-69%).
DOUBTED_TABLE_WRIST_M = 0.25


@dataclass(frozen=True)
class ArmPoints:
    """The body's pixels around one arm, back-projected.

    Attributes:
        points: (n, 3) float64 positions in the camera frame, metres.
        rows: (n,) image rows.
        cols: (n,) image columns.
        metres_per_pixel: lateral size of a pixel at the arm's depth (for pixel counts).
    """

    points: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    metres_per_pixel: float

    @property
    def count(self) -> int:
        """The number of points."""
        return int(self.points.shape[0])

    def kept(self, keep: np.ndarray) -> 'ArmPoints':
        """The points where ``keep`` (n,) is True, in order (``self`` where every one is)."""
        if keep.all():
            return self
        return ArmPoints(self.points[keep], self.rows[keep], self.cols[keep],
                         self.metres_per_pixel)


@dataclass(frozen=True)
class HandCut:
    """The hand beyond a wrist.

    Attributes:
        position: (3,) mean of the hand's points.
        count: number of hand pixels.
        extent_m: the hand's length along its direction (95th percentile of 'along').
    """

    position: np.ndarray
    count: int
    extent_m: float


def arm_points(raw_depth: np.ndarray, mask: np.ndarray, origin: tuple[int, int],
               intrinsics: Intrinsics, centre: np.ndarray, radius_m: float,
               near: Optional[tuple[np.ndarray, float]] = None) -> ArmPoints:
    """The body pixels of a crop whose 3D point lies within ``radius_m`` of ``centre``.

    Args:
        raw_depth: (h, w) float32 unfiltered depth of the body's crop, metres (0 = none).
        mask: (h, w) bool body pixels of the crop.
        origin: (top, left) of the crop in the image.
        intrinsics: the depth image's intrinsics.
        centre: (3,) centre of the ball (the elbow).
        radius_m: radius of the ball (the reach of forearm and hand).
        near: optionally (point, radius): only the points also within that radius of that
            point (the same points in the same order, less those outside it).

    Returns:
        The points (possibly none).
    """
    centre = np.asarray(centre, dtype=np.float64)
    camera = np.array([intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy,
                       float(origin[0]), float(origin[1])])
    near_centre, near_radius = centre, np.inf
    if near is not None and all_finite(near[0]):
        near_centre, near_radius = np.asarray(near[0], dtype=np.float64), float(near[1])
    points, rows, cols = BUFFERS.take_largest()
    count = _ball_points(raw_depth, mask, camera, centre, float(radius_m), near_centre,
                         near_radius, points, rows, cols)
    if count < 0:       # the arrays were too small for the pixels that can be in the ball
        points, rows, cols = BUFFERS.take(-count)
        count = _ball_points(raw_depth, mask, camera, centre, float(radius_m), near_centre,
                             near_radius, points, rows, cols)
    return ArmPoints(points[:count], rows[:count], cols[:count],
                     float(max(centre[2], 0.1) / intrinsics.fx))


def points_around_arm(region: BodyRegion, intrinsics: Intrinsics, elbow: np.ndarray,
                      forearm_length: float, beyond_m: float = 0.25,
                      near: Optional[tuple[np.ndarray, float]] = None) -> ArmPoints:
    """The body's points within reach of the elbow: the forearm, and ``beyond_m`` more (a
    hand and a margin); ``arm_points`` on the body's region (``near`` as there).

    The points are gathered once per region and question (``region.gathered``), and shared:
    no caller writes into them.
    """
    radius = forearm_length + beyond_m
    key = (intrinsics, float(radius), *np.asarray(elbow, dtype=np.float64).tolist())
    if near is not None:
        key += (float(near[1]), *np.asarray(near[0], dtype=np.float64).tolist())
    points = region.gathered.get(key)
    if points is None:
        points = region.gathered[key] = arm_points(
            region.raw_depth, region.mask, (region.roi.top, region.roi.left), intrinsics,
            elbow, radius, near)
    return points


@numba.njit(cache=True, nogil=True)
def _ball_points(depth: np.ndarray, mask: np.ndarray, camera: np.ndarray, centre: np.ndarray,
                 radius: float, near: np.ndarray, near_radius: float, points: np.ndarray,
                 rows: np.ndarray, cols: np.ndarray) -> int:
    """The body pixels within ``radius`` of ``centre`` (and, for a finite ``near_radius``,
    within it of ``near``), written to the start of ``points``, ``rows`` and ``cols``: their
    count, or minus the arrays' length they need where they are shorter (nothing written)."""
    fx, fy, cx, cy, top, left = camera[0], camera[1], camera[2], camera[3], camera[4], camera[5]
    limited = near_radius < np.inf
    low_row, high_row, low_col, high_col = _ball_box(camera, centre, radius, depth.shape)
    if limited:
        box = _ball_box(camera, near, near_radius, depth.shape)
        low_row, high_row = max(low_row, box[0]), min(high_row, box[1])
        low_col, high_col = max(low_col, box[2]), min(high_col, box[3])
    # Each row's columns whose rays can meet the ball(s): the arrays must hold as many points
    # as those columns have pixels.
    spans = np.empty((max(high_row - low_row, 0), 2), np.int64)
    capacity = 0
    for row in range(low_row, high_row):
        ray_v = (row + (top - cy)) / fy
        first, last = _silhouette_columns(centre, radius, ray_v, fx, cx - left, low_col,
                                          high_col)
        if limited:
            first, last = _silhouette_columns(near, near_radius, ray_v, fx, cx - left,
                                              first, max(last, first))
        spans[row - low_row, 0], spans[row - low_row, 1] = first, last
        capacity += max(last - first, 0)
    if capacity > min(points.shape[0], rows.shape[0], cols.shape[0]):
        return -capacity
    count = 0
    radius_sq, near_sq = radius * radius, near_radius * near_radius
    for row in range(low_row, high_row):
        for col in range(spans[row - low_row, 0], spans[row - low_row, 1]):
            if not mask[row, col] or not depth[row, col] > 0:
                continue
            z = np.float64(depth[row, col])
            x = (col + (left - cx)) * z / fx
            y = (row + (top - cy)) * z / fy
            dx, dy, dz = x - centre[0], y - centre[1], z - centre[2]
            if dx * dx + dy * dy + dz * dz > radius_sq:
                continue
            if limited:
                nx, ny, nz = x - near[0], y - near[1], z - near[2]
                if nx * nx + ny * ny + nz * nz > near_sq:
                    continue
            points[count, 0], points[count, 1], points[count, 2] = x, y, z
            rows[count] = row + np.int64(top)
            cols[count] = col + np.int64(left)
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def _ball_box(camera: np.ndarray, centre: np.ndarray, radius: float, shape):
    """The rows and columns [low_row, high_row) x [low_col, high_col) of the crop the ball's
    bounding box can project onto: the extremes of x / z and y / z over its corners (z
    clipped in front of the camera)."""
    fx, fy, cx, cy, top, left = camera[0], camera[1], camera[2], camera[3], camera[4], camera[5]
    height, width = shape
    z_low, z_high = max(centre[2] - radius, 0.1), max(centre[2] + radius, 0.1)
    low_u, high_u = _projected_span(centre[0], radius, z_low, z_high)
    low_v, high_v = _projected_span(centre[1], radius, z_low, z_high)
    low_row = max(int(math.floor(fy * low_v + cy - top)), 0)
    high_row = min(int(math.ceil(fy * high_v + cy - top)) + 1, height)
    low_col = max(int(math.floor(fx * low_u + cx - left)), 0)
    high_col = min(int(math.ceil(fx * high_u + cx - left)) + 1, width)
    return low_row, high_row, low_col, high_col


@numba.njit(cache=True, nogil=True)
def _silhouette_columns(centre: np.ndarray, radius: float, ray_v: float, fx: float,
                        column_offset: float, low_col: int, high_col: int):
    """The columns [first, last) of one image row whose rays can meet the ball, within
    [low_col, high_col); a superset (the ball grown by a millimetre, a column of margin),
    so that the exact test of every point keeps the same points."""
    # The ray (u, ray_v, 1) meets the ball when (C.d)^2 >= |d|^2 (|C|^2 - r^2): a quadratic
    # in u, an interval when the camera lies outside the ball's cylinder along x.
    grown = radius + 1e-3
    slack = centre[0] * centre[0] + centre[1] * centre[1] + centre[2] * centre[2] - grown * grown
    quadratic = slack - centre[0] * centre[0]
    if not quadratic > 1e-6:
        return low_col, high_col
    offset = centre[1] * ray_v + centre[2]
    linear = centre[0] * offset
    discriminant = linear * linear - quadratic * (slack * (ray_v * ray_v + 1.0) - offset * offset)
    if not discriminant >= 0.0:
        return low_col, low_col
    root = math.sqrt(discriminant)
    first = fx * ((linear - root) / quadratic) + column_offset - 1.0
    last = fx * ((linear + root) / quadratic) + column_offset + 2.0
    first = min(max(first, float(low_col)), float(high_col))
    last = min(max(last, float(low_col)), float(high_col))
    return int(math.floor(first)), int(math.ceil(last))


@numba.njit(cache=True, nogil=True)
def _projected_span(centre: float, radius: float, z_low: float, z_high: float):
    """The smallest and largest lateral / depth ratio over a box's corners."""
    low, high = np.inf, -np.inf
    for lateral in (centre - radius, centre + radius):
        for depth in (z_low, z_high):
            ratio = lateral / depth
            low, high = min(low, ratio), max(high, ratio)
    return low, high


def cut_reach(length_m: float, radius_m: float, cut_m: float) -> float:
    """How far from the wrist a point ``cut_hand`` keeps can lie (and a millimetre more):
    gathering only the arm's points within it (``arm_points``' ``near``) gives the same cut."""
    return float(math.hypot(max(length_m, abs(cut_m)), radius_m)) + 1e-3


def near_guess(position: np.ndarray, guess: np.ndarray,
               reach_m: float = LOST_HAND_REACH_M) -> bool:
    """Whether ``position`` (a hand found only at the arm's end) lies within ``reach_m`` of
    the tracker's guess (False where the guess is not finite)."""
    gap = np.asarray(position, dtype=np.float64) - np.asarray(guess, dtype=np.float64)
    return norm(gap) <= reach_m       # np.sqrt(gap @ gap), in Python floats


def cut_hand(arm: ArmPoints, wrist: np.ndarray, direction: np.ndarray, seed: np.ndarray,
             length_m: float, radius_m: float, depth_band_m: float, cut_m: float,
             exclude: np.ndarray, min_pixels: int,
             behind_m: Optional[float] = None) -> Optional[HandCut]:
    """The paper's hand: the arm's points beyond the wrist along the hand, at its depth.

    Args:
        arm: the body's points around the arm.
        wrist: (3,) where the arm is cut.
        direction: (3,) unit direction of the hand (wrist toward the hand).
        seed: (3,) a point on the hand: the points near it give the hand's depth.
        length_m: points up to this far beyond the wrist are kept...
        radius_m: ...within this distance of the line through the wrist along ``direction``...
        depth_band_m: ...and within this depth of the hand's depth.
        cut_m: the cut lies this far beyond the wrist (the forearm's rounded end).
        exclude: ``capsule_table`` of the body parts whose points are never hand.
        min_pixels: fewer hand points than this give None.
        behind_m: points at most this far behind the hand's depth are kept (None:
            ``depth_band_m``, the band then even; a hand lying on the body has the body
            right behind it).

    Returns:
        The hand, or None when too few points are left.
    """
    wrist = np.asarray(wrist, dtype=np.float64).reshape(-1)
    direction = np.asarray(direction, dtype=np.float64).reshape(-1)
    seed = np.asarray(seed, dtype=np.float64).reshape(-1)
    if arm.count < min_pixels or not (_usable_vector(wrist) and _usable_vector(direction)
                                      and _usable_vector(seed)):
        return None
    result = _cut_kernel(arm.points, wrist, direction, seed,
                         np.array([length_m, radius_m, depth_band_m, cut_m, _SEED_RADIUS_M,
                                   float(_MIN_SEED_PIXELS),
                                   depth_band_m if behind_m is None else behind_m]), exclude)
    count, position, extent = result
    if count < min_pixels:
        return None
    return HandCut(position, int(count), float(extent))


def _usable_vector(vector: np.ndarray) -> bool:
    """Whether a flat float64 ``vector`` is a finite 3-vector."""
    return vector.shape == (3,) and all_finite(vector)


@numba.njit(cache=True, nogil=True)
def _cut_kernel(points: np.ndarray, wrist: np.ndarray, direction: np.ndarray,
                seed: np.ndarray, settings: np.ndarray, exclude: np.ndarray):
    """``cut_hand`` compiled: (count, mean position, extent along the hand)."""
    length, radius, band, cut = settings[0], settings[1], settings[2], settings[3]
    seed_radius, min_seed, behind = settings[4], settings[5], settings[6]
    n = points.shape[0]
    # The points beyond the wrist (in their order) and how far along the hand each lies.
    beyond = np.empty(n, np.int64)
    along = np.empty(n)
    seed_depths = np.empty(n)
    found, seeded = 0, 0
    for index in range(n):
        x, y, z = points[index, 0], points[index, 1], points[index, 2]
        rx, ry, rz = x - wrist[0], y - wrist[1], z - wrist[2]
        a = rx * direction[0] + ry * direction[1] + rz * direction[2]
        if not (cut < a <= length):
            continue
        qx, qy, qz = rx - a * direction[0], ry - a * direction[1], rz - a * direction[2]
        if qx * qx + qy * qy + qz * qz > radius * radius:
            continue
        if in_capsules(x, y, z, exclude):
            continue
        beyond[found], along[found] = index, a
        found += 1
        sx, sy, sz = x - seed[0], y - seed[1], z - seed[2]
        if sx * sx + sy * sy + sz * sz <= seed_radius * seed_radius:
            seed_depths[seeded] = z
            seeded += 1
    nothing = (0, np.full(3, np.nan), np.nan)
    if seeded < min_seed:
        return nothing
    hand_depth = np.median(seed_depths[:seeded])
    # Scalar sums in the points' order, as numpy's adds of rows were.
    total_x, total_y, total_z, count = 0.0, 0.0, 0.0, 0
    kept_along = np.empty(found)
    for position in range(found):
        index = beyond[position]
        if -band <= points[index, 2] - hand_depth <= behind:
            total_x += points[index, 0]
            total_y += points[index, 1]
            total_z += points[index, 2]
            kept_along[count] = along[position]
            count += 1
    if count == 0:
        return nothing
    extent = np.percentile(kept_along[:count], 95.0)
    return count, np.array([total_x / count, total_y / count, total_z / count]), extent


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels of this module."""
    depth = np.full((4, 4), 1.0, dtype=np.float32)
    mask = np.ones((4, 4), dtype=np.bool_)
    intrinsics = Intrinsics(100.0, 100.0, 2.0, 2.0, 4, 4)
    arm = arm_points(depth, mask, (0, 0), intrinsics, np.array([0.0, 0.0, 1.0]), 0.5)
    empty = np.zeros((0, 8))
    cut_hand(arm, np.array([-0.01, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]),
             np.array([0.0, 0.0, 1.0]), 0.2, 0.1, 0.06, 0.0, empty, 1)
