"""A TRACKED hand against the depth: passed through, refined by a steady offset, or replaced.

A TRACKED hand is replaced only where the depth evidence is clearly better: where the
tracker's hand joint is shown, over TRACKED frames, to be another point than the visible
hand centre (``off_centre``), or where the depth centroid of a hand free of contact
disagrees with it beyond the tracker's learned steady offset (``fuse``). A hand touching
another surface (``hand_contact``) keeps a tracker not shown to be off the hand centre:
its segment may hold part of that surface.

The tracker's steady gap from the hand cut is measured in the arm's frame. Its part across
the arm tells the trackers apart: a visible-centre tracker's stays below about 1.4 cm on the
simulator (mostly its joint lying behind the visible surface; the cut of a hand resting on a
surface is off along the arm only), a palm or knuckle tracker's is 1.3-3.5 cm, and the
Kinect v1 SDK hand joint's, on real depth, 1.6-4.7 cm (median per subject-arm).
"""

import math
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.arm_state import (TRACKER_OFFSET_LIMIT_M, ArmState, arm_offset_frame,
                                        estimate, norm)
from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.hand_centroid import HandSegment
from kinhand_ros.core.hand_contact import contact_share
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.types import Intrinsics, JointEstimate, Method

# A tracker whose hand joint lies this far from the hand cut beyond its wrist (the steady
# part, over TRACKED frames), at least _CENTRE_ACROSS_M of it across the arm, or whose
# steady gap across the arm alone is _OFF_ACROSS_M, reports another point than the visible
# hand centre; it is taken for a visible-centre one again once the gap across the arm is
# below _RELEASE_ACROSS_M (a real tracker's gap dips for a few frames as a gesture changes),
# or, once the gap is settled over a full window of _ACROSS_SAMPLES cuts, below
# _SETTLED_RELEASE_ACROSS_M. In fast swings on real depth the Kinect v1 SDK's settled gap
# dipped to 0.6-0.7 cm across for 20-90 frames: released at 1 cm, its hand, passed through,
# was then wrong 9 times in 10 where the cut was right 4 in 5. A sim tracker set off-centre
# by the biased first cuts is released within its first window, at 0.6 cm.
_OFF_CENTRE_M = 0.025
_CENTRE_ACROSS_M = 0.01
_OFF_ACROSS_M = 0.018
_RELEASE_ACROSS_M = 0.01
_SETTLED_RELEASE_ACROSS_M = 0.004
# The gap across the arm alone sets it once it holds this many cuts (the first ones, while
# the forearm is learnt, are biased: on the walker the first 40 lie 1.8 cm off across).
_ACROSS_SAMPLES = 60
# A hand whose rim continues on another surface at its depth for this share touches it.
_TOUCHING_SHARE = 0.3
# While a tracker's steady gap is below this share of _OFF_CENTRE_M (and its part across the
# arm below this share of _OFF_ACROSS_M), its hand is cut only every _CUT_EVERY TRACKED
# frames (enough to follow the gap, at a quarter of the cost).
_NEAR_OFF_CENTRE = 0.5
_CUT_EVERY = 4
# The lateral reach of a TRACKED hand's cut around its wrist-to-hand line: an open hand's
# half span, as the paper's reference hand has it (the arm's 0.10 m, used to find a lost
# hand, also takes a thigh or torso beside a hanging hand: on real depth the cut was then
# right for 56-92% of TRACKED hands per subject-arm, against 95-98% at 0.08 m).
TRACKED_CUT_RADIUS_M = 0.08
# Along the forearm, the depth must disagree this many times the agreement tolerance.
_ALONG_FACTOR = 2.0
# A segment smaller than this share of the learned hand size shows only part of the hand.
_PARTIAL_HAND = 0.5
# Enum members as plain constants (a lookup on the class costs more than the arithmetic).
_PASSED_THROUGH = Method.PASSED_THROUGH
_DEPTH_REFINED = Method.DEPTH_REFINED
_DEPTH_CENTROID = Method.DEPTH_CENTROID


