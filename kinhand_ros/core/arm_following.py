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

from dataclasses import dataclass
from typing import Optional

import numba
import numpy as np

from kinhand_ros.core.hand_cut import ArmPoints

# The elbow's own points are not the arm's end.
_ELBOW_CLEARANCE_M = 0.08
# The hand reaches this far beyond the wrist.
_HAND_REACH_M = 0.20
# The upper arm is a capsule of this radius from the shoulder to the elbow.
_UPPER_ARM_RADIUS_M = 0.06
# The arm's end: its points within this of the farthest (90th percentile) distance.
_END_DEPTH_M = 0.06
# The mean shift onto the hand: radius, steps.
_HAND_RADIUS_M = 0.06
_SHIFT_STEPS = 4
# Points nearer the camera than the body's split by this are in front of the body.
_FRONT_MARGIN_M = 0.02
# A tracker's wrist fits the followed arm within these: its distance from the elbow against
# the forearm length, and its distance from the nearest of the arm's points.
_WRIST_LENGTH_TOLERANCE_M = 0.07
_WRIST_ON_ARM_M = 0.05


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
        other_upper_arm: (2, 3) the other arm's shoulder and elbow, or None.
    """

    shoulder: np.ndarray
    elbow: np.ndarray
    forearm_m: float
    front_depth_m: float
    other_upper_arm: Optional[np.ndarray] = None


def _near_segment(points: np.ndarray, start: np.ndarray, end: np.ndarray,
                  radius_m: float, max_fraction: float = 1.0) -> np.ndarray:
    """(n,) bool: points within ``radius_m`` of the segment, up to ``max_fraction`` of it."""
    segment = end - start
    length_sq = max(float(segment @ segment), 1e-12)
    fraction = np.clip((points - start) @ segment / length_sq, 0.0, 1.0)
    offset = points - start - fraction[:, None] * segment
    return (np.einsum('ij,ij->i', offset, offset) <= radius_m ** 2) & (fraction < max_fraction)


def arm_candidates(arm: ArmPoints, geometry: ArmGeometry) -> tuple[np.ndarray, np.ndarray]:
    """The points that can be forearm or hand, and their distance from the elbow."""
    points = arm.points
    elbow = geometry.elbow
    offsets = points - elbow
    distance = np.sqrt(np.einsum('ij,ij->i', offsets, offsets))
    keep = (distance >= _ELBOW_CLEARANCE_M) & (distance <= geometry.forearm_m + _HAND_REACH_M)
    keep &= ~_near_segment(points, geometry.shoulder, elbow, _UPPER_ARM_RADIUS_M, 0.9)
    if geometry.other_upper_arm is not None:
        keep &= ~_near_segment(points, geometry.other_upper_arm[0], geometry.other_upper_arm[1],
                               _UPPER_ARM_RADIUS_M)
    return keep, distance


def _shift(points: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, int]:
    """A few mean-shift steps of a hand-sized ball over ``points``: (centre, count)."""
    centre, count = start, 0
    for _ in range(_SHIFT_STEPS):
        offsets = points - centre
        near = np.einsum('ij,ij->i', offsets, offsets) <= _HAND_RADIUS_M ** 2
        found = int(near.sum())
        if found == 0:
            break
        centre, count = points[near].mean(axis=0), found
    return centre, count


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
    keep, distance = arm_candidates(arm, geometry)
    in_front = False
    if np.isfinite(geometry.front_depth_m):
        front = keep & (arm.points[:, 2] < geometry.front_depth_m - _FRONT_MARGIN_M)
        if int(front.sum()) >= min_pixels:
            keep, in_front = front, True
    if int(keep.sum()) < min_pixels:
        return None
    points, reach = arm.points[keep], distance[keep]
    farthest = float(np.percentile(reach, 90.0))
    end = reach >= farthest - _END_DEPTH_M
    hand, count = _shift(points, points[end].mean(axis=0))
    if prediction is not None and float(np.linalg.norm(hand - prediction)) > gate_m:
        hand, count = _shift(points, np.asarray(prediction, dtype=np.float64))
        if count == 0 or float(np.linalg.norm(hand - prediction)) > gate_m:
            return None
    if count < min_pixels:
        return None
    return _end_of(geometry, hand, count, in_front, prediction is not None)


def _end_of(geometry: ArmGeometry, hand: np.ndarray, count: int, in_front: bool,
            tracked: bool) -> Optional[ArmEnd]:
    """The wrist on the line from the elbow to the hand, at the forearm length."""
    toward = hand - geometry.elbow
    reach = float(np.linalg.norm(toward))
    if reach < 1e-3:
        return None
    along = toward / reach
    # A hand nearer than a forearm (a wrist bent back) still has its wrist before it.
    wrist = geometry.elbow + min(geometry.forearm_m, max(reach - 0.05, 0.5 * reach)) * along
    direction = hand - wrist
    norm = float(np.linalg.norm(direction))
    direction = direction / norm if norm > 1e-3 else along
    return ArmEnd(hand, wrist, direction, count, in_front, tracked)


def wrist_fits_arm(arm: ArmPoints, elbow: np.ndarray, forearm_m: float,
                   wrist: np.ndarray) -> bool:
    """Whether a tracker's wrist lies on the arm where its wrist can be.

    It must lie at the forearm length from the elbow and on the arm's own points; a guess
    frozen where the arm was, or drifted toward the hip, does not.
    """
    if abs(float(np.linalg.norm(wrist - elbow)) - forearm_m) > _WRIST_LENGTH_TOLERANCE_M:
        return False
    return on_arm(arm, wrist)


def on_arm(arm: ArmPoints, position: np.ndarray) -> bool:
    """Whether ``position`` lies on the body's points around the arm (within 4 cm of one)."""
    if arm.count == 0:
        return False
    position = np.asarray(position, dtype=np.float64).reshape(3)
    return _nearest_sq(arm.points, position[0], position[1], position[2]) <= _WRIST_ON_ARM_M ** 2


@numba.njit(cache=True, nogil=True)
def _nearest_sq(points: np.ndarray, x: float, y: float, z: float) -> float:
    """The squared distance from (x, y, z) to the nearest of ``points`` (n, 3)."""
    nearest = np.inf
    for index in range(points.shape[0]):
        dx, dy, dz = points[index, 0] - x, points[index, 1] - y, points[index, 2] - z
        nearest = min(nearest, dx * dx + dy * dy + dz * dz)
    return nearest


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel of this module."""
    on_arm(ArmPoints(np.zeros((1, 3)), np.zeros(1, np.int64), np.zeros(1, np.int64), 0.001),
           np.zeros(3))
