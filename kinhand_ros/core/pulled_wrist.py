"""A drifting INFERRED wrist taken back from the body onto the forearm's sphere.

A Kinect reports a wrist it cannot see as INFERRED and pulls it toward the body: the guess
lies between the true wrist and a point of the body (the anchor), by a share that grows
over the episode. The true wrist then lies on the ray from the anchor through the guess,
beyond the guess, and at the learned forearm length from the TRACKED elbow; that point is
the wrist taken back. Which point of the body pulls is not known, so two anchors are tried:
the same side's hip and the nearest point of the lower spine (SPINE_BASE to SPINE_MID).

Each candidate, and the estimate it would replace, is checked against the depth: the
elbow-to-wrist segment of a right wrist lies on the body's surface or behind it (hidden),
never over the background or floating in front of the body (``segment_off_share``). The
candidate with the smallest share off the body is kept; the hip's is preferred on a tie,
then the spine's, then the estimate as it was.

A frozen guess (``inferred_wrist.WristMemory``) was not pulled, and is left to
``inferred_wrist.unfreeze``.
"""

import math
from dataclasses import replace
from typing import Callable, Optional

import numba
import numpy as np

from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.joints import ArmChain, Joint, Side, TrackingState
from kinhand_ros.core.kinematics import ForearmLengthEstimator
from kinhand_ros.core.types import ArmResult, BodySkeleton, Intrinsics, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, norm

UNPULLED = 'tracker_wrist_unpulled'
# Shares of the elbow-to-wrist segment sampled (the part near the elbow is the upper arm's
# and the elbow's own surface, whatever the forearm's direction).
_SEGMENT_SHARES = np.linspace(0.3, 1.0, 10)
# A sample lies on the surface within this depth of a pixel of its 3x3 window.
_SURFACE_M = 0.05
# Handicap of each later candidate (hip, spine, the estimate as it was), in off shares.
_ORDER_HANDICAP = 0.05
# A point on the ray this share of the guess's distance from the anchor is still beyond it.
_BEFORE_GUESS = 0.95
# Handicap per metre from the predicted wrist (the last one put out, moved with the elbow):
# 5 cm weigh as much as a tenth of the segment off the body. On the simulator's walk at
# 3.5-4 m, where the depth cannot tell the hip's ray from the spine's, the hip's took some
# wrists 7-11 cm off without it.
_JUMP_HANDICAP_PER_M = 2.0
# The take-back is at most this many times the guess's distance from the anchor (a pull of
# at most two thirds of the way); longer ones come from rays nearly tangent to the sphere.
# At 1 (half the way) a guess pulled further lost its take-back to the forearm length along
# its own direction, ~20 cm off: real depth, loose INFERRED model, seed 13 INFERRED wrist
# 55.6 -> 50.6 mm (4: 50.6 mm, some cells 0.1-0.2 mm worse than at 2).
_MAX_TAKE_BACK = 2.0
# The guess must lie this much nearer the elbow than the forearm is long.
_MIN_INSIDE_M = 0.01
# The tracker's INFERRED hand guess must be this far from the corrected hand, farther for a
# guess already on the arm's points: the simulator's trackers that stay close (at a desk,
# walking) have their hands within 1-2 cm, and a 3 cm gap moved good guesses on the arm in
# walk/close; on real depth the drifted guesses on the arm have their hands 4-5 cm off.
_HAND_GAP_M = 0.02
_ON_ARM_HAND_GAP_M = 0.04
_ON_ARM = 'tracker_wrist_on_arm'
# An agreed hand (``inferred_hand.borne_out_guess``) is the mean of the tracker's guess and
# the depth's hand: the guess lies half its gap to the depth's hand from it, so the gap is
# doubled. Real depth (subjects 1-4): INFERRED hands 671 -> 676 of 1244, INFERRED wrist
# 52.2 -> 51.9 mm (drifting guesses on the arm whose hands agreed, now taken back).
_AGREED = 'tracker_hand_agrees'
# A hand kept on its track (``tracker_hand_on_track``) is the tracker's own guess, kept
# where the depth's hand jumped off the track: it bears nothing out. Real depth (subjects
# 1-4): INFERRED hands 676 -> 689 of 1244, INFERRED wrist 51.9 -> 51.2 mm.
_ON_TRACK = 'tracker_hand_on_track'
# Corrected hands not found in the depth.
_NO_DEPTH_HAND = frozenset((Method.TRACKER_FALLBACK, Method.KINEMATICS))
# The swing table's own wrists (``swing_wrist.choose_wrist``), proven on TRACKED frames.
_TABLE_REASONS = frozenset(('', 'other_swing_half'))
_HIPS = {Side.LEFT: Joint.HIP_LEFT, Side.RIGHT: Joint.HIP_RIGHT}
_TRACKED = int(TrackingState.TRACKED)
# Enum members as plain constants (a lookup on the class costs more than the arithmetic).
_KINEMATICS = Method.KINEMATICS


