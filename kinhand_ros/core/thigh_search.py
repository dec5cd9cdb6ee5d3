"""A searched hand inside a thigh: the hand where its track last had it, at the thigh.

A hand that comes down onto the lap lies on the thigh, within the thigh's capsule (the
body parts a hand is not, ``capsules``): its own pixels are never taken, and the paper's
search keeps what is left beside the capsule, the thigh's rim beside the knee, whose
centroid, back-projected at that rim's depth, lies inside the thigh itself. No hand lies
inside a thigh; where the hand's track (``hand_track``) expects the hand outside every
such capsule and the searched hand lies off that prediction, the searched hand is the
thigh's: the hand cannot be told apart from what it touches there, and it is taken where the
track last had it (a hand that reaches the lap stops there; the prediction, which carries
the hand on at its last velocity, is 2-3 cm deeper than the hand after two frames). The
matrix's desk_wave cells (a waving hand returning to the lap): the search took the knee's
rim 4-12 cm off; 12-13 of 16 INFERRED hands right become 14-15 (the prediction as the hand:
13).
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.arm_state import estimate
from kinhand_ros.core.body_region import MAX_JOINT_M
from kinhand_ros.core.capsules import in_capsules, joint_capsule_table
from kinhand_ros.core.hand_track import HandTrack
from kinhand_ros.core.joints import Joint
from kinhand_ros.core.types import ArmResult, Method
from kinhand_ros.core.vector3 import all_finite, largest_difference

# The track predicts only from a hand taken this recently (two frames at 30 Hz): one that
# went on without a hand drifts with its last velocity (the two_bodies scene: 46 cm off
# after four frames).
FRESH_S = 0.07
# Nor from more than this many of its own predictions in a row (a hand resting on the knee
# for a few frames: the matrix's desk_wave takes three; 2, 3 or none change no cell there).
MAX_COASTED = 3
# The hands the track takes: the depth's, the tracker's where kept, and the prediction's.
_ON_TRACK = (Method.PASSED_THROUGH, Method.DEPTH_CENTROID, Method.DEPTH_REFINED)
# The reason of a hand taken so.
REASON = 'hand_on_track_at_thigh'
# The searched hand left the track: it lies farther than this from the prediction on some
# axis (``inferred_hand``'s scale of a hand on its track). The matrix: the searched hands
# inside a thigh that were right lie within 1.8 cm of the prediction (desk_reach, desk_face),
# the thigh's rims 2.9-11 cm off (desk_wave, desk_face).
OFF_TRACK_M = 0.03
# A shin's radius: a search's centroid on the shin lies within it of the knee-ankle line.
SHANK_RADIUS_M = 0.05
# The reason of a hand taken so over a searched hand inside a shank.
SHANK_REASON = 'hand_on_track_at_shank'
_SHANKS = np.array([[Joint.KNEE_LEFT, Joint.ANKLE_LEFT], [Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT]],
                   dtype=np.int64)


def shank_capsules(positions: np.ndarray, usable: np.ndarray) -> np.ndarray:
    """``capsule_table`` of the shanks (knee to ankle) of a skeleton's usable joints."""
    return joint_capsule_table(positions, usable, _SHANKS, SHANK_RADIUS_M, MAX_JOINT_M)


def inside_any(point: np.ndarray, capsules: np.ndarray) -> bool:
    """Whether ``point`` (3,) lies inside a row of ``capsules`` (``capsule_table``)."""
    if capsules.shape[0] == 0 or not all_finite(point):
        return False
    return bool(in_capsules(float(point[0]), float(point[1]), float(point[2]), capsules))


def track_over_search_in_thigh(result: ArmResult, hand_tracked: bool,
                               predicted: Optional[np.ndarray],
                               capsules: np.ndarray,
                               resting: Optional[np.ndarray] = None,
                               reason: str = REASON) -> ArmResult:
    """``result`` with a searched hand inside a thigh, off the track, replaced.

    Args:
        result: the arm's result so far.
        hand_tracked: whether the tracker tracks this hand (then nothing is replaced).
        predicted: (3,) where the hand's track expects the hand now, or None.
        capsules: ``capsule_table`` of the thighs.
        resting: (3,) where the hand is taken to rest (the track's last hand), or None for
            ``predicted``.
        reason: the reason of a hand so taken.

    Returns:
        ``result``, its hand ``resting`` (KINEMATICS, ``reason``) where the hand came from
        the depth (DEPTH_CENTROID), lies inside a capsule and farther than OFF_TRACK_M from
        the prediction on some axis, and the prediction lies outside every capsule.
    """
    if (hand_tracked or predicted is None or result.hand.method != Method.DEPTH_CENTROID
            or not all_finite(predicted)):
        return result
    if (not inside_any(result.hand.position, capsules)
            or largest_difference(result.hand.position, predicted) <= OFF_TRACK_M
            or inside_any(predicted, capsules)):
        return result
    hand = predicted if resting is None else resting
    return replace(result, hand=estimate(np.asarray(hand, np.float64).copy(),
                                         Method.KINEMATICS, reason))


def end_on_track(result: ArmResult, hand_tracked: bool, track: HandTrack, stamp_s: float,
                 capsules: np.ndarray,
                 shanks: Optional[Callable[[], np.ndarray]] = None) -> ArmResult:
    """The arm's result after ``track_over_search_in_thigh``, its hand taken by the track.

    The prediction is taken only from a track updated within FRESH_S, and not after
    MAX_COASTED of its own hands in a row. The track takes a hand from the depth or the
    tracker, and the one it gave at a thigh or a shank, its own last hand
    (``HandTrack.coast``: it then slows down, as a hand that reaches the lap stops there).

    Args:
        result: the arm's result so far.
        hand_tracked: whether the tracker tracks this hand.
        track: the hand's track (updated).
        stamp_s: this frame's time.
        capsules: ``capsule_table`` of the thighs.
        shanks: gives ``shank_capsules`` of the body, asked only of a hand the thighs left
            (None: no shanks).
    """
    fresh = stamp_s - track.stamp_s <= FRESH_S and track.coasted < MAX_COASTED
    predicted = track.predict(stamp_s) if fresh else None
    taken = track_over_search_in_thigh(result, hand_tracked, predicted, capsules,
                                       track.position)
    if (taken is result and shanks is not None and predicted is not None and not hand_tracked
            and result.hand.method == Method.DEPTH_CENTROID and all_finite(predicted)):
        taken = track_over_search_in_thigh(result, hand_tracked, predicted, shanks(),
                                           track.position, SHANK_REASON)
    if taken.hand.reason in (REASON, SHANK_REASON):
        track.coast(taken.hand.position, stamp_s)
    elif taken.hand.method in _ON_TRACK:
        track.update(taken.hand.position, stamp_s)
    return taken
