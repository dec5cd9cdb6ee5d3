"""A TRACKED hand against the depth: passed through, refined by a steady offset, or replaced.

A TRACKED hand is replaced only where the depth evidence is clearly better: where the
depth centroid disagrees with it beyond the tracker's learned steady offset (``fuse``), or
where the tracker's hand joint is shown, over TRACKED frames, to be another point than the
visible hand centre (``off_centre``).
"""

from typing import Optional

import numpy as np

from kinhand_ros.core.arm_state import (TRACKER_OFFSET_LIMIT_M, ArmState, arm_offset_frame,
                                        estimate, norm)
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.types import JointEstimate, Method

# A tracker whose hand joint lies this far from the hand cut beyond its wrist (the steady
# part, over TRACKED frames) reports another point than the visible hand centre.
_OFF_CENTRE_M = 0.025
# While a tracker's steady gap is below this share of _OFF_CENTRE_M, its hand is cut only
# every _CUT_EVERY TRACKED frames (enough to follow the gap, at a quarter of the cost).
_NEAR_OFF_CENTRE = 0.5
_CUT_EVERY = 4
# Along the forearm, the depth must disagree this many times the agreement tolerance.
_ALONG_FACTOR = 2.0
# A segment smaller than this share of the learned hand size shows only part of the hand.
_PARTIAL_HAND = 0.5


def fuse(state: ArmState, config: CorrectorConfig, tracked_hand: np.ndarray, found: np.ndarray,
         axis: np.ndarray, count: int) -> JointEstimate:
    """A TRACKED hand and the depth centroid: the tracker unless the depth disagrees.

    The difference is compared after removing its learned steady part (the tracker's
    joint sits inside the hand, the centroid on its visible surface), so a good tracker
    is passed through and only a noisy or drifting one is replaced.
    """
    difference = found - tracked_hand
    steady = np.zeros(3)
    if len(state.tracker_offsets) >= config.forearm_min_samples:
        steady = state.tracker_offsets.medians()
    residual = difference - steady
    # A partly hidden hand moves the centroid along the hand, tracker noise moves it any
    # way: along the forearm, the depth must disagree more before it is believed.
    along = float(residual @ axis)
    across = residual - along * axis
    tolerance = config.agree_tolerance_m
    agrees = bool(abs(along) <= _ALONG_FACTOR * tolerance
                  and (np.abs(across) <= tolerance).all())
    if (np.abs(difference) <= TRACKER_OFFSET_LIMIT_M).all():
        state.tracker_offsets.append(difference)
    size = count * float(found[2]) ** 2
    learned = len(state.hand_sizes) >= config.forearm_min_samples
    partial = learned and size < _PARTIAL_HAND * state.hand_sizes.median()
    if agrees:
        state.hand_sizes.append(size)
    # A segment showing only part of the hand has its centroid off along the hand.
    agrees = agrees or partial
    if agrees and len(state.tracker_offsets) >= config.forearm_min_samples:
        # Moved by the steady offset onto the visible surface the centroid measures.
        return estimate(tracked_hand + steady, Method.DEPTH_REFINED, 'tracker_offset')
    if agrees:
        return estimate(tracked_hand, Method.PASSED_THROUGH, 'agrees_with_depth')
    if norm(difference - steady) > config.tracker_trust_m:
        # Far beyond the tracker's noise: the segment, not the TRACKED hand, is wrong.
        return estimate(tracked_hand, Method.PASSED_THROUGH, 'depth_implausible')
    return estimate(found, Method.DEPTH_CENTROID, 'tracker_disagrees')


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
    if (len(state.tracker_gaps) < config.forearm_min_samples
            or norm(state.tracker_gaps.medians()) < _OFF_CENTRE_M
            or norm(gap) > config.max_correction_m):
        return None
    return estimate(cut.position, Method.DEPTH_CENTROID, 'tracker_off_hand_centre')


def wants_cut(state: ArmState, config: CorrectorConfig) -> bool:
    """Whether this TRACKED frame's hand should be cut for ``off_centre``.

    Every frame while the tracker's steady gap is being learnt or is near the threshold
    (the cut may be the output); every few frames once it is clearly a visible-centre one.
    """
    state.tracked_frames += 1
    if len(state.tracker_gaps) < config.forearm_min_samples:
        return True
    if norm(state.tracker_gaps.medians()) >= _NEAR_OFF_CENTRE * _OFF_CENTRE_M:
        return True
    return state.tracked_frames % _CUT_EVERY == 0