def beyond_on_sphere(anchor: np.ndarray, guess: np.ndarray, centre: np.ndarray,
                     radius: float) -> Optional[np.ndarray]:
    """The point at ``radius`` from ``centre`` on the ray from ``anchor`` through ``guess``,
    nearest to the guess and beyond it (or just before it: a guess a little outside the
    sphere).

    Returns:
        (3,) the point, or None where the ray misses the sphere beyond the guess or the
        guess is on the anchor.
    """
    offset = np.asarray(guess, dtype=np.float64) - anchor
    reach = norm(offset)
    if not math.isfinite(reach) or reach < 1e-6 or not radius > 0.0:
        return None
    direction = offset / reach
    from_centre = anchor - centre
    half_b = float(from_centre.dot(direction))
    discriminant = half_b * half_b - (float(from_centre.dot(from_centre)) - radius * radius)
    if discriminant < 0.0:
        return None
    root = math.sqrt(discriminant)
    beyond = [t for t in (-half_b - root, -half_b + root) if t >= _BEFORE_GUESS * reach]
    return anchor + min(beyond) * direction if beyond else None


def segment_off_share(region: BodyRegion, intrinsics: Intrinsics, elbow: np.ndarray,
                      wrist: np.ndarray) -> float:
    """The share of the elbow-to-``wrist`` segment that lies off the body.

    A sample is off where no pixel of its 3x3 window is the body's, where it falls outside
    the region, or where the body's surface there is behind it by more than 5 cm (a forearm
    floating in front of the body); it is on where a pixel is within 5 cm of its depth, or
    where the body is in front of it (hidden: the window's lower median more than 5 cm
    nearer).

    Returns:
        The share in [0, 1]; 1 where the segment is not in front of the camera.
    """
    elbow = np.asarray(elbow, dtype=np.float64)
    wrist = np.asarray(wrist, dtype=np.float64)
    if elbow.shape != (3,) or wrist.shape != (3,):
        return 1.0
    return _off_share(region.raw_depth, region.roi.top, region.roi.left, intrinsics.fx,
                      intrinsics.fy, intrinsics.cx, intrinsics.cy, elbow, wrist,
                      _SEGMENT_SHARES, _SURFACE_M)


