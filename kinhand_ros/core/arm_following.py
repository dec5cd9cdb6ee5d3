"""Following the arm through the depth from the TRACKED elbow to its end.

Where the tracker's hand and wrist are only INFERRED, the elbow usually is still TRACKED.
The hand then lies at the end of the arm: among the body's points within reach of the
elbow (forearm plus hand), not on the upper arm, the ones farthest from the elbow. A hand
the Kinect gives up on is mostly one in front of the body; the arm's points in front of
the body (nearer than the paper's Otsu split, or the torso's depth) are then the forearm
and hand alone, and their end is the hand. The hand's track (``hand_track``) gates the
end found: a hand does not jump 30 cm in 33 ms.

The wrist lies on the arm between the elbow and the hand, at the learned forearm length.
"""

import math
import threading
from dataclasses import dataclass
from typing import Optional

import numba
import numpy as np

from kinhand_ros.core.hand_cut import ArmPoints
from kinhand_ros.core.medians import quantile_linear
from kinhand_ros.core.vector3 import norm as vector_norm

# The elbow's own points are not the arm's end.
_ELBOW_CLEARANCE_M = 0.08
# The hand reaches this far beyond the wrist.
_HAND_REACH_M = 0.20
# The upper arm is a capsule of this radius from the shoulder to the elbow.
_UPPER_ARM_RADIUS_M = 0.06
# The other arm's upper arm is a wider capsule: in arm cross this hand lies on the other
# forearm below the other elbow, and the arm followed past it runs on along the other upper
# arm, 7-9 cm off its shoulder-elbow line (real depth, subjects 1-4, INFERRED hands: 6 cm
# -> 8 cm seed 13 +0, seed 14 +0; 10 cm +0, +17 (s1 right arm cross +15); 12 cm -2, +22).
_OTHER_UPPER_ARM_RADIUS_M = 0.10
# The arm's end: its points within this of the farthest (90th percentile) distance.
_END_DEPTH_M = 0.06
# The mean shift onto the hand: radius, steps.
_HAND_RADIUS_M = 0.06
_SHIFT_STEPS = 4
# Points nearer the camera than the body's split by this are in front of the body.
_FRONT_MARGIN_M = 0.02
# A hand's centre nearer the elbow than a forearm and this has its wrist this far before it:
# the end's centre lies within the hand, 2-3 cm short of the tracker's hand joint (real depth,
# subjects 1-4, INFERRED hands against 5 cm: 4 cm seed 13 +6, seed 14 +33, wrists 0.4 mm
# nearer; 3 cm +8, +9 but s1 right -7 on seed 14).
_WRIST_BEFORE_HAND_M = 0.04
# A tracker's wrist fits the followed arm within these: its distance from the elbow against
# the forearm length, and its distance from the nearest of the arm's points.
_WRIST_LENGTH_TOLERANCE_M = 0.07
_WRIST_ON_ARM_M = 0.05
# Squared once, as the numpy code squared them.
_UPPER_ARM_RADIUS_SQ = _UPPER_ARM_RADIUS_M ** 2
_OTHER_UPPER_ARM_RADIUS_SQ = _OTHER_UPPER_ARM_RADIUS_M ** 2
_HAND_RADIUS_SQ = _HAND_RADIUS_M ** 2
_NO_UPPER_ARM = np.zeros((2, 3))


@dataclass(frozen=True)
class ArmEnd:
    """Where the arm ends.

    Attributes:
        hand: (3,) centre of the arm's end (the hand), metres.
        wrist: (3,) the wrist on the arm, at the forearm length from the elbow.
        direction: (3,) unit direction from the wrist toward the hand.
        count: points of the arm's end.
        in_front: True when the end was found among the points in front of the body.
        tracked: True when the end lies where the hand's track expected it.
    """

    hand: np.ndarray
    wrist: np.ndarray
    direction: np.ndarray
    count: int
    in_front: bool
    tracked: bool = False


@dataclass(frozen=True)
class ArmGeometry:
    """The joints the arm is followed from.

    Attributes:
        shoulder: (3,) the shoulder.
        elbow: (3,) the TRACKED elbow.
        forearm_m: the learned forearm length.
        front_depth_m: points nearer than this are in front of the body (NaN: unknown).
        other_upper_arm: (2, 3) the other arm's shoulder and elbow, or None (its points,
            within 10 cm of them, are not this arm's).
    """

    shoulder: np.ndarray
    elbow: np.ndarray
    forearm_m: float
    front_depth_m: float
    other_upper_arm: Optional[np.ndarray] = None


