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
"""

import math
from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ArmChain, Joint, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, norm

# A search hand this much farther beyond the wrist than the paper's cut slid past the hand...
MIN_SLID_M = 0.02
# ...where it lies within this of its own side's thigh (hip to knee): a hand hanging beside it.
MAX_THIGH_M = 0.15
# ...and its forearm hangs within this of the body's axis (the spine, shoulders to base).
MAX_HANG_DEG = 35.0
_MIN_HANG_COSINE = math.cos(math.radians(MAX_HANG_DEG))
_THIGHS = {Side.LEFT: (Joint.HIP_LEFT, Joint.KNEE_LEFT),
           Side.RIGHT: (Joint.HIP_RIGHT, Joint.KNEE_RIGHT)}
REASON = 'search_slid_past_hand'
_MIN_LENGTH_M = 1e-3
_TRACKED = int(TrackingState.TRACKED)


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
    share = min(max(float((hand - hip) @ thigh) / length2, 0.0), 1.0)
    return norm(hand - (hip + share * thigh)) <= MAX_THIGH_M


def hangs_along_body(elbow: np.ndarray, wrist: np.ndarray, shoulders: np.ndarray,
                     base: np.ndarray) -> bool:
    """Whether the forearm (elbow to wrist) points within ``MAX_HANG_DEG`` of the body's axis
    from its shoulders' centre down to its base: an arm hanging beside the body."""
    forearm, axis = wrist - elbow, base - shoulders
    lengths = norm(forearm) * norm(axis)
    if not np.isfinite(lengths) or lengths < _MIN_LENGTH_M ** 2:
        return False
    return float(forearm @ axis) >= _MIN_HANG_COSINE * lengths


def hand_slid_past(result: ArmResult, skeleton: BodySkeleton, usable: np.ndarray,
                   chain: ArmChain,
                   cut_along: Callable[[np.ndarray, Optional[np.ndarray]], Optional[HandCut]]
                   ) -> ArmResult:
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
        ``REASON``) where the hand was not TRACKED, is the search's own (reason ''), its arm
        ``hangs_along_body``, it lies ``beside_thigh`` (its own side's) and ``slid_past``
        that cut.
    """
    hand = result.hand
    if (hand.reason != '' or hand.method != Method.DEPTH_CENTROID
            or skeleton.states[chain.hand] == _TRACKED
            or not all(usable[j] for j in (chain.elbow, Joint.SPINE_BASE, Joint.SPINE_SHOULDER,
                                           *_THIGHS[chain.side]))):
        return result
    wrist = np.asarray(result.wrist.position, np.float64)
    positions = skeleton.positions
    hip, knee = (positions[j] for j in _THIGHS[chain.side])
    if not (all_finite(wrist) and all_finite(hand.position)
            and hangs_along_body(positions[chain.elbow], wrist, positions[Joint.SPINE_SHOULDER],
                                 positions[Joint.SPINE_BASE])
            and beside_thigh(hand.position, hip, knee)):
        return result
    cut = cut_along(wrist, None)
    if cut is None or not slid_past(hand.position, cut.position, positions[chain.elbow],
                                    wrist, positions[Joint.SPINE_BASE]):
        return result
    return replace(result, hand=JointEstimate(cut.position, Method.DEPTH_CENTROID, REASON),
                   hand_pixel_count=cut.count)
