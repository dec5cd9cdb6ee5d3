"""A lost hand the paper's search found past the hand's centre, on the body beside it.

The paper's search keeps the pixels of a narrow cylinder along the forearm and moves it,
by a mean shift, to where they are densest. Beside a hand hanging along the body that is the
thigh's rim below and inside the hand (the thigh's capsule leaves out only its core): the
cylinder slides down the forearm's line and in toward the body, and its centroid lies 2-5 cm
beyond the hand's centre. The paper's own hand, the mean of every arm point beyond the wrist
in its 20 cm box (``cut_at``, 8 cm wide, in the hand's depth band), is not pulled so far.
Where the forearm hangs within ``MAX_HANG_DEG`` (35 degrees) of the body's axis, the search's
hand lies within ``MAX_THIGH_M`` (15 cm) of its own side's thigh (hip to knee), more than
``MIN_SLID_M`` (2 cm) farther beyond the corrected wrist along the forearm than that cut, and
nearer the body's axis (the spine base) across the forearm, the cut is the hand. Every
bound is in metres or degrees: the same at any camera and distance.

Real depth, subjects 1-4 (INFERRED search hands with reason '' against the cut at the
corrected wrist, one run): farther along and inward alone, 32 hands, 15 turn right and none
wrong (along alone 41: +16 -2; at 1 cm 66: +20 -3); all the right ones hang beside their
thigh (9.5-13 cm from it, forearm 5-30 degrees off the spine). Without the thigh and the
hang the matrix's desk cells lose 1-15 hands each (their visible hand centre lies 8-12 cm
beyond the wrist), with the thigh alone desk_reach and desk_wave still lose 2-4 each.
Measured (run.sh): real INFERRED hands 735 -> 748 of 1244 (drop-out 578 -> 591 of 934;
s1 left +4, s2 left +3, s3 left +2, s4 left +4; bowling +6, draw x +3), TRACKED hands and
wrists unchanged, no cell worse than raw; the matrix unchanged; paper and out_of_plane the
same, two_bodies INFERRED +1 sample, crossing's hand scores unchanged.

A search hand of such a hanging arm beside its thigh that did not slide so far is still the
cylinder along the thigh's rim more often than the hand: where the hand's bend at the last
all-TRACKED frame, turned with the forearm (``hand_bend``), lies within
``MAX_STRAIGHT_BEND_DEG`` (20 degrees) of the forearm (a hand hanging nearly straight; more
bent ones are ``hand_bend``'s own) and is at most ``MAX_TRACK_AGE_S`` old, the paper's hand
is cut at the corrected wrist along that bend (``hanging_hand_at_bend``). Real depth, the
same run: of 107 such hands 16 turn right and 5 wrong (within 10 degrees: 66, +13 -3; along
the forearm instead: +12 -8). Measured (run.sh, after ``hand_slid_past``): real INFERRED
hands 748 -> 762 of 1244 (drop-out 591 -> 605; s1 left +2, s1 right +1, s2 left +3, s3
left +2, s4 left +6; draw x +6, clap +3, tennis swing -1), none worse than raw; the matrix's
walk/knuckles INFERRED -1 (of 53); paper hand scores the same (per arm INFERRED 94.0 and
93.7%), crossing INFERRED -1 (of 241), wrists unchanged.

A hanging hand beside its thigh that was cut at its TRACKED wrist along the forearm
(``hand_at_tracked_wrist``) is cut there again along its carried bend where that lies more
than ``MAX_STRAIGHT_BEND_DEG`` off the forearm: along the forearm the box takes the thigh's
rim below the bent hand. Real depth, the same run: of 19 such hands 11 turn right and 5
wrong (not hanging: 78 hands, +5 -17; straight bends: 21, +1 -6). Measured (run.sh, after
the above): real INFERRED hands 762 -> 770 of 1244 (drop-out 605 -> 613; s3 left +9, s2
right -1; knock +9, draw x -1), none worse than raw; the matrix and the four sim scenes
unchanged.
"""

import math
from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.hand_bend import HandBend, carried_direction
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.hand_track import MAX_TRACK_AGE_S
from kinhand_ros.core.joints import ArmChain, Joint, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, norm, segment_gap

