"""A lost hand no arm could reach, or a frozen guess passed on: put back on the arm.

A hand lies at most a forearm and a hand's length from its elbow. Where the elbow is
TRACKED and the hand is not, a hand put out farther than that (the tracker's own guess
frozen where the arm was, or a search that took another body part) is certainly wrong.
It is then replaced by the hand's track prediction, where that lies within reach, or else
by the kinematic hand at the corrected wrist (the learned wrist-to-hand offset along the
forearm). The tracker's own guess passed on where the search found no hand
(TRACKER_FALLBACK) while the wrist step saw that guess frozen (``frozen_guess*``) holds
where the arm was, not where it went: it too becomes the kinematic hand at the corrected
wrist, which the wrist step has carried along with the arm.

Measured on real depth (UTD-MHAD, subjects 1-4): no INFERRED hand farther than the
forearm plus 0.16 m from its TRACKED elbow was right, and the reference hand never lies
beyond the forearm plus 0.21 m on INFERRED samples (0.24 m on TRACKED ones); the 17 INFERRED
hands beyond the forearm plus 0.22 m were 63 cm off on average (the tracker's guess, 46-60
cm from the elbow in wave, arm curl and bowling), their replacements 22 cm. The 22 frozen
guesses passed on were 34 cm off, the kinematic hand 21 cm (the track's prediction 27 cm).
"""

from dataclasses import replace
from typing import Optional

import numpy as np

from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, norm

# The reason of a hand put back within the arm's reach.
REASON = 'hand_out_of_reach'
# The reason where the track's prediction was taken.
PREDICTED = 'hand_out_of_reach_predicted'
# The reason of a frozen guess's hand put at the corrected wrist.
FROZEN = 'frozen_guess_hand'
# The wrist step's reasons for a wrist whose tracker's guess is frozen start so.
_FROZEN_WRIST = 'frozen_guess'
_TRACKED = int(TrackingState.TRACKED)


def within_reach(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
                 usable: np.ndarray, reach_m: float, hand_offset_m: float,
                 predicted: Optional[np.ndarray]) -> ArmResult:
    """``result``, its lost hand put back within ``reach_m`` of the TRACKED elbow.

    Args:
        result: the arm's result so far.
        skeleton: the tracker's skeleton (the states say which hand is lost).
        chain: the arm's joints.
        usable: (25,) which joints can be used.
        reach_m: the farthest a hand lies from its elbow (forearm plus hand length).
        hand_offset_m: wrist to hand centre along the forearm.
        predicted: (3,) where the hand's track expects the hand now, or None.

    Returns:
        ``result`` unchanged where the hand is TRACKED, the elbow is not, or the hand lies
        within reach and is not a frozen guess passed on; else its hand the prediction
        (within reach; only for a hand out of reach) or the kinematic hand at the corrected
        wrist (KINEMATICS).
    """
    states, elbow = skeleton.states, skeleton.positions[chain.elbow]
    hand = result.hand.position
    if (states[chain.hand] == _TRACKED or states[chain.elbow] != _TRACKED
            or not usable[chain.elbow] or result.hand.method == Method.FAILED
            or not all_finite(hand)):
        return result
    out_of_reach = norm(hand - elbow) > reach_m
    if not out_of_reach and not (result.hand.method == Method.TRACKER_FALLBACK
                                 and result.wrist.reason.startswith(_FROZEN_WRIST)):
        return result
    if (out_of_reach and predicted is not None and all_finite(predicted)
            and norm(predicted - elbow) <= reach_m):
        return replace(result, hand=JointEstimate(np.asarray(predicted, np.float64).copy(),
                                                  Method.KINEMATICS, PREDICTED))
    wrist = result.wrist.position
    forearm = norm(wrist - elbow)
    if result.wrist.method == Method.FAILED or not all_finite(wrist) or forearm <= 0.0:
        return result
    placed = wrist + min(hand_offset_m, max(reach_m - forearm, 0.0)) * (wrist - elbow) / forearm
    return replace(result, hand=JointEstimate(placed, Method.KINEMATICS,
                                              REASON if out_of_reach else FROZEN))
