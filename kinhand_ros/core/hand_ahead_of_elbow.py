"""A lost hand put back at the corrected wrist, found ahead of its elbow toward the camera.

Where the tracker loses a hand while the forearm points at the camera (an arm curl or a throw
seen end-on, the upper arm raised forward), its guess drifts or freezes far from the hand, and
``within_reach`` puts the hand back at the corrected wrist (``hand_out_of_reach``,
``hand_out_of_reach_predicted``, ``frozen_guess_hand``): within reach, but built from that
guess. Seen end-on, the forearm hides behind the hand: the hand is the surface on the camera's
line through the TRACKED elbow, a forearm's length nearer the camera. The paper's hand cut
along that line, from ``AHEAD_M`` in front of the elbow (its seed 7 cm beyond, where a hand's
centre lies a forearm of about 22 cm plus half a hand from the elbow), takes it where the depth
shows a hand there; elsewhere the hand is left as ``within_reach`` put it. Metres only.

Real depth, subjects 1-4: of the 21 hands put back at the wrist (none of them within 2 cm),
the cut finds a hand for 4 and moves 3: two arm-curl hands 14.8 and 16.7 cm off come within
0.5 cm, a wave hand 9.2 -> 2.4 cm (INFERRED 810 -> 812 of 1244). Cut from 8 cm it finds 15
hands nearer the elbow (the forearm), none within 2 cm; from 12 cm 2 hands move, 1 within
2 cm; from 22 cm (the forearm's length) it finds none.
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.arm_reach import FROZEN, PREDICTED, REASON as OUT_OF_REACH
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, norm

REASON = 'hand_ahead_of_elbow'
# The cut along the camera's line through the elbow starts this far in front of the elbow.
AHEAD_M = 0.16
# The hands ``within_reach`` put back at the corrected wrist (or at the track's prediction).
PUT_BACK = (OUT_OF_REACH, PREDICTED, FROZEN)
_TRACKED = int(TrackingState.TRACKED)

CutAlong = Callable[[np.ndarray, Optional[np.ndarray]], Optional[HandCut]]


def toward_camera(elbow: np.ndarray) -> Optional[np.ndarray]:
    """The unit direction from ``elbow`` (camera frame, metres) toward the camera, or None."""
    distance = norm(elbow)
    if not np.isfinite(distance) or distance <= 0.0:
        return None
    return -np.asarray(elbow, np.float64) / distance


def hand_ahead_of_elbow(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
                        cut_along: CutAlong) -> ArmResult:
    """``result`` with a hand put back at the wrist replaced by the hand ahead of the elbow.

    Args:
        result: the arm's result after ``within_reach``.
        skeleton: the body as the tracker reported it (camera frame).
        chain: the arm's joints.
        cut_along: the paper's hand cut beyond a wrist along a direction.

    Returns:
        ``result``, its hand the cut from ``AHEAD_M`` in front of the TRACKED elbow along the
        camera's line through it (DEPTH_CENTROID, reason ``REASON``) where ``within_reach``
        put the hand back (``PUT_BACK``) and the cut finds a hand; else ``result``.
    """
    if (result.hand.reason not in PUT_BACK
            or skeleton.states[chain.elbow] != _TRACKED):
        return result
    elbow = np.asarray(skeleton.positions[chain.elbow], np.float64)
    direction = toward_camera(elbow)
    if direction is None:
        return result
    cut = cut_along(elbow + AHEAD_M * direction, direction)
    if cut is None or not all_finite(cut.position):
        return result
    return replace(result, hand=JointEstimate(cut.position, Method.DEPTH_CENTROID, REASON),
                   hand_pixel_count=cut.count)