# A search hand this much farther beyond the wrist than the paper's cut slid past the hand...
MIN_SLID_M = 0.02
# ...where it lies within this of its own side's thigh (hip to knee): a hand hanging beside it.
MAX_THIGH_M = 0.15
# ...and its forearm hangs within this of the body's axis (the spine, shoulders to base).
MAX_HANG_DEG = 35.0
_MIN_HANG_COSINE = math.cos(math.radians(MAX_HANG_DEG))
# Plain ints (numpy indexes faster with them than with IntEnum members).
_THIGHS = {Side.LEFT: (int(Joint.HIP_LEFT), int(Joint.KNEE_LEFT)),
           Side.RIGHT: (int(Joint.HIP_RIGHT), int(Joint.KNEE_RIGHT))}
_SPINE_BASE, _SPINE_SHOULDER = int(Joint.SPINE_BASE), int(Joint.SPINE_SHOULDER)
REASON = 'search_slid_past_hand'
# A hanging search hand left is cut along its carried bend where that lies within this of the
# forearm (a hand hanging nearly straight; more bent ones are ``hand_bend``'s).
MAX_STRAIGHT_BEND_DEG = 20.0
_MIN_STRAIGHT_COSINE = math.cos(math.radians(MAX_STRAIGHT_BEND_DEG))
BENT_REASON = 'hanging_hand_at_bend'
# A hanging hand cut at its TRACKED wrist along the forearm, whose carried bend lies farther
# off the forearm than that, is cut along the bend.
_AT_TRACKED_WRIST = 'hand_at_tracked_wrist'
_MIN_LENGTH_M = 1e-3
_TRACKED = int(TrackingState.TRACKED)
CutAlong = Callable[[np.ndarray, Optional[np.ndarray]], Optional[HandCut]]


def slid_past(hand: np.ndarray, cut: np.ndarray, elbow: np.ndarray, wrist: np.ndarray,
              body: np.ndarray) -> bool:
    """Whether ``hand`` lies more than ``MIN_SLID_M`` beyond ``cut`` along the forearm (elbow
    to wrist) and nearer ``body`` across it.

    Args:
        hand: (3,) the search's hand.
        cut: (3,) the paper's cut beyond the wrist.
        elbow: (3,) the elbow.
        wrist: (3,) the corrected wrist.
        body: (3,) a point on the body's axis (the spine base).
    """
    forearm = wrist - elbow
    length = norm(forearm)
    if not np.isfinite(length) or length < _MIN_LENGTH_M:
        return False
    axis = forearm / length
    gap = cut - hand
    if float(gap @ axis) > -MIN_SLID_M:
        return False
    inward = body - hand
    inward = inward - float(inward @ axis) * axis
    return norm(inward) >= _MIN_LENGTH_M and float(gap @ inward) < 0.0


def beside_thigh(hand: np.ndarray, hip: np.ndarray, knee: np.ndarray) -> bool:
    """Whether ``hand`` lies within ``MAX_THIGH_M`` of the thigh's segment, hip to knee."""
    thigh = knee - hip
    length2 = float(thigh @ thigh)
    if not np.isfinite(length2) or length2 < _MIN_LENGTH_M ** 2:
        return False
    return segment_gap(hand, hip, thigh, length2)[0] <= MAX_THIGH_M


def hangs_along_body(elbow: np.ndarray, wrist: np.ndarray, shoulders: np.ndarray,
                     base: np.ndarray) -> bool:
    """Whether the forearm (elbow to wrist) points within ``MAX_HANG_DEG`` of the body's axis
    from its shoulders' centre down to its base: an arm hanging beside the body."""
    forearm, axis = wrist - elbow, base - shoulders
    lengths = norm(forearm) * norm(axis)
    if not np.isfinite(lengths) or lengths < _MIN_LENGTH_M ** 2:
        return False
    return float(forearm @ axis) >= _MIN_HANG_COSINE * lengths


