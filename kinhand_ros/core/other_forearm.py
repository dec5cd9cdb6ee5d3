"""A lost hand found on the other arm's forearm, near that forearm's wrist, is cut again.

Arms crossed over the lap unfold: the forearms point at the camera, both hands lie in front
of their wrists and pass each other. The search of a lost hand then lands on the other arm's
forearm just behind its wrist, at its own wrist's depth, 10-15 cm behind the hand (matrix
desk_cross). Measured on the matrix's sitting desk cells (desk_cross, desk_face,
desk_chest): of the INFERRED hands lying within ``ON_FOREARM_M`` of the other arm's forearm
(the tracker's elbow to the corrected wrist), in the forearm's wrist half, every one misses;
the nearest that hits lies 4.6 cm from it. A hand beyond the other wrist is not asked about: in
a real clap (UTD-MHAD s1) a hand 2 cm from the other wrist, 1.5 cm beyond it, was right. Such a
hand is cut again beyond its own corrected wrist, the other forearm and its hand's line (a
capsule of ``FOREARM_RADIUS_M``, to ``BEYOND_WRIST_M`` beyond the other wrist) left out.
Measured: matrix desk_cross INFERRED hands 187 -> 189 of 210, every other cell, real depth
s1-4 and the sim scenes unchanged. Left: where this arm's own corrected wrist lies on the other
forearm too (desk_cross, 4-7 cm off), the new cut lands 10-15 cm behind the hand all the same.
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.capsules import Capsule, with_capsule
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import ArmResult, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, segment_gap

# A hand nearer the other arm's forearm than this lies on it ...
ON_FOREARM_M = 0.04
# ... where it lies this far or more along that forearm, elbow to wrist, and not beyond the
# wrist (real depth s1 clap: a hand 2 cm from the other wrist, 1.5 cm beyond it, was right).
WRIST_PART = 0.5
# The other forearm, on to its hand's line beyond its wrist, left out of the new cut: a
# capsule this wide, running this far beyond the wrist (matrix desk_cross INFERRED hands of
# 210: 0.03 wide, 0.15 beyond 189; 0.04 and 0.15 188; 0.03 and 0.08 188; the forearm alone,
# 0.04 wide, 187, as without the step).
FOREARM_RADIUS_M = 0.03
BEYOND_WRIST_M = 0.15
FOREARM_REASON = 'hand_off_other_forearm'

_TRACKED = int(TrackingState.TRACKED)
_FOUND = (Method.DEPTH_CENTROID, Method.DEPTH_REFINED)


def forearm_gap(point: np.ndarray, elbow: np.ndarray, wrist: np.ndarray
                ) -> tuple[float, float]:
    """The distance of ``point`` from the segment elbow-wrist, and where it lies along the
    forearm's line (0 the elbow, 1 the wrist, above 1 beyond the wrist); (inf, 0) where not
    finite or degenerate."""
    axis = np.asarray(wrist, np.float64) - elbow
    length2 = float(axis @ axis)
    if not (all_finite(point) and all_finite(axis)) or length2 < 1e-12:
        return float('inf'), 0.0
    return segment_gap(point, elbow, axis, length2)


def on_other_forearm(arms: dict[Side, ArmResult], positions: np.ndarray,
                     states: np.ndarray, side: Side) -> bool:
    """Whether the lost hand of ``side`` lies on the other arm's forearm, near its wrist and
    behind it (beyond the other wrist it may lie on the other hand: a clap).

    Args:
        arms: both arms' results (their wrists the corrected ones).
        positions: (25, 3) the tracker's joints (the elbows).
        states: (25,) the tracker's joint states.
        side: the arm whose hand is asked about.
    """
    arm, other = arms.get(side), arms.get(side.other)
    if (arm is None or other is None or other.wrist.method == Method.FAILED
            or arm.hand.method not in _FOUND or int(states[ARMS[side].hand]) == _TRACKED):
        return False
    gap, along = forearm_gap(arm.hand.position, positions[ARMS[side.other].elbow],
                             other.wrist.position)
    return gap < ON_FOREARM_M and WRIST_PART <= along < 1.0


def off_other_forearm(arms: dict[Side, ArmResult], positions: np.ndarray, states: np.ndarray,
                      cut_at: dict[Side, Callable[[np.ndarray, np.ndarray], Optional[HandCut]]],
                      exclude: np.ndarray) -> dict[Side, ArmResult]:
    """Both arms, a lost hand lying on the other forearm cut again without that forearm.

    Args:
        arms: both arms' results.
        positions: (25, 3) the tracker's joints (the elbows).
        states: (25,) the tracker's joint states.
        cut_at: per side, the paper's hand cut of that arm beyond a wrist along its forearm,
            given the exclusion table and the wrist.
        exclude: the body parts the hands are not (``capsules.capsule_table``).

    Returns:
        ``arms``, such a hand replaced by its new cut (reason ``FOREARM_REASON``) where there
        is one; ``arms`` itself where no hand lies on the other forearm.
    """
    sides = [side for side in (Side.LEFT, Side.RIGHT)
             if on_other_forearm(arms, positions, states, side)]
    if not sides:
        return arms
    result = dict(arms)
    for side in sides:
        other = side.other
        elbow, wrist = positions[ARMS[other].elbow], arms[other].wrist.position
        axis = wrist - elbow
        end = wrist + BEYOND_WRIST_M * axis / float(np.sqrt(axis @ axis))
        table = with_capsule(exclude, Capsule(elbow, end, FOREARM_RADIUS_M))
        cut = cut_at[side](table, arms[side].wrist.position)
        if cut is not None:
            result[side] = replace(arms[side], hand=JointEstimate(
                cut.position, Method.DEPTH_CENTROID, FOREARM_REASON),
                hand_pixel_count=cut.count)
    return result
