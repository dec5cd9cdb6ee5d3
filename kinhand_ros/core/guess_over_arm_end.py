"""The tracker's INFERRED guess over the arm's end on a thigh, where the depth bears it out.

Where the tracker lost a hand, the arm followed from its TRACKED elbow through the depth
(``arm_following``) ends where the arm's points end, and the hand is cut there. A hand
resting on a thigh or a knee has the leg's surface right below and in front of it, and the
cut at the arm's end takes part of it: the hand lands low and toward the camera, 2.5-4 cm
off (the matrix's desk_face/sitting, hands resting at the knee: the arm's end within 0.4-4.4
cm of the thigh's capsule), while a tracker's INFERRED guess of a hand held still often stays
on it. Where the end lies within a hand's thickness of a thigh's capsule (THIGH_GAP_M) and
the guess is borne out by the depth as the paper's search's guesses are (within _AGREE_M of
the end on every axis; the body's own surface just in front of it, within reach of the
corrected wrist, ``inferred_hand.guess_on_hand``; the tracker's own wrist on the arm), the
guess is the hand and the tracker's wrist the wrist: the end's bias is the surface it rests
on, which a mean of the two would keep half of. desk_face/sitting: INFERRED hands 202 ->
207 of 210 (raw 207; the mean of the two: 205). Real depth (subjects 1-4): no sample changes
(without the thigh's condition s3 and s4 right lose an INFERRED hand each); no other matrix
cell or sim scene changes.
"""

import math
from dataclasses import replace
from typing import Callable

import numpy as np

from kinhand_ros.core.arm_state import estimate
from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.inferred_hand import guess_on_hand
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.misplaced_search import BEHIND_REASON
from kinhand_ros.core.types import ArmResult, BodySkeleton, Intrinsics, Method
from kinhand_ros.core.vector3 import all_finite, largest_difference, segment_gap

# The reasons of a hand cut at the followed arm's end.
ARM_END_REASONS = frozenset(('arm_end', 'arm_end_in_front', BEHIND_REASON))
# The reason of a hand taken so.
REASON = 'tracker_hand_over_arm_end'
# An end this near a thigh's capsule at most lies on the thigh (a hand's thickness).
THIGH_GAP_M = 0.05
# The guess and the end agree within this on every axis (``inferred_hand``'s _AGREE_M).
_AGREE_M = 0.04
# The surface may lie this far in front of the guess at most: a hand's thickness (5 cm; the
# paper's search's guesses take 4). At a knee the window shows the knee rising in front of the
# hand: desk_face/sitting 206 of 210 INFERRED hands at 0.04 m, 207 at 0.05 m.
_IN_FRONT_M = 0.05
_TRACKED = int(TrackingState.TRACKED)


def guess_over_arm_end(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
                       usable: np.ndarray, region: BodyRegion, intrinsics: Intrinsics,
                       wrist_fits_arm: Callable[[], bool], thighs: np.ndarray) -> ArmResult:
    """``result`` with an arm end's hand on a thigh replaced by the guess the depth bears out.

    Only a hand cut at the followed arm's end (ARM_END_REASONS) of an arm whose hand and
    wrist the tracker did not track, both usable, is replaced.

    Args:
        result: the arm's result so far (its wrist final: the guess must lie within reach
            of it; step 3's wrist may be another pose's).
        skeleton: the body as the tracker reported it.
        chain: the arm's joints.
        usable: (25,) which joints are usable (finite, in front of the camera).
        region: the body's region.
        intrinsics: the intrinsics of the grid ``region`` lies on.
        wrist_fits_arm: whether the tracker's own wrist lies on the arm at the forearm
            length (called last).
        thighs: the thighs' ``capsules.capsule_table``.

    Returns:
        ``result``, or a copy whose hand is the guess (DEPTH_REFINED, REASON) and whose
        wrist is the tracker's (TRACKER_FALLBACK, ``tracker_wrist_on_arm``).
    """
    states, positions = skeleton.states, skeleton.positions
    if (result.hand.reason not in ARM_END_REASONS or states[chain.hand] == _TRACKED
            or states[chain.wrist] == _TRACKED or not usable[chain.hand]
            or not usable[chain.wrist]):
        return result
    guess, end, wrist = positions[chain.hand], result.hand.position, result.wrist.position
    if not (all_finite(guess) and all_finite(end) and all_finite(wrist)):
        return result
    if not (thigh_gap(end, thighs) <= THIGH_GAP_M and largest_difference(end, guess) <= _AGREE_M
            and guess_on_hand(region, intrinsics, guess, wrist, _IN_FRONT_M)
            and wrist_fits_arm()):
        return result
    return replace(result, hand=estimate(guess.copy(), Method.DEPTH_REFINED, REASON),
                   wrist=estimate(positions[chain.wrist].copy(), Method.TRACKER_FALLBACK,
                                  'tracker_wrist_on_arm'))


def thigh_gap(point: np.ndarray, thighs: np.ndarray) -> float:
    """How far ``point`` lies outside the nearest thigh's capsule, metres (inf: no thigh).

    Args:
        point: (3,) camera frame, metres.
        thighs: ``capsules.capsule_table`` rows (start, segment, its squared length, the
            squared radius).
    """
    gap = math.inf
    for row in np.asarray(thighs, np.float64):
        distance = segment_gap(point, row[0:3], row[3:6], float(row[6]))[0]
        gap = min(gap, distance - math.sqrt(float(row[7])))
    return gap
