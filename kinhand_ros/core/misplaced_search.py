"""Two searched hands that are not the arm's: a search placed by another pose, one behind the arm.

The paper's hand search beyond the wrist is placed by the wrist step 3 gives it: for a
hidden wrist, the swing table's (or a kinematic) wrist, learnt on other poses. Where that
wrist lies far from the tracker's own INFERRED wrist, and the tracker's wrist lies on the
arm at the forearm length (the depth bears it out), the search looked around another
pose's wrist and may have taken another body part: a hand raised to the face after the
table learnt it resting on the lap (the matrix's desk_face: the table's wrist 15-27 cm off,
the tracker's 1-2 cm; the search took the head or the torso, 3-39 cm off). The tracker's
INFERRED hand is then kept where the depth bears it out as a hand: the body's surface lies
just in front of it, within reach of the tracker's wrist (``inferred_hand.guess_on_hand``;
``guess_over_misplaced_search``). Most such searches still find the hand: replacing each by
the followed arm's end instead costs desk_wave/standing 121 -> 100 of 121 INFERRED hands.

A hand's centre lies 7-12 cm beyond its wrist. A searched hand more than _BEHIND_M farther
from the camera than its wrist would point straight away from it, hidden behind its own
forearm: its segment lies on what is behind the arm (the torso behind a forearm folded across
the chest, taken from a guess drifted onto it: in the matrix's desk_cross every searched hand
6 cm or more behind its wrist is wrong). The arm is then followed from its TRACKED elbow
through the depth (``arm_following``), and its end is the hand (``end_over_search_behind``).
"""

from typing import Any, Callable, Optional

import numpy as np

from kinhand_ros.core.arm_state import estimate, norm
from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.inferred_hand import guess_on_hand
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, Intrinsics, Method

# The search's wrist lies this far from the tracker's INFERRED wrist at least: it is another
# pose's. A tracker's INFERRED wrist drifts up to about 11 cm from a right swing-table wrist
# on the simulator's walkers (at 0.10 m out_of_plane and crossing each lose an INFERRED hand
# to a drifted guess); the matrix's desk_face right hand's tables lie 15-24 cm off (7 more
# INFERRED hands right, no other cell changes); real depth, subjects 1-4: 3 hands move (20-21
# cm), none changes side of the 2 cm criterion.
MISPLACED_M = 0.14
# The reason of a hand kept so.
REASON = 'tracker_hand_search_misplaced'
# How much deeper than its wrist a searched hand lies at least to be behind the arm. Real
# depth, subjects 1-4, INFERRED hands right against none: 0.06 m +3 -1 (s2 left), 0.08 m +3,
# 0.10 m +5 (s1 left +3, s4 left +2; no subject-arm cell worse), 0.12 m +1, 0.15 m 0 (a few
# hands, through the hand's track as well); the matrix: desk_cross +3 INFERRED hands at
# 0.06-0.10 m (+1 at 0.12 m), no other cell changes; the sim scenes: no such hand.
_BEHIND_M = 0.1
# How much deeper than the arm's end in front of a sitting body's chest a searched hand lies
# at least to be behind the arm (the chest behind forearms crossed in front of it).
_BEHIND_END_M = 0.06
# A searched hand this near the chest's front, or behind it, lies on the chest.
_CHEST_SURFACE_M = 0.06
# The reason of a hand taken so.
BEHIND_REASON = 'arm_end_behind_search'
# A searched hand this far from the arm's end in front of a sitting body's chest, and farther
# than it from the hand's track, took another part (the matrix's desk_face: a hand coming
# down from the chin, the search placed by a table wrist 8 cm off took the forearm's middle
# or the lap, 11-13 cm off; the end 1 cm off). Its reason:
_OFF_END_M = 0.05
ON_TRACK_REASON = 'arm_end_on_track'
_TRACKED = int(TrackingState.TRACKED)