def arm_candidates(arm: ArmPoints, geometry: ArmGeometry) -> tuple[np.ndarray, np.ndarray]:
    """The points that can be forearm or hand, and their distance from the elbow."""
    other, has_other = _other_upper_arm(geometry)
    return _candidates(arm.points, _vector(geometry.shoulder), _vector(geometry.elbow),
                       float(geometry.forearm_m), other, has_other)


def follow_arm(arm: ArmPoints, geometry: ArmGeometry, prediction: Optional[np.ndarray],
               gate_m: float, min_pixels: int) -> Optional[ArmEnd]:
    """The arm's end, followed from the elbow through the depth.

    Args:
        arm: the body's points around the arm.
        geometry: the joints and lengths of the arm.
        prediction: (3,) where the hand's track expects the hand, or None.
        gate_m: an end farther than this from ``prediction`` is refused.
        min_pixels: fewer points at the end than this give None.

    Returns:
        The arm's end, or None when it cannot be told (too few points, or only an end the
        track rules out).
    """
    other, has_other = _other_upper_arm(geometry)
    tracked = prediction is not None
    predicted = _vector(prediction) if tracked else np.zeros(3)
    floats, flags = _SCRATCH.arrays(arm.count)
    found, hand, count, in_front = _follow(
        arm.points, _vector(geometry.shoulder), _vector(geometry.elbow),
        float(geometry.forearm_m), other, has_other, float(geometry.front_depth_m),
        int(min_pixels), predicted, tracked, float(gate_m), floats, flags)
    if not found:
        return None
    return _end_of(geometry, hand, int(count), bool(in_front), tracked)