@numba.njit(cache=True, nogil=True)
def _off_share(depth: np.ndarray, top: int, left: int, fx: float, fy: float, cx: float,
               cy: float, elbow: np.ndarray, wrist: np.ndarray, shares: np.ndarray,
               surface_m: float) -> float:
    """``segment_off_share`` on the region's raw depth (metres, 0 off the body)."""
    height, width = depth.shape
    window = np.empty(9)
    off = 0
    for index in range(shares.size):
        share = shares[index]
        x = elbow[0] + share * (wrist[0] - elbow[0])
        y = elbow[1] + share * (wrist[1] - elbow[1])
        z = elbow[2] + share * (wrist[2] - elbow[2])
        if not (np.isfinite(x) and np.isfinite(y) and np.isfinite(z)) or z <= 0.0:
            return 1.0
        row = int(np.rint(fy * y / z + cy)) - top
        column = int(np.rint(fx * x / z + cx)) - left
        if not (0 <= row < height and 0 <= column < width):
            off += 1
            continue
        count = 0
        on_surface = False
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                value = depth[min(max(row + dr, 0), height - 1),
                              min(max(column + dc, 0), width - 1)]
                if value > 0.0:
                    window[count] = value
                    count += 1
                    if abs(value - z) <= surface_m:
                        on_surface = True
        if on_surface:
            continue
        if count == 0:
            off += 1
            continue
        lower_median = np.sort(window[:count])[(count - 1) // 2]
        if not lower_median < z - surface_m:
            off += 1
    return off / shares.size


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel of this module."""
    depth = np.zeros((2, 2), np.float32)
    _off_share(depth, 0, 0, 1.0, 1.0, 0.0, 0.0, np.array([0.0, 0.0, 1.0]),
               np.array([0.1, 0.0, 1.0]), _SEGMENT_SHARES, _SURFACE_M)


def anchors(skeleton: BodySkeleton, chain: ArmChain, usable: np.ndarray) -> list[np.ndarray]:
    """The body points a drifting guess may be pulled toward: the same side's hip, and the
    nearest point of the lower spine (each only where its joints are usable)."""
    positions, found = skeleton.positions, []
    hip = _HIPS[chain.side]
    if usable[hip]:
        found.append(positions[hip])
    if usable[Joint.SPINE_BASE] and usable[Joint.SPINE_MID]:
        base, mid = positions[Joint.SPINE_BASE], positions[Joint.SPINE_MID]
        axis = mid - base
        # np.clip's answer (NaN and -0.0 included) in Python floats.
        share = min(max(float((positions[chain.wrist] - base).dot(axis))
                        / max(float(axis.dot(axis)), 1e-12), 0.0), 1.0)
        found.append(base + share * axis)
    return found


def unpull(wrist: JointEstimate, skeleton: BodySkeleton, chain: ArmChain,
           usable: np.ndarray, forearm: ForearmLengthEstimator, hand: JointEstimate,
           region: BodyRegion, intrinsics: Intrinsics,
           predicted: Optional[np.ndarray] = None) -> JointEstimate:
    """The wrist estimate of an arm whose tracker's INFERRED guess moves (is not frozen):
    the guess taken back from the body where the depth bears it out (module docstring).

    Args:
        wrist: the arm's wrist estimate so far.
        skeleton, chain, usable: the body, the arm, the usable joints.
        forearm: the arm's learned forearm length.
        hand: the arm's corrected hand.
        region, intrinsics: the body's depth and the intrinsics of its grid.
        predicted: (3,) the last wrist put out carried with the elbow, or None: a wrist does
            not jump, so each candidate (and the estimate) is handicapped by its distance.

    Returns:
        The taken-back wrist (``KINEMATICS``, reason ``UNPULLED``), or ``wrist`` unchanged
        where nothing shows a pull (``_shows_pull``), or no candidate lies as well on the
        body as the estimate does.
    """
    if not _shows_pull(wrist, skeleton, chain, usable, forearm, hand):
        return wrist
    length = forearm.length()
    elbow, guess = skeleton.positions[chain.elbow], skeleton.positions[chain.wrist]
    best, best_score = None, np.inf
    for rank, anchor in enumerate(anchors(skeleton, chain, usable)):
        candidate = beyond_on_sphere(anchor, guess, elbow, length)
        if candidate is None or (norm(candidate - guess)
                                 > _MAX_TAKE_BACK * norm(guess - anchor)):
            continue
        score = (segment_off_share(region, intrinsics, elbow, candidate)
                 + rank * _ORDER_HANDICAP + _jump(candidate, predicted))
        if score < best_score:
            best, best_score = candidate, score
    if best is None:
        return wrist
    kept = (segment_off_share(region, intrinsics, elbow, wrist.position)
            + 2 * _ORDER_HANDICAP + _jump(wrist.position, predicted))
    if kept < best_score:
        return wrist
    return JointEstimate(best, _KINEMATICS, UNPULLED)


def _jump(wrist: np.ndarray, predicted: Optional[np.ndarray]) -> float:
    """The handicap of a wrist ``wrist`` away from the predicted one (0 without one)."""
    if predicted is None:
        return 0.0
    return _JUMP_HANDICAP_PER_M * norm(wrist - predicted)


def _shows_pull(wrist: JointEstimate, skeleton: BodySkeleton, chain: ArmChain,
                usable: np.ndarray, forearm: ForearmLengthEstimator,
                hand: JointEstimate) -> bool:
    """Whether the tracker's INFERRED wrist is shown to be pulled toward the body.

    The wrist must be INFERRED from a TRACKED elbow, the forearm length learned, the estimate
    not the swing table's (proven on TRACKED frames) and finite; the guess at least 1 cm
    nearer the elbow than the forearm is long; and the tracker's hand guess away from the
    corrected hand (a hand guess the depth bears out was not pulled): by 2 cm, or by 4 cm
    where the guess lies on the arm's own points (``tracker_wrist_on_arm``); from the
    depth's own hand where the corrected hand is the mean of the two
    (``tracker_hand_agrees``). A corrected hand that is the tracker's own guess (passed on,
    or kept on the hand's track) or the kinematic hand bears nothing out, and is not asked
    to.
    """
    states, positions = skeleton.states, skeleton.positions
    if (states[chain.wrist] == _TRACKED or states[chain.elbow] != _TRACKED
            or not usable[chain.elbow] or not usable[chain.wrist] or not usable[chain.hand]
            or forearm.trusted_length() is None
            or (wrist.method == _KINEMATICS and wrist.reason in _TABLE_REASONS)
            or not all_finite(wrist.position)
            or not all_finite(hand.position)):
        return False
    inside = forearm.length() - norm(positions[chain.wrist] - positions[chain.elbow])
    if inside < _MIN_INSIDE_M:
        return False
    if hand.method in _NO_DEPTH_HAND or hand.reason == _ON_TRACK:
        return True
    gap = norm(positions[chain.hand] - hand.position)
    if hand.reason == _AGREED:
        gap *= 2.0
    return gap > (_ON_ARM_HAND_GAP_M if wrist.reason == _ON_ARM else _HAND_GAP_M)


def pull_unshown(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
                 wrist_fits_arm: Callable[[], bool]) -> ArmResult:
    """``result`` with a wrist taken back for a hand since replaced put back on the tracker's.

    A wrist is taken back where the tracker's hand guess lies away from the corrected hand
    (``_shows_pull``). Where a later step replaced that hand (the followed arm's end over a
    search hand behind the arm, ``misplaced_search``) and the guess lies near the new one
    (within _ON_ARM_HAND_GAP_M), nothing shows a pull any more: the tracker's own wrist is
    the wrist where it lies on the arm. The matrix's desk_face/sitting: 3 such wrists, 17-23
    mm -> 3-8 mm off.

    Args:
        result: the arm's result, its hand replaced by such a step.
        skeleton: the body as the tracker reported it.
        chain: the arm's joints.
        wrist_fits_arm: whether the tracker's own wrist lies on the arm at the forearm
            length (called last).
    """
    guess = skeleton.positions[chain.hand]
    if (result.wrist.reason != UNPULLED or not all_finite(guess)
            or not norm(guess - result.hand.position) <= _ON_ARM_HAND_GAP_M
            or not wrist_fits_arm()):
        return result
    return replace(result, wrist=JointEstimate(skeleton.positions[chain.wrist].copy(),
                                               Method.TRACKER_FALLBACK, _ON_ARM))
