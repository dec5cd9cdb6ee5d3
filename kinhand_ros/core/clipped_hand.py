"""A lost hand clipped by a thigh's capsule: its depth taken where its centroid's ray meets it.

The paper's search never takes a pixel inside a thigh's capsule (``capsules``). A hand resting
on the lap lies partly inside that capsule: the search keeps only the part of the hand away
from the thigh. Seen from the camera that part still spans most of the hand in the image
(a hand pointing at the camera is foreshortened: its centroid in the image moves little), but
its depths are those of its far end, so the hand's depth, their robust mean, lies behind the
hand (the matrix's desk_reach: 2-3 cm deeper than the hand's visible centre; across it 1 cm).
Where the search's own cylinder around the hand (beyond the wrist, along the forearm, at the
hand's depth) loses ``CLIPPED_SHARE`` or more of its pixels to a thigh's capsule, the hand is
moved along its centroid's ray to the depth of the body's surface on that ray: the median
depth of the pixels within ``RAY_RADIUS_M`` of the ray (and ``RAY_BAND_M`` of the hand's
depth), by at most ``MAX_SHIFT_M``.

Measured (run.sh, after ``thigh_search``'s shanks): matrix desk_reach/default 100 -> 117 of
126 INFERRED hands, palm 83 -> 110, knuckles 88 -> 116, freeze 85 -> 113; desk_wave/mixed_wide
14 -> 15 of 16, desk_face +2 (the guesses on the track and the hands resting on it: +1 to +4
a cell); real depth s1-4 identical in every figure; the four sim scenes identical. Without the ray's
depth band and the shift's bound the ray of two hands held over the lap ran between them onto
the body behind (desk_cross -4); at a share of 0.1, 3 fewer a desk_reach cell (0.03: walk/
mixed_near -1); without ``ON_TOP_COS`` the step moved walkers' hands hanging beside a thigh
toward the camera by 0.1-1.4 cm (two_bodies -1, the paper scene's INFERRED Z 3.3 -> 3.7 mm).
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core import kinematics
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.joints import TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite

# The share of the search's cylinder inside a thigh's capsule (against the pixels outside
# it) from which the hand is clipped by the thigh.
CLIPPED_SHARE = 0.05
# The pixels within this distance of the centroid's ray give the hand's depth...
RAY_RADIUS_M = 0.015
# ...those within this depth of the searched hand's (not the body behind a gap)...
RAY_BAND_M = 0.05
# ...and the hand moves along its ray by at most this.
MAX_SHIFT_M = 0.04
# At least this many pixels on the ray.
MIN_RAY_PIXELS = 3
# The hand rests on the thigh: it lies within 45 degrees of the body's up from the nearest
# thigh's axis (a hand hanging beside the thigh, a walker's, lies beside it).
ON_TOP_COS = 0.7
REASON = 'hand_depth_on_ray'
# The lost hands taken, by reason, with the method each comes with: the search's own centroid,
# its hand cut again beyond its wrist, the tracker's guess kept on the hand's track, and the
# hand resting where its track last had it at a thigh or a shank (whose depth band is its own:
# the search took the thigh or the shin).
_TAKEN = {'': Method.DEPTH_CENTROID, 'hand_beyond_search_wrist': Method.DEPTH_CENTROID,
          'tracker_hand_on_track': Method.DEPTH_REFINED,
          'hand_on_track_at_thigh': Method.KINEMATICS,
          'hand_on_track_at_shank': Method.KINEMATICS}
_TRACKED = int(TrackingState.TRACKED)


def inside_capsules(points: np.ndarray, capsules: np.ndarray) -> np.ndarray:
    """(n,) bool: the points (n, 3) inside a row of ``capsule_table`` (``in_capsules``)."""
    inside = np.zeros(points.shape[0], dtype=bool)
    for row in capsules:
        relative = points - row[0:3]
        fraction = np.clip(relative @ row[3:6] / row[6], 0.0, 1.0)
        offset = relative - fraction[:, None] * row[3:6]
        inside |= np.einsum('ij,ij->i', offset, offset) <= row[7]
    return inside


def clipped_share(points: np.ndarray, wrist: np.ndarray, axis: np.ndarray,
                  hand: np.ndarray, hand_depth_m: float, config: CorrectorConfig,
                  capsules: np.ndarray) -> float:
    """The share of the search's cylinder around ``hand`` inside ``capsules``.

    The cylinder is the search's: beyond the wrist's cut up to the hand's length along the
    forearm, within the grown hand's radius of the line through ``hand`` along it, within the
    grown hand's depth of ``hand_depth_m``. Returns the count inside over the count outside
    (at least one).
    """
    relative = points - wrist
    along = relative @ axis
    across = relative - np.outer(along, axis)
    centre = hand - wrist
    centre_across = centre - (centre @ axis) * axis
    gap = across - centre_across
    kept = ((along > config.wrist_cut_m) & (along <= config.hand_length_m)
            & (np.einsum('ij,ij->i', gap, gap) <= config.hand_refine_radius_m ** 2)
            & (np.abs(points[:, 2] - hand_depth_m) <= config.hand_depth_m))
    inside = inside_capsules(points[kept], capsules)
    return float(inside.sum()) / max(int((~inside).sum()), 1)


def on_top_of(hand: np.ndarray, up: np.ndarray, capsules: np.ndarray) -> bool:
    """Whether ``hand`` lies on top of the nearest capsule's axis, along ``up``."""
    nearest, offset = np.inf, np.zeros(3)
    for row in capsules:
        fraction = min(max(float((hand - row[0:3]) @ row[3:6]) / row[6], 0.0), 1.0)
        gap = hand - (row[0:3] + fraction * row[3:6])
        distance = float(np.sqrt(gap @ gap))
        if distance < nearest:
            nearest, offset = distance, gap
    return bool(np.isfinite(nearest) and float(offset @ up) >= ON_TOP_COS * nearest)