class _Scratch(threading.local):
    """The compiled follow's working memory, kept from call to call (one per thread).

    Its arrays take a few hundred KB for a near arm; allocated afresh each call, their
    pages were faulted in anew each time, which cost more than the passes over them
    (320x240 at 1.2 m: 80-100 page faults a call).
    """

    def __init__(self) -> None:
        self.floats = np.empty(0)
        self.flags = np.empty(0, np.bool_)

    def arrays(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """(floats, flags) of at least ``_FLOATS_PER_POINT`` and ``_FLAGS_PER_POINT`` times
        ``count`` elements."""
        if self.floats.shape[0] < _FLOATS_PER_POINT * count:
            size = max(count, 2 * self.floats.shape[0] // _FLOATS_PER_POINT)
            self.floats = np.empty(_FLOATS_PER_POINT * size)
            self.flags = np.empty(_FLAGS_PER_POINT * size, np.bool_)
        return self.floats, self.flags


# Per point: its coordinates by column, its distance, a copy of a kept one and its distance;
# whether it is on an upper arm, whether it is kept.
_FLOATS_PER_POINT = 8
_FLAGS_PER_POINT = 2
_SCRATCH = _Scratch()


def _vector(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.float64).reshape(3)


def _other_upper_arm(geometry: ArmGeometry) -> tuple[np.ndarray, bool]:
    if geometry.other_upper_arm is None:
        return _NO_UPPER_ARM, False
    return np.ascontiguousarray(geometry.other_upper_arm, dtype=np.float64).reshape(2, 3), True


# The compiled steps. Their arithmetic is the plain one (products summed left to right,
# one rounding each), whatever numpy's BLAS or einsum would do on the host: the results
# are the same on every machine.

@numba.njit(cache=True, nogil=True)
def near_segment(points: np.ndarray, start: np.ndarray, end: np.ndarray, radius_sq: float,
                 max_fraction: float, near: np.ndarray) -> None:
    """``near[i]`` set where point i lies within the radius of the segment, up to
    ``max_fraction`` of it from ``start`` (others left as they are)."""
    sx, sy, sz = end[0] - start[0], end[1] - start[1], end[2] - start[2]
    length_sq = max(sx * sx + sy * sy + sz * sz, 1e-12)
    for index in range(points.shape[0]):
        rx = points[index, 0] - start[0]
        ry = points[index, 1] - start[1]
        rz = points[index, 2] - start[2]
        fraction = min(max((rx * sx + ry * sy + rz * sz) / length_sq, 0.0), 1.0)
        ox, oy, oz = rx - fraction * sx, ry - fraction * sy, rz - fraction * sz
        # Without a branch, so that the loop vectorizes.
        near[index] |= (ox * ox + oy * oy + oz * oz <= radius_sq) & (fraction < max_fraction)


@numba.njit(cache=True, nogil=True)
def _candidates(points: np.ndarray, shoulder: np.ndarray, elbow: np.ndarray,
                forearm_m: float, other: np.ndarray, has_other: bool):
    """``arm_candidates`` compiled: (keep, distance from the elbow)."""
    count = points.shape[0]
    distance = np.empty(count)
    keep = np.empty(count, np.bool_)
    _candidates_into(points, shoulder, elbow, forearm_m, other, has_other, distance,
                     np.empty(count, np.bool_), keep)
    return keep, distance


@numba.njit(cache=True, nogil=True)
def _candidates_into(points: np.ndarray, shoulder: np.ndarray, elbow: np.ndarray,
                     forearm_m: float, other: np.ndarray, has_other: bool,
                     distance: np.ndarray, upper: np.ndarray, keep: np.ndarray) -> None:
    """``_candidates`` into ``distance`` and ``keep`` (``upper``: working memory)."""
    count = points.shape[0]
    reach = forearm_m + _HAND_REACH_M
    for index in range(count):
        dx = points[index, 0] - elbow[0]
        dy = points[index, 1] - elbow[1]
        dz = points[index, 2] - elbow[2]
        distance[index] = math.sqrt(dx * dx + dy * dy + dz * dz)
    upper[:] = False
    near_segment(points, shoulder, elbow, _UPPER_ARM_RADIUS_SQ, 0.9, upper)
    if has_other:
        near_segment(points, other[0], other[1], _OTHER_UPPER_ARM_RADIUS_SQ, 1.0, upper)
    for index in range(count):
        keep[index] = ((distance[index] >= _ELBOW_CLEARANCE_M) & (distance[index] <= reach)
                       & (not upper[index]))


@numba.njit(cache=True, nogil=True)
def _follow(points: np.ndarray, shoulder: np.ndarray, elbow: np.ndarray, forearm_m: float,
            other: np.ndarray, has_other: bool, front_depth_m: float, min_pixels: int,
            prediction: np.ndarray, tracked: bool, gate_m: float, floats: np.ndarray,
            flags: np.ndarray):
    """``follow_arm`` compiled: (found, hand, count, in_front); ``floats`` and ``flags``
    are its working memory (``_Scratch.arrays``)."""
    size = points.shape[0]
    by_column = _by_column(points, floats[:3 * size])
    distance, keep = floats[3 * size:4 * size], flags[size:2 * size]
    _candidates_into(by_column, shoulder, elbow, forearm_m, other, has_other, distance,
                     flags[:size], keep)
    in_front = False
    if math.isfinite(front_depth_m):
        limit = front_depth_m - _FRONT_MARGIN_M
        front = 0
        for index in range(keep.shape[0]):
            if keep[index] and by_column[index, 2] < limit:
                front += 1
        if front >= min_pixels:
            in_front = True
            for index in range(keep.shape[0]):
                keep[index] = keep[index] and by_column[index, 2] < limit
    kept = int(keep.sum())
    nothing = (False, np.zeros(3), 0, in_front)
    if kept < min_pixels or kept == 0:
        return nothing
    chosen = floats[4 * size:4 * size + 3 * kept].reshape((kept, 3))
    reach = floats[7 * size:7 * size + kept]
    filled = 0
    for index in range(keep.shape[0]):
        if keep[index]:
            chosen[filled, 0] = by_column[index, 0]
            chosen[filled, 1] = by_column[index, 1]
            chosen[filled, 2] = by_column[index, 2]
            reach[filled] = distance[index]
            filled += 1
    # The arm's end: its points near the farthest (np.percentile's 90th, linear).
    threshold = quantile_linear(reach, 0.9) - _END_DEPTH_M
    start_x, start_y, start_z, ends = 0.0, 0.0, 0.0, 0
    for index in range(kept):
        if reach[index] >= threshold:
            start_x += chosen[index, 0]
            start_y += chosen[index, 1]
            start_z += chosen[index, 2]
            ends += 1
    hand, count = _shift(chosen, start_x / ends, start_y / ends, start_z / ends)
    if tracked and _distance(hand, prediction) > gate_m:
        hand, count = _shift(chosen, prediction[0], prediction[1], prediction[2])
        if count == 0 or _distance(hand, prediction) > gate_m:
            return nothing
    if count < min_pixels:
        return nothing
    return True, hand, count, in_front


@numba.njit(cache=True, nogil=True)
def _by_column(points: np.ndarray, memory: np.ndarray) -> np.ndarray:
    """``points`` (n, 3) copied into ``memory`` (3 n) in Fortran order: each coordinate
    contiguous, so that the passes over all points vectorize (several times faster than
    on (x, y, z) rows)."""
    columns = memory.reshape((3, points.shape[0]))
    for index in range(points.shape[0]):
        columns[0, index] = points[index, 0]
        columns[1, index] = points[index, 1]
        columns[2, index] = points[index, 2]
    return columns.T


@numba.njit(cache=True, nogil=True)
def _shift(points: np.ndarray, x: float, y: float, z: float):
    """A few mean-shift steps of a hand-sized ball from (x, y, z) over ``points``: (centre,
    count). The sums are scalars added in the points' order, as numpy's were."""
    count = 0
    for _ in range(_SHIFT_STEPS):
        total_x, total_y, total_z, found = 0.0, 0.0, 0.0, 0
        for index in range(points.shape[0]):
            dx, dy, dz = points[index, 0] - x, points[index, 1] - y, points[index, 2] - z
            if dx * dx + dy * dy + dz * dz <= _HAND_RADIUS_SQ:
                total_x += points[index, 0]
                total_y += points[index, 1]
                total_z += points[index, 2]
                found += 1
        if found == 0:
            break
        x, y, z, count = total_x / found, total_y / found, total_z / found, found
    return np.array([x, y, z]), count


@numba.njit(cache=True, nogil=True)
def _distance(first: np.ndarray, second: np.ndarray) -> float:
    dx, dy, dz = first[0] - second[0], first[1] - second[1], first[2] - second[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


def _end_of(geometry: ArmGeometry, hand: np.ndarray, count: int, in_front: bool,
            tracked: bool) -> Optional[ArmEnd]:
    """The wrist on the line from the elbow to the hand, at the forearm length."""
    toward = hand - geometry.elbow
    reach = vector_norm(toward)
    if reach < 1e-3:
        return None
    along = toward / reach
    # A hand nearer than a forearm (a wrist bent back) still has its wrist before it.
    wrist = geometry.elbow + min(geometry.forearm_m,
                                 max(reach - _WRIST_BEFORE_HAND_M, 0.5 * reach)) * along
    direction = hand - wrist
    norm = vector_norm(direction)
    direction = direction / norm if norm > 1e-3 else along
    return ArmEnd(hand, wrist, direction, count, in_front, tracked)


def wrist_fits_arm(arm: ArmPoints, elbow: np.ndarray, forearm_m: float,
                   wrist: np.ndarray) -> bool:
    """Whether a tracker's wrist lies on the arm where its wrist can be.

    It must lie at the forearm length from the elbow and on the arm's own points; a guess
    frozen where the arm was, or drifted toward the hip, does not.
    """
    if abs(vector_norm(wrist - elbow) - forearm_m) > _WRIST_LENGTH_TOLERANCE_M:
        return False
    return on_arm(arm, wrist)


def on_arm(arm: ArmPoints, position: np.ndarray) -> bool:
    """Whether ``position`` lies on the body's points around the arm (within 5 cm of one)."""
    if arm.count == 0:
        return False
    position = np.asarray(position, dtype=np.float64).reshape(3)
    return _any_within(arm.points, position[0], position[1], position[2],
                       _WRIST_ON_ARM_M ** 2)


# The points are tested this many at a time without a branch; the test stops after the
# block holding the first near one.
_BLOCK_POINTS = 64


@numba.njit(cache=True, nogil=True)
def _any_within(points: np.ndarray, x: float, y: float, z: float, limit_sq: float) -> bool:
    """Whether any of ``points`` (n, 3) lies within ``sqrt(limit_sq)`` of (x, y, z): the
    nearest one's squared distance at most ``limit_sq``."""
    for start in range(0, points.shape[0], _BLOCK_POINTS):
        near = False
        for index in range(start, min(start + _BLOCK_POINTS, points.shape[0])):
            dx, dy, dz = points[index, 0] - x, points[index, 1] - y, points[index, 2] - z
            near |= dx * dx + dy * dy + dz * dz <= limit_sq
        if near:
            return True
    return False


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels of this module."""
    arm = ArmPoints(np.zeros((1, 3)), np.zeros(1, np.int64), np.zeros(1, np.int64), 0.001)
    on_arm(arm, np.zeros(3))
    geometry = ArmGeometry(np.array([0.0, -0.3, 1.0]), np.array([0.0, 0.0, 1.0]), 0.25, 1.0,
                           np.array([[0.3, -0.3, 1.0], [0.3, 0.0, 1.0]]))
    follow_arm(arm, geometry, np.zeros(3), 0.1, 1)
