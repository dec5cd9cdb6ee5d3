"""A lost hand the paper's search found on the wrist, cut again beyond that wrist.

The paper's search looks for the hand along the forearm in a narrow cylinder found by a mean
shift. Where it settles less than ``MAX_BEYOND_M`` (5 cm) beyond the wrist it used (and
beyond the corrected wrist), it has found the forearm's end rather than the hand: a hand's
centre lies 5-7 cm beyond the wrist on real depth, 8-12 cm in the simulator. That hand is cut
again beyond the search's wrist along the forearm, with the paper's box (``cut_at``, 20 cm
long, 8 cm wide, in the hand's depth band), which takes the whole hand.

Real depth, subjects 1-4 (per arm and frame, INFERRED search hands with reason '' left after
``hand_bend``): of 51 such hands, 16 turn right and 3 wrong (+13); the matrix's desk cells
-1, the walk cells and the four sim scenes none. At 6 cm real +16, but the desk cells -7; the
cut beyond the corrected wrist instead: real -1, desk -25 (desk_reach -24). Measured
(run.sh, after ``hand_bend``'s bent search hands): real INFERRED hands 696 -> 709 of 1244
(s2 left +8, s4 left +4, s2 right +1, s4 right +1, s1 left -1; act 9 +6, act 3 +4, act 13
-3), none worse than raw; matrix desk_reach/knuckles and desk_reach/freeze -1 each,
desk_face/sitting +1; the four sim scenes' hand scores unchanged.
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, norm

# A search's hand less than this far beyond its wrist (and the corrected one) is on the wrist.
MAX_BEYOND_M = 0.05
REASON = 'hand_beyond_search_wrist'
_MIN_FOREARM_M = 0.05
_TRACKED = int(TrackingState.TRACKED)


def beyond(elbow: np.ndarray, wrist: np.ndarray, point: np.ndarray) -> Optional[float]:
    """How far ``point`` lies beyond ``wrist`` along the forearm (None: no forearm)."""
    forearm = np.asarray(wrist, np.float64) - np.asarray(elbow, np.float64)
    length = norm(forearm)
    if not np.isfinite(length) or length < _MIN_FOREARM_M:
        return None
    return float((np.asarray(point, np.float64) - wrist) @ forearm) / length


def hand_beyond_search_wrist(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
                             search_wrist: np.ndarray,
                             cut_along: Callable[[np.ndarray, Optional[np.ndarray]],
                                                 Optional[HandCut]]) -> ArmResult:
    """The arm's result with a lost search hand on the wrist cut again beyond that wrist.

    Args:
        result: the arm's result so far (its wrist is the corrected one).
        skeleton: the body's skeleton.
        chain: the arm's joints.
        search_wrist: (3,) the wrist the paper's hand search used.
        cut_along: the paper's hand cut beyond a wrist along a unit direction (None: along
            the forearm).

    Returns:
        ``result``, its hand the cut (reason ``REASON``) where the hand was not TRACKED, is
        the search's own (reason ''), lies less than ``MAX_BEYOND_M`` beyond both the search's
        and the corrected wrist, and the cut finds a hand.
    """
    hand = result.hand
    if (hand.reason != '' or hand.method != Method.DEPTH_CENTROID
            or skeleton.states[chain.hand] == _TRACKED
            or not all_finite(search_wrist)):
        return result
    elbow = skeleton.positions[chain.elbow]
    for wrist in (search_wrist, result.wrist.position):
        along = beyond(elbow, wrist, hand.position)
        if along is None or along >= MAX_BEYOND_M:
            return result
    cut = cut_along(np.asarray(search_wrist, np.float64), None)
    if cut is None:
        return result
    return replace(result, hand=JointEstimate(cut.position, Method.DEPTH_CENTROID, REASON),
                   hand_pixel_count=cut.count)
