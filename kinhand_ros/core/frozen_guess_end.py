"""A frozen guess passed on for a lost hand, replaced by the followed arm's end reaching forward.

Where the paper's search finds no hand for a hand the tracker lost, its guess is passed on;
where the wrist step saw that guess frozen (``frozen_guess*``), it holds where the arm was, and
``arm_reach`` puts the hand at the corrected wrist (``frozen_guess_hand``), built from the same
frozen guess. The hand's track cannot help: it predicts the hand from the frozen hands it took,
so the arm followed from its TRACKED elbow with that prediction (``lost_end``) finds no end
where the hand has gone (a punch, a reach forward in front of the body). The arm is therefore
followed once more without the track (``trackless_end``), and its end is the hand where it
lies in front of the body and at least ``AHEAD_M`` nearer the camera than the TRACKED elbow:
an arm reaching forward, whose end in front of the body the depth shows plainly. Other ends
(beside the body, or no nearer than the elbow) are left alone: there the follow finds the
torso or the thigh as often as the hand. Metres only: the same at any camera and distance.

Real depth, subjects 1-4 (run.sh): INFERRED hands 761 -> 766 of 1244 (12 hands move, 6 of
them turn right, none of them was right before; boxing +4; one push hand of the other arm,
s3 left, turns wrong through ``paired_hand_direction``), the moved hands' mean 3D error 24.4
-> 12.0 cm; the matrix and the four sim scenes unchanged. Without the elbow gate 22 hands
move, 6 right, 10 of them 20-45 cm farther off (ends on the torso or beyond it).
"""

from dataclasses import replace
from typing import Callable, Optional

from kinhand_ros.core.arm_work import DepthHand
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

REASON = 'frozen_guess_arm_end'
# The end's depth lies at least this much less than the TRACKED elbow's: the arm reaches
# toward the camera.
AHEAD_M = 0.08
# The wrist step's reasons for a wrist whose tracker's guess is frozen start so.
FROZEN_WRIST = 'frozen_guess'
_TRACKED = int(TrackingState.TRACKED)


def end_over_frozen_guess(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
                          trackless_end: Optional[Callable[[], Optional[DepthHand]]]
                          ) -> ArmResult:
    """``result`` with a frozen guess's hand replaced by the followed arm's end reaching forward.

    Args:
        result: the arm's result so far (its wrist the corrected one).
        skeleton: the body as the tracker reported it.
        chain: the arm's joints.
        trackless_end: the arm followed from its TRACKED elbow without the hand's track, and
            the hand cut at its end (None: not followed).

    Returns:
        ``result``, its hand the end's cut (DEPTH_CENTROID, reason ``REASON``) where the hand
        is not TRACKED, the elbow is, the tracker's guess was passed on (TRACKER_FALLBACK)
        beside a frozen guess's wrist, and the end lies in front of the body at least
        ``AHEAD_M`` nearer the camera than the elbow.
    """
    if (result.hand.method != Method.TRACKER_FALLBACK
            or not lost_at_frozen_wrist(result, skeleton, chain, trackless_end)):
        return result
    end = trackless_end()
    if (end is None or not end.end.in_front
            or float(skeleton.positions[chain.elbow][2]) - float(end.cut.position[2]) < AHEAD_M):
        return result
    return with_end_hand(result, end, REASON)


def lost_at_frozen_wrist(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
                         trackless_end: Optional[Callable[[], Optional[DepthHand]]]) -> bool:
    """Whether the arm's hand is lost (not TRACKED) beside a TRACKED elbow and a wrist built
    from a frozen guess, and the arm can be followed without the hand's track."""
    states = skeleton.states
    return (trackless_end is not None and states[chain.hand] != _TRACKED
            and states[chain.elbow] == _TRACKED and result.wrist.reason.startswith(FROZEN_WRIST))


def with_end_hand(result: ArmResult, end: DepthHand, reason: str,
                  wrist: Optional[JointEstimate] = None) -> ArmResult:
    """``result`` with its hand the cut at the followed arm's ``end`` (DEPTH_CENTROID,
    ``reason``), and its wrist ``wrist`` where one is given."""
    return replace(result, wrist=result.wrist if wrist is None else wrist,
                   hand=JointEstimate(end.cut.position, Method.DEPTH_CENTROID, reason),
                   hand_pixel_count=end.cut.count)