def fuse(state: ArmState, config: CorrectorConfig, tracked_hand: np.ndarray, found: np.ndarray,
         axis: np.ndarray, count: int, contact: Callable[[], float]) -> JointEstimate:
    """A TRACKED hand and the depth centroid: the tracker unless the depth disagrees.

    The difference is compared after removing its learned steady part (the tracker's
    joint sits inside the hand, the centroid on its visible surface), so a good tracker
    is passed through and only a noisy or drifting one is replaced. Where the hand would be
    moved but touches another surface (``contact()``, the share of its rim on it, measured
    only then), a tracker not shown to be off the hand centre is passed through.
    """
    difference = found - tracked_hand
    offset_learned = len(state.tracker_offsets) >= config.forearm_min_samples
    steady = state.tracker_offsets.medians() if offset_learned else None
    # Without a learned offset the residual is the difference (x - 0.0 is x, bit for bit).
    residual = difference if steady is None else difference - steady
    # A partly hidden hand moves the centroid along the hand, tracker noise moves it any
    # way: along the forearm, the depth must disagree more before it is believed.
    along = float(residual.dot(axis))
    tolerance = config.agree_tolerance_m
    agrees = (abs(along) <= _ALONG_FACTOR * tolerance
              and _within_across(residual, along, axis, tolerance))
    size = count * float(found[2]) ** 2
    learned = len(state.hand_sizes) >= config.forearm_min_samples
    partial = learned and size < _PARTIAL_HAND * state.hand_sizes.median()
    if agrees:
        state.hand_sizes.append(size)
    # A segment showing only part of the hand has its centroid off along the hand.
    agrees = agrees or partial
    # Far beyond the tracker's noise, the segment is wrong, unless the tracker is shown to
    # report another point than the hand centre.
    far = (not agrees and not state.hand_off_centre
           and norm(residual) > config.tracker_trust_m)
    moved = not far and (offset_learned or not agrees)
    if moved and not state.hand_off_centre and contact() >= _TOUCHING_SHARE:
        # Its segment may hold part of the surface it touches; nor does it teach the offset.
        return estimate(tracked_hand, _PASSED_THROUGH, 'hand_touching')
    if _within(difference, TRACKER_OFFSET_LIMIT_M):
        state.tracker_offsets.append(difference)
    if agrees and offset_learned:
        # Moved by the steady offset onto the visible surface the centroid measures.
        return estimate(tracked_hand + steady, _DEPTH_REFINED, 'tracker_offset')
    if agrees:
        return estimate(tracked_hand, _PASSED_THROUGH, 'agrees_with_depth')
    if far:
        return estimate(tracked_hand, _PASSED_THROUGH, 'depth_implausible')
    return estimate(found, _DEPTH_CENTROID, 'tracker_disagrees')


def _within(vector: np.ndarray, limit: float) -> bool:
    """``(np.abs(vector) <= limit).all()`` of a 3-vector, in Python floats."""
    x, y, z = vector.tolist()
    return abs(x) <= limit and abs(y) <= limit and abs(z) <= limit


def _within_across(residual: np.ndarray, along: float, axis: np.ndarray, limit: float) -> bool:
    """``_within(residual - along * axis, limit)``, in Python floats (numpy's elementwise
    products and differences, rounded alike)."""
    x, y, z = residual.tolist()
    axis_x, axis_y, axis_z = axis.tolist()
    return (abs(x - along * axis_x) <= limit and abs(y - along * axis_y) <= limit
            and abs(z - along * axis_z) <= limit)


def touches(segment: HandSegment, region: BodyRegion, intrinsics: Intrinsics, elbow: np.ndarray,
            wrist: np.ndarray) -> bool:
    """Whether the hand ``segment`` touches another surface at its depth (``contact_share``:
    at least _TOUCHING_SHARE of its rim off the forearm lies on it)."""
    return contact_share(segment, region, intrinsics, elbow, wrist) >= _TOUCHING_SHARE


def off_centre(state: ArmState, config: CorrectorConfig, tracked_hand: np.ndarray,
               axis: np.ndarray, cut: Optional[HandCut]) -> Optional[JointEstimate]:
    """The cut hand, where the tracker's hand joint is shown to be another point.

    Some trackers' hand joint is not the visible hand centre (the Kinect v1 SDK's sits
    near the wrist, others' at the palm or the knuckles): on TRACKED frames its distance
    from the hand cut beyond its own wrist stays large. Then the cut is the visible
    hand; otherwise (None) the tracker is fused with the depth as before.
    """
    if cut is None:
        return None
    gap = cut.position - tracked_hand
    # The steady part of the gap, in the arm's frame: the tracker's noise averages out.
    state.tracker_gaps.append(arm_offset_frame(axis) @ gap)
    _learn_off_centre(state, config)
    if not state.hand_off_centre or norm(gap) > config.max_correction_m:
        return None
    return estimate(cut.position, _DEPTH_CENTROID, 'tracker_off_hand_centre')


def _steady_gap(state: ArmState) -> tuple[float, float]:
    """The learned steady gap's length, and its length across the arm."""
    gap = state.tracker_gaps.medians()
    return norm(gap), math.hypot(float(gap[1]), float(gap[2]))


def _learn_off_centre(state: ArmState, config: CorrectorConfig) -> None:
    """Set or release ``state.hand_off_centre`` from the tracker's steady gap."""
    if len(state.tracker_gaps) < config.forearm_min_samples:
        return
    length, across = _steady_gap(state)
    if state.hand_off_centre:
        settled = len(state.tracker_gaps) >= _ACROSS_SAMPLES
        state.hand_off_centre = across >= (_SETTLED_RELEASE_ACROSS_M if settled
                                           else _RELEASE_ACROSS_M)
    else:
        state.hand_off_centre = ((length >= _OFF_CENTRE_M and across >= _CENTRE_ACROSS_M)
                                 or (across >= _OFF_ACROSS_M
                                     and len(state.tracker_gaps) >= _ACROSS_SAMPLES))


def wants_cut(state: ArmState, config: CorrectorConfig) -> bool:
    """Whether this TRACKED frame's hand should be cut for ``off_centre``.

    Every frame while the tracker's steady gap is being learnt or is near the threshold
    (the cut may be the output); every few frames once it is clearly a visible-centre one.
    """
    state.tracked_frames += 1
    if len(state.tracker_gaps) < config.forearm_min_samples:
        return True
    length, across = _steady_gap(state)
    if length >= _NEAR_OFF_CENTRE * _OFF_CENTRE_M or across >= _NEAR_OFF_CENTRE * _OFF_ACROSS_M:
        return True
    return state.tracked_frames % _CUT_EVERY == 0