def hanging_search_hand(result: ArmResult, skeleton: BodySkeleton, usable: np.ndarray,
                        chain: ArmChain, reasons: tuple[str, ...] = ('',)
                        ) -> Optional[np.ndarray]:
    """The corrected wrist where ``result``'s hand is a lost hand of the paper's search (or
    cut, its reason in ``reasons``; not TRACKED), its arm ``hangs_along_body`` and it lies
    ``beside_thigh`` (its own side's); None otherwise."""
    hand = result.hand
    if (hand.reason not in reasons or hand.method != Method.DEPTH_CENTROID
            or skeleton.states[chain.hand] == _TRACKED
            or not (usable[chain.elbow] and usable[_SPINE_BASE] and usable[_SPINE_SHOULDER])):
        return None
    hip_joint, knee_joint = _THIGHS[chain.side]
    if not (usable[hip_joint] and usable[knee_joint]):
        return None
    wrist = np.asarray(result.wrist.position, np.float64)
    positions = skeleton.positions
    hip, knee = positions[hip_joint], positions[knee_joint]
    if not (all_finite(wrist) and all_finite(hand.position)
            and hangs_along_body(positions[chain.elbow], wrist, positions[_SPINE_SHOULDER],
                                 positions[_SPINE_BASE])
            and beside_thigh(hand.position, hip, knee)):
        return None
    return wrist


def hand_slid_past(result: ArmResult, skeleton: BodySkeleton, usable: np.ndarray,
                   chain: ArmChain, cut_along: CutAlong) -> ArmResult:
    """The arm's result with a lost search hand that slid past the hand replaced by the cut.

    Args:
        result: the arm's result so far (its wrist is the corrected one).
        skeleton: the body's skeleton.
        usable: (25,) which joints are usable.
        chain: the arm's joints.
        cut_along: the paper's hand cut beyond a wrist along a unit direction (None: along
            the forearm).

    Returns:
        ``result``, its hand the cut at the corrected wrist along the forearm (reason
        ``REASON``) where it is a ``hanging_search_hand`` that ``slid_past`` that cut.
    """
    wrist = hanging_search_hand(result, skeleton, usable, chain)
    cut = None if wrist is None else cut_along(wrist, None)
    positions = skeleton.positions
    if cut is None or not slid_past(result.hand.position, cut.position,
                                    positions[chain.elbow], wrist,
                                    positions[Joint.SPINE_BASE]):
        return result
    return replace(result, hand=JointEstimate(cut.position, Method.DEPTH_CENTROID, REASON),
                   hand_pixel_count=cut.count)


def hanging_hand_at_bend(result: ArmResult, skeleton: BodySkeleton, usable: np.ndarray,
                         chain: ArmChain, bend: Optional[HandBend], stamp_s: float,
                         cut_along: CutAlong) -> ArmResult:
    """The arm's result with a hanging search hand cut along its nearly straight carried bend.

    Args:
        result: the arm's result so far (its wrist is the corrected one).
        skeleton: the body's skeleton.
        usable: (25,) which joints are usable.
        chain: the arm's joints.
        bend: the hand's bend at the last all-TRACKED frame (None: none seen).
        stamp_s: this frame's time.
        cut_along: the paper's hand cut beyond a wrist along a unit direction.

    Returns:
        ``result``, its hand the cut at the corrected wrist along the carried bend (reason
        ``BENT_REASON``) where it is a ``hanging_search_hand`` and the bend is at most
        ``MAX_TRACK_AGE_S`` old and lies within ``MAX_STRAIGHT_BEND_DEG`` of its forearm
        (reason '') or farther off it (reason ``hand_at_tracked_wrist``).
    """
    wrist = hanging_search_hand(result, skeleton, usable, chain, ('', _AT_TRACKED_WRIST))
    if (wrist is None or bend is None or not 0.0 <= stamp_s - bend.stamp_s <= MAX_TRACK_AGE_S
            or (float(bend.hand @ bend.forearm) >= _MIN_STRAIGHT_COSINE)
            != (result.hand.reason == '')):
        return result
    direction = carried_direction(bend, skeleton.positions[chain.elbow], wrist)
    cut = None if direction is None else cut_along(wrist, direction)
    if cut is None:
        return result
    return replace(result, hand=JointEstimate(cut.position, Method.DEPTH_CENTROID, BENT_REASON),
                   hand_pixel_count=cut.count)
