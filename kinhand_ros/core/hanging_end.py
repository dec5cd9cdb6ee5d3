"""A hanging arm's followed end slid inward onto the hip: followed again beside the body.

An arm hanging at the side ends beside the thigh, at the depth of the hip. Followed from
its TRACKED elbow (``arm_following``), its end is the mean of the points farthest from the
elbow within reach: beside the body those are the hand and the hip and thigh just inside
it, at the same depth and as far from the elbow. Their mean slides inward, onto the hip;
the wrist put on the arm toward it slides with it. On real depth (UTD-MHAD, subjects 1-4)
the INFERRED hands of hanging arms so followed ended 6-26 cm nearer the body's axis than
their elbows, 4-41 cm off the reference hand, where the right ones ended within 5 cm of
their elbows' distance from the axis (the reference hands lie 0-7 cm inside it).

Where an end beside the body (not in front of it) below the elbow of an arm whose upper arm
hangs lies more than ``SLID_M`` nearer the body's axis (across the shoulders) than the
elbow, the arm is followed again through its points no more than ``KEEP_M`` inside the
elbow's distance from the axis: the hand beside the thigh, not the thigh.
"""

from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.arm_following import ArmEnd
from kinhand_ros.core.hand_cut import ArmPoints

# An end this much nearer the body's axis (across the shoulders) than its elbow slid inward.
SLID_M = 0.06
# Followed again through the points at most this much nearer the axis than the elbow.
KEEP_M = 0.07
# The upper arm hangs: it points within this of the body's down axis (cosine of 35 degrees).
_HANGING_COS = 0.82
# The end hangs below the elbow: within this of the down axis (cosine of 45 degrees; an arm
# reaching toward the camera, its end as high as its elbow, is not hanging).
_FOREARM_HANGING_COS = 0.7


def _outward(points: np.ndarray, centre: np.ndarray, lateral: np.ndarray,
             sign: float) -> np.ndarray:
    """How far ``points`` lie from the body's axis toward the arm's side, metres."""
    return sign * ((points - centre) @ lateral)


def _hangs(segment: np.ndarray, down: np.ndarray, cosine: float) -> bool:
    """Whether ``segment`` points within the angle of ``cosine`` of ``down``."""
    length = float(np.linalg.norm(segment))
    return length > 0.0 and float(segment @ down) >= cosine * length


def slid_inward(end: Optional[ArmEnd], shoulder: np.ndarray, elbow: np.ndarray,
                centre: np.ndarray, axes: np.ndarray) -> bool:
    """Whether a hanging arm's end beside the body slid inward onto the hip.

    Args:
        end: the followed end, or None.
        shoulder, elbow: (3,) the arm's shoulder and TRACKED elbow.
        centre: (3,) a point on the body's axis (the spine's base).
        axes: (3, 3) the body's axes (``kinematics.body_axes``: lateral, down, forward).

    Returns:
        True where the end is beside the body, the upper arm and the elbow-to-end segment
        hang (within 35 and 45 degrees of the body's down axis), and the end lies more than
        ``SLID_M`` nearer the axis than the elbow.
    """
    if end is None or end.in_front or not np.isfinite(centre).all():
        return False
    lateral, down = axes[0], axes[1]
    if not _hangs(elbow - shoulder, down, _HANGING_COS):
        return False
    if not _hangs(end.hand - elbow, down, _FOREARM_HANGING_COS):
        return False
    sign = 1.0 if float((elbow - centre) @ lateral) >= 0.0 else -1.0
    gap = float(_outward(elbow, centre, lateral, sign) - _outward(end.hand, centre, lateral,
                                                                 sign))
    return gap > SLID_M


def beside_body(arm: ArmPoints, elbow: np.ndarray, centre: np.ndarray,
                axes: np.ndarray) -> ArmPoints:
    """``arm`` without its points more than ``KEEP_M`` nearer the body's axis than the
    elbow (``arm`` itself where none is)."""
    lateral = axes[0]
    sign = 1.0 if float((elbow - centre) @ lateral) >= 0.0 else -1.0
    limit = float(_outward(elbow, centre, lateral, sign)) - KEEP_M
    return arm.kept(_outward(arm.points, centre, lateral, sign) >= limit)


def follow_beside_hip(end: Optional[ArmEnd], arm: ArmPoints, shoulder: np.ndarray,
                      elbow: np.ndarray, centre: np.ndarray, axes: np.ndarray,
                      follow: Callable[[ArmPoints], Optional[ArmEnd]]
                      ) -> tuple[Optional[ArmEnd], ArmPoints]:
    """The end, followed again beside the body where it slid inward onto the hip.

    Args:
        end: the followed end, or None.
        arm: the points it was followed through.
        shoulder, elbow: (3,) the arm's shoulder and TRACKED elbow.
        centre: (3,) a point on the body's axis (the spine's base).
        axes: (3, 3) the body's axes (lateral, down, forward).
        follow: follows the arm through the points given.

    Returns:
        The end and its points; the end followed again beside the body where
        ``slid_inward`` holds and that one is found, beside the body and hanging from the
        elbow, else ``end`` and ``arm`` as they were.
    """
    if not slid_inward(end, shoulder, elbow, centre, axes):
        return end, arm
    beside = beside_body(arm, elbow, centre, axes)
    again = follow(beside) if beside is not arm else None
    if (again is None or again.in_front
            or not _hangs(again.hand - elbow, axes[1], _FOREARM_HANGING_COS)):
        return end, arm
    return again, beside
