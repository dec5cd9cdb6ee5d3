"""Two hands held together: each lost hand cut along its carried bend at the wrist.

Where the two hands come together (clap, hands pressed together) the cut beyond the wrist
along the forearm misses the hand: the hand bends at the wrist. Measured on real depth
(subjects 1-4, clap, INFERRED hands whose other reference hand lies within 15 cm: 39
samples, 9 right): the paper's cut beyond the SDK's own wrist along the forearm is right
for 10, along the SDK's wrist-to-hand direction for 30, beyond the corrected wrist along
the SDK's direction for 18; keeping the other hand's pixels (no other-arm exclusion, or the
shared blob's half nearer this wrist) 1-10. The direction, not the wrist nor the other
arm's exclusions, is what misses. The tracker's own INFERRED direction is not used: the
real-depth stream keeps the SDK's direction in its INFERRED joints (wrist and hand moved
toward the hip by one share), and in the matrix, whose tracker does not, it loses
(desk_chest -56 INFERRED hands). The hand's bend of its last all-TRACKED frame, turned with
the forearm (``hand_bend``), is used instead where it lies more than
``hand_bend.MIN_SEARCH_BEND_DEG`` off the forearm (without that the desk cells lose,
desk_chest -18: their hands hang straight).
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.hand_assignment import both_placed, near
from kinhand_ros.core.hand_bend import bent_off_forearm, carried_direction
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.hand_track import MAX_TRACK_AGE_S, HandTrack
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite

# Two corrected hands nearer each other than this are held together (real depth, s1-4:
# INFERRED hands +4, clap +3, every other output unchanged; 10 cm: +7, but the sim scene
# out_of_plane -1 INFERRED sample; 15 cm: +9, out_of_plane -4).
PAIRED_HANDS_M = 0.08
PAIRED_REASON = 'paired_hand_at_bend'

_TRACKED = int(TrackingState.TRACKED)


def bent_direction(track: HandTrack, elbow: np.ndarray, wrist: np.ndarray,
                   stamp_s: float) -> Optional[np.ndarray]:
    """The hand's carried direction at ``wrist`` (None: no bend at most ``MAX_TRACK_AGE_S``
    old, one within ``MIN_SEARCH_BEND_DEG`` of its forearm, or a wrist not finite).

    Args:
        track: the hand's track (its last all-TRACKED bend).
        elbow: (3,) the elbow now.
        wrist: (3,) the corrected wrist now.
        stamp_s: this frame's time.
    """
    bend = track.bend
    if (bend is None or not 0.0 <= stamp_s - bend.stamp_s <= MAX_TRACK_AGE_S
            or not all_finite(wrist) or not bent_off_forearm(bend)):
        return None
    return carried_direction(bend, elbow, wrist)


def paired_hands(arms: dict[Side, ArmResult], skeleton: BodySkeleton,
                 cut_at: dict[Side, Callable[..., Optional[HandCut]]], exclude: np.ndarray,
                 directions: Callable[[Side], Optional[np.ndarray]]) -> dict[Side, ArmResult]:
    """Both arms, each lost hand held to the other cut along its carried bend.

    Args:
        arms: both arms' results (after ``hand_assignment.assign``).
        skeleton: the body's skeleton (the tracker's states).
        cut_at: per side, the paper's hand cut of that arm beyond a wrist, given the
            exclusion table, the wrist and a unit direction.
        exclude: the body parts the hands are not (``capsules.capsule_table``).
        directions: per side, the hand's direction beyond its corrected wrist, or None
            (``bent_direction``).

    Returns:
        ``arms``, a hand not TRACKED whose corrected hand lies within ``PAIRED_HANDS_M`` of
        the other's replaced by the cut beyond its corrected wrist along its direction
        (reason ``PAIRED_REASON``), where there is one.
    """
    if not both_placed(arms):
        return arms
    if not near(arms[Side.LEFT].hand.position, arms[Side.RIGHT].hand.position,
                PAIRED_HANDS_M):
        return arms
    result = dict(arms)
    for side in (Side.LEFT, Side.RIGHT):
        if int(skeleton.states[ARMS[side].hand]) == _TRACKED:
            continue
        direction = directions(side)
        cut = None if direction is None else cut_at[side](exclude, arms[side].wrist.position,
                                                          direction)
        if cut is not None:
            result[side] = replace(arms[side], hand=JointEstimate(
                cut.position, Method.DEPTH_CENTROID, PAIRED_REASON), hand_pixel_count=cut.count)
    return result
