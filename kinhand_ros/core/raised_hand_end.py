"""A lost hand left below a frozen guess, replaced by the followed arm's end raised to the elbow.

Where the tracker loses a hand while the forearm swings up (the start of a clap, an arm curl),
its frozen guess holds the wrist where the arm hung, beside the hip, and the searches built on
that wrist (the carried bend, the hanging hand, the slid search) find the hand there too,
while the hand has risen to the elbow's height beside the body. The arm followed from its
TRACKED elbow without the hand's track (``trackless_end``) then ends at the hand: its end no
more than ``BELOW_ELBOW_M`` below the elbow is no thigh or hip (those lie far below it), lying
outward of the elbow and ahead of it it is not the chest either, and the hand so far lies
well below that end. The end's cut then is the hand, and a lost wrist is put on the followed
arm. Along the body's own axes (``body_axes``), in metres: the same at any camera and distance.

Real depth, subjects 1-4: without the outward and ahead conditions (end at most 5 cm below the
elbow) the end is taken for 167 hands, 103 of them right before and wrong after (ends on the
chest, inward of the elbow). With them, and the end down to 15 cm below the elbow, 8 clap
hands move (s1 and s2 left, as the forearm swings up), 16-43 cm off before, 7 of them within
2 cm after (INFERRED 801 -> 808 of 1244); their wrists' mean error 25.7 -> 7.6 cm (one 8.4 ->
10.8 cm); no other sample changes; the matrix and the four sim scenes unchanged.
"""

from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.arm_work import DepthHand
from kinhand_ros.core.frozen_guess_end import lost_at_frozen_wrist, with_end_hand
from kinhand_ros.core.joints import ArmChain, Side, TrackingState
from kinhand_ros.core.kinematics import body_axes
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

REASON = 'raised_arm_end'
# A lost wrist is put on the followed arm, at the forearm length from the elbow.
WRIST_REASON = 'wrist_on_arm'
# The end lies no lower than this below the TRACKED elbow (along the body's up axis).
BELOW_ELBOW_M = 0.15
# The hand so far lies at least this much lower than the end.
DROP_M = 0.10
# The end lies at least this far outward of the elbow (away from the body's midline) ...
OUTWARD_M = 0.05
# ... and at least this far ahead of it (out of the chest).
AHEAD_M = 0.05
# Hands already at a followed arm's end.
_AT_END = ('arm_end', 'arm_end_in_front', 'frozen_guess_arm_end')
_TRACKED = int(TrackingState.TRACKED)


def raised_beside(end: np.ndarray, elbow: np.ndarray, hand: np.ndarray, side: Side,
                  axes: np.ndarray) -> bool:
    """Whether ``end`` lies no lower than ``BELOW_ELBOW_M`` below ``elbow``, ``OUTWARD_M``
    outward of it and ``AHEAD_M`` ahead of it, and ``DROP_M`` or more above ``hand``.

    Args:
        end, elbow, hand: (3,) points.
        side: the arm's side (outward: toward it).
        axes: (3, 3) the body's lateral (right to left), down and forward rows.
    """
    offset = end - elbow
    outward = 1.0 if side == Side.LEFT else -1.0
    return bool(float(offset @ axes[1]) <= BELOW_ELBOW_M
                and outward * float(offset @ axes[0]) >= OUTWARD_M
                and float(offset @ axes[2]) >= AHEAD_M
                and float((hand - end) @ axes[1]) >= DROP_M)


def raised_end(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
               trackless_end: Optional[Callable[[], Optional[DepthHand]]]) -> ArmResult:
    """``result`` with a lost hand below a frozen guess replaced by the raised arm's end.

    Args:
        result: the arm's result so far (its wrist the corrected one).
        skeleton: the body as the tracker reported it.
        chain: the arm's joints.
        trackless_end: the arm followed from its TRACKED elbow without the hand's track, and
            the hand cut at its end (None: not followed).

    Returns:
        ``result``, its hand the end's cut (DEPTH_CENTROID, reason ``REASON``) where the hand
        is not TRACKED, the elbow is, the wrist is a frozen guess's, and the end's cut lies
        raised beside the elbow above the hand so far (``raised_beside``).
    """
    states, positions = skeleton.states, skeleton.positions
    if (result.hand.reason in _AT_END
            or not lost_at_frozen_wrist(result, skeleton, chain, trackless_end)):
        return result
    end = trackless_end()
    if end is None or not raised_beside(end.cut.position, positions[chain.elbow],
                                        result.hand.position, chain.side,
                                        body_axes(positions)):
        return result
    wrist = None
    if states[chain.wrist] != _TRACKED:
        wrist = JointEstimate(end.end.wrist, Method.DEPTH_REFINED, WRIST_REASON)
    return with_end_hand(result, end, REASON, wrist)