def guess_over_misplaced_search(result: ArmResult, search_wrist: np.ndarray,
                                skeleton: BodySkeleton, chain: ArmChain, usable: np.ndarray,
                                region: BodyRegion, intrinsics: Intrinsics,
                                wrist_fits_arm: Callable[[], bool]) -> ArmResult:
    """``result`` with its hand replaced by the tracker's guess where the search was misplaced.

    Only a hand the paper's search found for an arm whose hand and wrist the tracker did not
    track (a DEPTH_CENTROID hand without a reason) is replaced; the wrist is left as it is.

    Args:
        result: the arm's result so far.
        search_wrist: (3,) the wrist the paper's hand search was placed by.
        skeleton: the body as the tracker reported it.
        chain: the arm's joints.
        usable: (25,) which joints are usable (finite, in front of the camera).
        region: the body's region.
        intrinsics: the intrinsics of the grid ``region`` lies on.
        wrist_fits_arm: whether the tracker's own wrist lies on the arm at the forearm length
            (called last: it gathers the arm's points).

    Returns:
        ``result``, or a copy whose hand is the tracker's (DEPTH_REFINED, reason REASON).
    """
    hand = result.hand
    states, positions = skeleton.states, skeleton.positions
    if (hand.method != Method.DEPTH_CENTROID or hand.reason
            or states[chain.hand] == _TRACKED or states[chain.wrist] == _TRACKED
            or not usable[chain.hand] or not usable[chain.wrist]):
        return result
    guess, guess_wrist = positions[chain.hand], positions[chain.wrist]
    if not norm(np.asarray(search_wrist, np.float64) - guess_wrist) > MISPLACED_M:
        return result
    if not guess_on_hand(region, intrinsics, guess, guess_wrist) or not wrist_fits_arm():
        return result
    return ArmResult(result.side, result.wrist, estimate(guess.copy(), Method.DEPTH_REFINED,
                                                        REASON),
                     result.swing_table_size, result.hand_pixel_count)


def end_over_search_behind(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
                           lost_end: Optional[Callable[[], Optional[Any]]],
                           chest_front_m: Optional[float] = None,
                           predicted: Optional[np.ndarray] = None) -> ArmResult:
    """``result`` with its hand replaced by the followed arm's end where the search's hand
    lies behind the arm.

    Only a hand the paper's search found (a DEPTH_CENTROID hand without a reason) for a hand
    the tracker did not track is replaced, and only where the arm can be followed.

    Args:
        result: the arm's result so far (its wrist the corrected one).
        skeleton: the body as the tracker reported it.
        chain: the arm's joints.
        lost_end: follows the arm from its elbow (``ArmCorrector._depth_hand``): returns the
            arm's end, whose ``cut`` is the hand cut there, or None; None where the arm is
            not followed (a TRACKED hand, or the end already used).
        chest_front_m: where the arm is followed in front of a sitting body's chest
            (``ArmSplit.front_m``), or None: a searched hand on the chest (within
            _CHEST_SURFACE_M of its front, or behind it) more than _BEHIND_END_M behind the
            arm's end found in front of the chest is then behind the arm as well, and one
            ``off_track`` of that end gives way to it too (ON_TRACK_REASON).
        predicted: (3,) the hand track's prediction, taken before this frame, or None.

    Returns:
        ``result``, or a copy whose hand is the arm end's cut (DEPTH_CENTROID, BEHIND_REASON
        or ON_TRACK_REASON).
    """
    hand = result.hand
    if (lost_end is None or hand.method != Method.DEPTH_CENTROID or hand.reason
            or skeleton.states[chain.hand] == _TRACKED):
        return result
    behind_wrist = float(hand.position[2] - result.wrist.position[2]) > _BEHIND_M
    on_chest = chest_front_m is not None and float(hand.position[2]) > (
        chest_front_m - _CHEST_SURFACE_M)
    if not (behind_wrist or chest_front_m is not None):
        return result
    end = lost_end()
    if end is None:
        return result
    reason = BEHIND_REASON
    if not behind_wrist:
        if not end.end.in_front:
            return result
        if not (on_chest and float(hand.position[2] - end.cut.position[2]) > _BEHIND_END_M):
            if not off_track(hand.position, end.cut.position, predicted):
                return result
            reason = ON_TRACK_REASON
    return ArmResult(result.side, result.wrist,
                     estimate(end.cut.position, Method.DEPTH_CENTROID, reason),
                     result.swing_table_size, end.cut.count)


def off_track(hand: np.ndarray, end: np.ndarray, predicted: Optional[np.ndarray]) -> bool:
    """Whether a searched ``hand`` lies more than _OFF_END_M from the arm's ``end`` and
    farther than it from the hand track's prediction (False without one)."""
    if predicted is None or not norm(hand - end) > _OFF_END_M:
        return False
    return norm(end - predicted) < norm(hand - predicted)
