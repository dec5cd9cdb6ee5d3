"""The other arm's forearm, kept out of the arm followed through the depth.

An arm the tracker lost is followed from its TRACKED elbow to its end (``arm_following``):
the end is the farthest of the body's points within reach of the elbow, the other arm's
upper arm left out. In arm curl, arm cross and clap the other arm's forearm lies within that
reach too, and the end can be on it. This leaves out the other forearm, a capsule from its
TRACKED elbow to its wrist, from the points the arm is followed through (the hand is still
cut from all of them). The capsule stops at the other wrist: two clasped hands touch each
other, and a capsule on to the other hand would eat into this one (real depth, subjects 1-4,
TRACKED wrists, 7 cm: a TRACKED other hand's capsule too gives +1 INFERRED hand overall but
s2 left a sample lower). An end nearer the other elbow than its own is not this arm's hand
but what lay behind the other forearm (the chest): the arm is then followed as before (sim
two_bodies: without that check three hands 12-13 cm off move to 47 cm)."""

from typing import Optional

import numba
import numpy as np

from kinhand_ros.core.arm_following import ArmEnd, ArmGeometry, follow_arm, near_segment
from kinhand_ros.core.hand_cut import ArmPoints
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.point_buffers import BUFFERS, compact
from kinhand_ros.core.types import BodySkeleton
from kinhand_ros.core.vector3 import norm

# The other arm's forearm is a capsule of this radius from its elbow to its wrist: wider than
# the upper arm's 6 cm, for the joints' own error (real depth, subjects 1-4, TRACKED wrists
# only: 5 cm +0 INFERRED hands, 6 cm -1, 7 cm +3, 8 cm +4, 9 cm +4 but two subject-arms a
# sample lower).
FOREARM_RADIUS_M = 0.08
# Of an INFERRED wrist's forearm only this share from the TRACKED elbow is left out: the
# guess is off most at its far end, where in a clap this hand lies (real depth, subjects
# 1-4, over TRACKED wrists only: the whole forearm +4 INFERRED hands, five lost among them;
# half of it +5, three lost, two of them in a clap; 0.3 of it +1).
INFERRED_SHARE = 0.5
_TRACKED = int(TrackingState.TRACKED)


def other_forearm(skeleton: BodySkeleton, usable: np.ndarray,
                  other: ArmChain) -> Optional[np.ndarray]:
    """The other arm's elbow and wrist, (2, 3), where the elbow is TRACKED and the wrist
    usable; an INFERRED wrist taken ``INFERRED_SHARE`` of the way from the elbow (None: no
    TRACKED elbow or no usable wrist)."""
    if (not usable[other.elbow] or not usable[other.wrist]
            or int(skeleton.states[other.elbow]) != _TRACKED):
        return None
    forearm = np.ascontiguousarray(skeleton.positions[[other.elbow, other.wrist]],
                                   dtype=np.float64)
    if int(skeleton.states[other.wrist]) != _TRACKED:
        forearm[1] = forearm[0] + INFERRED_SHARE * (forearm[1] - forearm[0])
    return forearm


def follow_without_other(arm: ArmPoints, geometry: ArmGeometry, forearm: Optional[np.ndarray],
                         prediction: Optional[np.ndarray], gate_m: float,
                         min_pixels: int) -> Optional[ArmEnd]:
    """``follow_arm`` through ``arm`` without the other forearm's points.

    An end nearer the other elbow (``forearm[0]``) than this arm's elbow is not this arm's
    hand: the arm is then followed through all of ``arm``.
    """
    end = follow_arm(without_other_forearm(arm, forearm), geometry, prediction, gate_m,
                     min_pixels)
    if (forearm is not None and end is not None and norm(end.hand - forearm[0])
            < norm(end.hand - np.asarray(geometry.elbow, dtype=np.float64))):
        return follow_arm(arm, geometry, prediction, gate_m, min_pixels)
    return end


def without_other_forearm(arm: ArmPoints, forearm: Optional[np.ndarray]) -> ArmPoints:
    """``arm`` without its points within ``FOREARM_RADIUS_M`` of the other arm's forearm.

    Args:
        arm: the body's points around the arm followed.
        forearm: (k, 3) the other arm's elbow and wrist (and on), or None (``arm`` kept).

    Returns:
        The points off the other forearm (``arm`` itself where none lies on it).
    """
    if forearm is None or arm.count == 0:
        return arm
    keep = _off_chain(arm.points, forearm, FOREARM_RADIUS_M * FOREARM_RADIUS_M)
    if keep.all():
        return arm
    return ArmPoints(*compact(keep, arm.points, arm.rows, arm.cols, BUFFERS),
                     arm.metres_per_pixel)


@numba.njit(cache=True, nogil=True)
def _off_chain(points: np.ndarray, chain: np.ndarray, radius_sq: float) -> np.ndarray:
    """Where each point lies farther than the radius from every segment of ``chain``."""
    near = np.zeros(points.shape[0], np.bool_)
    for segment in range(chain.shape[0] - 1):
        # The whole segment, its end cap included (no fraction reaches beyond 1).
        near_segment(points, chain[segment], chain[segment + 1], radius_sq, np.inf, near)
    return ~near


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel of this module."""
    arm = ArmPoints(np.zeros((1, 3)), np.zeros(1, np.int64), np.zeros(1, np.int64), 0.001)
    without_other_forearm(arm, np.array([[0.3, 0.0, 1.0], [0.3, 0.25, 1.0]]))
