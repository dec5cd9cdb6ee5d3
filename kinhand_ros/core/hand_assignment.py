"""The two hands of one body, assigned together after both arms ran.

Each arm's hand is found on its own (``arm_correction``). Where the two hands come together
(clap, arms crossed, hands over the lap) the search of an arm whose hand the tracker lost can
land on the other arm's hand: the two corrected hands then lie on top of each other, the
other arm's hand near its own wrist and this one far beyond its wrist. Measured on real
depth (subjects 1-4, every action): of the INFERRED hands lying within 5 cm of the other
arm's corrected hand, none that hits lies more than 13 cm from its own corrected wrist, and
the 11 lying 15 cm or more from it, the other hand within 12 cm of its wrist, all miss (7 in
clap). Such a hand is the other arm's: it is cut again beyond its own corrected wrist, the
other hand (a ball around it) left out. On real depth this moves 6 clap hands, misses before
and after (their corrected wrists lie 10-14 cm from the SDK's; the other 5 find no cut); in
the matrix desk_cross gains 5 INFERRED hands (all 5 such hands right) and desk_chest 2.

Where both hands are lost and lie on top of each other, each near its own wrist, both
searches took the one blob of two hands lying together (desk_cross: hands 7-11 cm apart
over the lap, both corrected hands within 1-3 cm of each other and 4-8 cm off, their
corrected wrists 1-4 cm off): each hand is then cut beyond its own corrected wrist, the
other hand's line (``PAIR_LINE_M`` beyond the other wrist along its forearm, within
``PAIR_LINE_RADIUS_M``) left out (matrix: desk_cross INFERRED hands +7 samples, desk_chest
+4; the cut alone, without leaving out the line, +2 in desk_cross). The two cuts still lean
2-4 cm toward each other; each is then cut once more without what lies on the other hand's
side of a plane between them (``SPLIT_PLANE_M``; desk_cross +5, desk_chest +1, real depth
unchanged). The second cut keeps only a thin layer behind the hand's depth
(``SPLIT_BEHIND_M``): the body the hands lie on is left out (desk_cross +5, real unchanged).
Two searches that crossed over, each 15 cm or more beyond its own wrist and nearer the other
wrist (desk_cross: forearms toward the camera, the searches 8 cm apart), are split alike
(desk_cross +2; without the 15 cm, a real clap hand of s1 is lost).
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.capsules import Capsule, with_capsule
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, norm

# Two corrected hands nearer each other than this are one hand taken by both arms.
SHARED_HAND_M = 0.05
# A hand this far from its own corrected wrist is not that arm's hand ...
LOSER_FROM_WRIST_M = 0.15
# ... where the other arm's hand lies within this of the other's corrected wrist.
OWNER_FROM_WRIST_M = 0.12
# The other hand, left out of the new cut: a ball of this radius around it.
OWNER_HAND_RADIUS_M = 0.06
TAKEN_REASON = 'hand_of_other_arm'
# Two lost hands on one blob: the other hand's line, from its wrist this far along its forearm
# and this wide, is left out of each hand's cut (matrix, desk_cross INFERRED hands of 210:
# radius 2 cm 183, 3 cm 184, 4 cm 181, 5 cm 178; 3 cm and 10 or 20 cm long 183-184).
PAIR_LINE_M = 0.15
PAIR_LINE_RADIUS_M = 0.03
# Two lost hands nearer each other than this are one blob taken by both searches (matrix
# desk_cross: arms unfolding, the two searches 5.9 cm apart, each on the other's hand;
# INFERRED hands of 210: 5 cm 192, 6 cm 194, desk_chest 176 either way; 7 cm, with
# SHARED_HAND_M raised alike, 193 and desk_chest 175; real depth s1-4 the same at 6 cm).
PAIR_HAND_M = 0.06
# Both hands so cut, each is cut again without the other hand's side: what lies beyond a plane
# this far beyond the two first cuts' midpoint, toward the other, square to the line between
# them (the first cuts still lean 2-4 cm toward each other). Matrix desk_cross INFERRED hands
# of 210: at the midpoint 190, 1 cm beyond 191, 2-3 cm 192, 4 cm 193, 5 cm 188, 7 cm 184;
# desk_chest 175 -> 176 from 0 to 4 cm. The plane is a ball's surface, its radius this large.
SPLIT_PLANE_M = 0.03
SPLIT_BALL_M = 0.5
# Two hands lying together lie on the body (crossed on the chest, on the other arm): the
# seed's depth beyond the wrist is often the body's under the hand (3-4 cm behind the hand's
# surface), and the band's rear half takes the body. The second cut keeps points at most this
# far behind the seed's depth (the band's front half stays). Matrix desk_cross INFERRED hands
# of 210: even band (6 cm) 189, 3 cm 194, 2 cm 195 but a real clap hand (s1 right) lost.
SPLIT_BEHIND_M = 0.03
SPLIT_REASON = 'hands_split'

_TRACKED = int(TrackingState.TRACKED)
_FOUND = (Method.DEPTH_CENTROID, Method.DEPTH_REFINED)
_FAILED = Method.FAILED


def taken_hand(arms: dict[Side, ArmResult], states: np.ndarray) -> Optional[Side]:
    """The side whose lost hand lies on the other arm's hand (None: no such side).

    Args:
        arms: both arms' results (their wrists the corrected ones).
        states: (25,) the tracker's joint states.

    Returns:
        The side whose hand is not TRACKED, was found in the depth, lies within
        ``SHARED_HAND_M`` of the other side's hand and ``LOSER_FROM_WRIST_M`` or more beyond
        its own corrected wrist, while the other hand lies within ``OWNER_FROM_WRIST_M`` of
        the other corrected wrist.
    """
    if not both_placed(arms):
        return None
    left, right = arms[Side.LEFT], arms[Side.RIGHT]
    if not near(left.hand.position, right.hand.position, SHARED_HAND_M):
        return None
    for side, owner in ((Side.LEFT, right), (Side.RIGHT, left)):
        arm = arms[side]
        if (int(states[ARMS[side].hand]) != _TRACKED and arm.hand.method in _FOUND
                and not near(arm.hand.position, arm.wrist.position, LOSER_FROM_WRIST_M)
                and near(owner.hand.position, owner.wrist.position, OWNER_FROM_WRIST_M)):
            return side
    return None


def without_hand(exclude: np.ndarray, hand: np.ndarray) -> np.ndarray:
    """The exclusion table ``exclude`` with a ball of ``OWNER_HAND_RADIUS_M`` around ``hand``."""
    return with_capsule(exclude, Capsule(hand, hand, OWNER_HAND_RADIUS_M))


def reassigned(arms: dict[Side, ArmResult], side: Side,
               cut_at: Callable[[np.ndarray, np.ndarray], Optional[HandCut]],
               exclude: np.ndarray) -> ArmResult:
    """The arm of ``side`` with its hand cut again beyond its corrected wrist.

    Args:
        arms: both arms' results.
        side: the side whose hand lies on the other's (``taken_hand``).
        cut_at: the paper's hand cut of this arm beyond a wrist along its forearm, given the
            exclusion table and the wrist.
        exclude: the body parts the hand is not (``capsules.capsule_table``).

    Returns:
        The arm's result, its hand the new cut (reason ``TAKEN_REASON``); unchanged where
        there is none or it lies on the other hand again.
    """
    arm = arms[side]
    owner = arms[side.other].hand.position
    cut = cut_at(without_hand(exclude, owner), arm.wrist.position)
    if cut is None or near(cut.position, owner, SHARED_HAND_M):
        return arm
    return replace(arm, hand=JointEstimate(cut.position, Method.DEPTH_CENTROID, TAKEN_REASON),
                   hand_pixel_count=cut.count)


def both_placed(arms: dict[Side, ArmResult]) -> bool:
    """Whether ``arms`` holds both sides, none of their wrists and hands FAILED."""
    if len(arms) != 2:
        return False
    for arm in arms.values():      # a loop, not any() over a generator: it runs every frame
        if arm.hand.method == _FAILED or arm.wrist.method == _FAILED:
            return False
    return True


def near(a: np.ndarray, b: np.ndarray, limit_m: float) -> bool:
    """Whether two points lie within ``limit_m`` of each other (False where not finite)."""
    gap = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    return bool(all_finite(gap) and float(gap @ gap) < limit_m * limit_m)


def shared_pair(arms: dict[Side, ArmResult], states: np.ndarray) -> bool:
    """Whether both hands are not TRACKED, were found in the depth and lie within
    ``PAIR_HAND_M`` of each other, or the two searches crossed over (``swapped``).

    Args:
        arms: both arms' results.
        states: (25,) the tracker's joint states.
    """
    if len(arms) != 2:
        return False
    for side, arm in arms.items():
        if (arm.hand.method not in _FOUND or arm.wrist.method == _FAILED
                or int(states[ARMS[side].hand]) == _TRACKED):
            return False
    left, right = arms[Side.LEFT], arms[Side.RIGHT]
    return (near(left.hand.position, right.hand.position, PAIR_HAND_M)
            or swapped(left.hand.position, right.hand.position, left.wrist.position,
                       right.wrist.position))


def swapped(left_hand: np.ndarray, right_hand: np.ndarray, left_wrist: np.ndarray,
            right_wrist: np.ndarray) -> bool:
    """Whether each hand lies ``LOSER_FROM_WRIST_M`` or more from its own wrist and nearer
    the other arm's wrist (the two searches crossed over, each on the other's hand); False
    where any point is not finite."""
    lh, rh = np.asarray(left_hand, np.float64), np.asarray(right_hand, np.float64)
    lw, rw = np.asarray(left_wrist, np.float64), np.asarray(right_wrist, np.float64)
    if not (all_finite(lh) and all_finite(rh) and all_finite(lw) and all_finite(rw)):
        return False
    own = (norm(lh - lw), norm(rh - rw))      # np.linalg.norm's arithmetic
    return bool(min(own) >= LOSER_FROM_WRIST_M and norm(lh - rw) < own[0]
                and norm(rh - lw) < own[1])


def split_pair(arms: dict[Side, ArmResult], positions: np.ndarray,
               cut_at: dict[Side, Callable[[np.ndarray, np.ndarray], Optional[HandCut]]],
               exclude: np.ndarray) -> dict[Side, ArmResult]:
    """Both arms, each hand cut beyond its own corrected wrist, the other hand's line left out.

    Args:
        arms: both arms' results (``shared_pair``).
        positions: (25, 3) the tracker's joints (the elbows).
        cut_at: per side, the paper's hand cut of that arm beyond a wrist along its forearm,
            given the exclusion table and the wrist.
        exclude: the body parts the hands are not (``capsules.capsule_table``).

    Returns:
        Both arms, a hand replaced by its cut (reason ``SPLIT_REASON``) where there is one.
    """
    result = dict(arms)
    for side in (Side.LEFT, Side.RIGHT):
        other = side.other
        wrist = arms[other].wrist.position
        axis = wrist - positions[ARMS[other].elbow]
        length = float(np.sqrt(axis @ axis))
        if not np.isfinite(length) or length < 1e-6:
            continue
        table = with_capsule(exclude, Capsule(wrist, wrist + PAIR_LINE_M * axis / length,
                                              PAIR_LINE_RADIUS_M))
        cut = cut_at[side](table, arms[side].wrist.position)
        if cut is not None:
            result[side] = replace(arms[side], hand=JointEstimate(
                cut.position, Method.DEPTH_CENTROID, SPLIT_REASON), hand_pixel_count=cut.count)
    if all(result[side].hand.reason == SPLIT_REASON for side in (Side.LEFT, Side.RIGHT)):
        first = {side: result[side].hand.position for side in (Side.LEFT, Side.RIGHT)}
        result = {side: _halved(result, side, first, cut_at[side], exclude)
                  for side in (Side.LEFT, Side.RIGHT)}
    return result


def _halved(arms: dict[Side, ArmResult], side: Side, first: dict[Side, np.ndarray],
            cut_at: Callable[[np.ndarray, np.ndarray], Optional[HandCut]],
            exclude: np.ndarray) -> ArmResult:
    """The arm of ``side`` cut again without the other hand's side of the two first cuts.

    What lies beyond a plane square to the line from this hand's first cut to the other's,
    ``SPLIT_PLANE_M`` beyond their midpoint toward the other, is left out (a ball of
    ``SPLIT_BALL_M`` radius whose surface passes through that point).
    """
    other = side.other
    gap = first[other] - first[side]
    length = float(np.sqrt(gap @ gap))
    if not np.isfinite(length) or length < 1e-6:
        return arms[side]
    toward = gap / length
    centre = 0.5 * (first[side] + first[other]) + (SPLIT_PLANE_M + SPLIT_BALL_M) * toward
    cut = cut_at(with_capsule(exclude, Capsule(centre, centre, SPLIT_BALL_M)),
                 arms[side].wrist.position, behind_m=SPLIT_BEHIND_M)
    if cut is None:
        return arms[side]
    return replace(arms[side], hand=JointEstimate(cut.position, Method.DEPTH_CENTROID,
                                                  SPLIT_REASON), hand_pixel_count=cut.count)


def assign(arms: dict[Side, ArmResult], skeleton: BodySkeleton,
           cut_at: dict[Side, Callable[[np.ndarray, np.ndarray], Optional[HandCut]]],
           exclude: np.ndarray) -> dict[Side, ArmResult]:
    """Both arms of one body after the two hands were assigned together.

    Args:
        arms: both arms' results, each found on its own.
        skeleton: the body's skeleton.
        cut_at: per side, the paper's hand cut of that arm beyond a wrist along its forearm,
            given the exclusion table and the wrist.
        exclude: the body parts the hands are not (``capsules.capsule_table``).

    Returns:
        ``arms``, a hand on the other arm's hand cut again (``taken_hand``), or two lost
        hands on one blob split (``shared_pair``); ``arms`` itself where neither holds.
    """
    taken = taken_hand(arms, skeleton.states)
    if taken is not None:
        return {**arms, taken: reassigned(arms, taken, cut_at[taken], exclude)}
    if shared_pair(arms, skeleton.states):
        return split_pair(arms, skeleton.positions, cut_at, exclude)
    return arms
