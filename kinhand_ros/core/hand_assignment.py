"""The two hands of one body, assigned together after both arms ran.

Each arm's hand is found on its own (``arm_correction``). Where the two hands come together
(clap, arms crossed, hands over the lap) the search of an arm whose hand the tracker lost can
land on the other arm's hand: the two corrected hands then lie on top of each other, the
other arm's hand near its own wrist and this one far beyond its wrist. Measured on real
depth (subjects 1-4, every action): of the INFERRED hands lying within 5 cm of the other
arm's corrected hand, none that hits lies more than 13 cm from its own corrected wrist, and
the 12 lying 15 cm or more from it, the other hand within 12 cm of its wrist, all miss (7 in
clap). Such a hand is the other arm's: it is cut again beyond its own corrected wrist, the
other hand (a ball around it) left out.
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.capsules import Capsule, capsule_table
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import ArmResult, JointEstimate, Method

# Two corrected hands nearer each other than this are one hand taken by both arms.
SHARED_HAND_M = 0.05
# A hand this far from its own corrected wrist is not that arm's hand ...
LOSER_FROM_WRIST_M = 0.15
# ... where the other arm's hand lies within this of the other's corrected wrist.
OWNER_FROM_WRIST_M = 0.12
# The other hand, left out of the new cut: a ball of this radius around it.
OWNER_HAND_RADIUS_M = 0.06
TAKEN_REASON = 'hand_of_other_arm'

_TRACKED = int(TrackingState.TRACKED)
_FOUND = (Method.DEPTH_CENTROID, Method.DEPTH_REFINED)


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
    if len(arms) != 2 or any(arm.hand.method == Method.FAILED or arm.wrist.method
                             == Method.FAILED for arm in arms.values()):
        return None
    left, right = arms[Side.LEFT], arms[Side.RIGHT]
    if not _near(left.hand.position, right.hand.position, SHARED_HAND_M):
        return None
    for side, owner in ((Side.LEFT, right), (Side.RIGHT, left)):
        arm = arms[side]
        if (int(states[ARMS[side].hand]) != _TRACKED and arm.hand.method in _FOUND
                and not _near(arm.hand.position, arm.wrist.position, LOSER_FROM_WRIST_M)
                and _near(owner.hand.position, owner.wrist.position, OWNER_FROM_WRIST_M)):
            return side
    return None


def without_hand(exclude: np.ndarray, hand: np.ndarray) -> np.ndarray:
    """The exclusion table ``exclude`` with a ball of ``OWNER_HAND_RADIUS_M`` around ``hand``."""
    ball = capsule_table((Capsule(hand, hand, OWNER_HAND_RADIUS_M),))
    return np.ascontiguousarray(np.vstack([exclude.reshape(-1, 8), ball]))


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
    owner = arms[Side.RIGHT if side == Side.LEFT else Side.LEFT].hand.position
    cut = cut_at(without_hand(exclude, owner), arm.wrist.position)
    if cut is None or _near(cut.position, owner, SHARED_HAND_M):
        return arm
    return replace(arm, hand=JointEstimate(cut.position, Method.DEPTH_CENTROID, TAKEN_REASON),
                   hand_pixel_count=cut.count)


def _near(a: np.ndarray, b: np.ndarray, limit_m: float) -> bool:
    """Whether two points lie within ``limit_m`` of each other (False where not finite)."""
    gap = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    return bool(np.isfinite(gap).all() and float(gap @ gap) < limit_m * limit_m)