def depth_on_ray(points: np.ndarray, hand: np.ndarray) -> Optional[np.ndarray]:
    """``hand`` moved along its ray to the body's surface there (None: no surface near it)."""
    ray = hand / np.linalg.norm(hand)
    across = points - np.outer(points @ ray, ray)
    near = ((np.einsum('ij,ij->i', across, across) <= RAY_RADIUS_M ** 2)
            & (np.abs(points[:, 2] - hand[2]) <= RAY_BAND_M))
    if int(near.sum()) < MIN_RAY_PIXELS:
        return None
    depth = float(np.median(points[near, 2]))
    if abs(depth - hand[2]) > MAX_SHIFT_M:
        return None
    return ray * (depth / ray[2])


def hand_clipped_by_thigh(result: ArmResult, skeleton: BodySkeleton, hand_joint: int,
                          points: Callable[[], Optional[np.ndarray]], wrist: np.ndarray,
                          axis: Optional[np.ndarray],
                          search_depth_m: float, config: CorrectorConfig,
                          capsules: np.ndarray) -> ArmResult:
    """The arm's result, a lost search hand clipped by a thigh moved onto its ray's depth.

    Args:
        result: the arm's result so far.
        skeleton: the body's skeleton.
        hand_joint: the arm's hand joint.
        points: gives the body's points (n, 3) around the arm (None: none), asked only of a
            lost search hand.
        wrist: (3,) the wrist the search used.
        axis: (3,) the forearm's unit direction the search used (None: none).
        search_depth_m: the median depth of the search's hand pixels (a hand resting on its
            track takes its own).
        config: the search's settings (its cut, length, grown radius and depth).
        capsules: ``capsule_table`` of the thighs.

    Returns:
        ``result``, its hand on its ray (DEPTH_CENTROID, ``REASON``) where the tracker lost
        the hand, a hand of ``_TAKEN`` was taken, lies on top of a thigh (``ON_TOP_COS``), its
        cylinder loses ``CLIPPED_SHARE`` or more to a thigh and the ray meets the body near
        the hand.
    """
    hand = result.hand
    if hand.method == Method.KINEMATICS and _TAKEN.get(hand.reason) == hand.method:
        search_depth_m = float(hand.position[2])
    if (_TAKEN.get(hand.reason) != hand.method
            or skeleton.states[hand_joint] == _TRACKED or axis is None
            or capsules.shape[0] == 0 or not all_finite(hand.position)
            or not np.isfinite(search_depth_m) or not hand.position[2] > 0):
        return result
    if not on_top_of(hand.position, -kinematics.body_axes(skeleton.positions)[1], capsules):
        return result
    arm_points = points()
    if arm_points is None or clipped_share(arm_points, wrist, axis, hand.position,
                                           search_depth_m, config, capsules) < CLIPPED_SHARE:
        return result
    moved = depth_on_ray(arm_points, hand.position)
    if moved is None:
        return result
    return replace(result, hand=JointEstimate(moved, Method.DEPTH_CENTROID, REASON))
