"""What the corrector remembers about one arm, and the joint estimates it hands out."""

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from kinhand_ros.core import kinematics
from kinhand_ros.core.hand_track import HandTrack
from kinhand_ros.core.inferred_wrist import WristMemory
from kinhand_ros.core.medians import RecentValues
from kinhand_ros.core.pulled_guess_pair import GuessPair
from kinhand_ros.core.swing_table import SwingHalf, SwingTable
from kinhand_ros.core.types import BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, norm  # noqa: F401 (re-exported)

HAND_OFFSET_RANGE_M = (0.0, 0.25)
# A learned tracker offset larger than this (any axis, metres) is not believed.
TRACKER_OFFSET_LIMIT_M = 0.03
# How many recent values the arm's running medians keep.
_TRACKER_OFFSETS = 60
_TABLE_ERRORS = 60
_FAILED = Method.FAILED
# The native float64 dtype (a singleton: an identity test is cheaper than ``==``).
_FLOAT64 = np.dtype(np.float64)


@dataclass
class ArmState:
    """What the corrector remembers about one arm of one body."""

    table: SwingTable
    forearm: kinematics.ForearmLengthEstimator
    hand_offsets: RecentValues = field(default_factory=lambda: RecentValues(120))
    # Depth centroid minus TRACKED tracker hand: the tracker's hand joint lies inside the
    # hand, behind its visible surface, so the two differ by a steady offset.
    tracker_offsets: RecentValues = field(
        default_factory=lambda: RecentValues(_TRACKER_OFFSETS, 3))
    # Hand pixel count times depth squared (a size that does not change with distance) of
    # segments that agreed with a TRACKED hand: how much hand a full segment holds.
    hand_sizes: RecentValues = field(default_factory=lambda: RecentValues(_TRACKER_OFFSETS))
    previous_alpha: Optional[float] = None
    alpha_rate: float = 0.0
    half: SwingHalf = SwingHalf.FORWARD
    # Full-resolution pixels per pixel of the grid the body is worked on (density.py): the
    # learned hand sizes count full-resolution pixels, whatever the decimation.
    pixel_area: int = 1
    track: HandTrack = field(default_factory=HandTrack)
    # How far the swing table's wrist was from the TRACKED wrist, on TRACKED frames.
    table_errors: RecentValues = field(default_factory=lambda: RecentValues(_TABLE_ERRORS))
    # The hand cut beyond the wrist minus the TRACKED hand joint, in the arm's frame.
    tracker_gaps: RecentValues = field(
        default_factory=lambda: RecentValues(_TRACKER_OFFSETS, 3))
    # TRACKED frames seen with a TRACKED wrist (paces the hand cuts of ``hand_fusion``).
    tracked_frames: int = 0
    # The last TRACKED elbow bend and the tracker's last wrist (``inferred_wrist``).
    wrist_memory: WristMemory = field(default_factory=WristMemory)
    # Whether the tracker's hand joint is shown to be another point than the visible hand
    # centre (``hand_fusion``: set and released by its steady gap, with hysteresis).
    hand_off_centre: bool = False
    # The tracker's last hand-minus-wrist guess offset (``pulled_hand_direction``'s gate).
    guess_pair: GuessPair = field(default_factory=GuessPair)

    def to_dict(self) -> dict:
        """What is kept across restarts, as plain values."""
        return {'table': self.table.to_dict(), 'forearm': self.forearm.to_dict(),
                'hand_offsets': [float(v) for v in self.hand_offsets],
                'tracker_offsets': [[float(v) for v in offset]
                                    for offset in self.tracker_offsets]}

    def load_dict(self, saved: dict) -> None:
        """Restore ``to_dict`` output; malformed or implausible values are skipped."""
        self.table.load_dict(saved.get('table') or {})
        self.forearm.load_dict(saved.get('forearm') or {})
        for value in _values(saved.get('hand_offsets'), 1):
            if HAND_OFFSET_RANGE_M[0] <= value[0] <= HAND_OFFSET_RANGE_M[1]:
                self.hand_offsets.append(float(value[0]))
        for offset in _values(saved.get('tracker_offsets'), 3):
            if np.all(np.abs(offset) <= TRACKER_OFFSET_LIMIT_M):
                self.tracker_offsets.append(offset)


def _values(saved: object, size: int) -> list[np.ndarray]:
    """The finite entries of ``size`` numbers in a saved list; malformed ones are skipped."""
    kept = []
    for item in saved if isinstance(saved, list) else []:
        try:
            value = np.asarray(item, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            continue
        if value.size == size and all_finite(value):
            kept.append(value)
    return kept


def estimate(position: Optional[np.ndarray], method: Method, reason: str = '') -> JointEstimate:
    """A joint estimate; a missing or non-finite position gives a FAILED one."""
    if position is not None and method != _FAILED:
        if type(position) is np.ndarray and position.dtype is _FLOAT64:
            position = position.copy()          # what np.array makes of it, cheaper
        else:
            position = np.array(position, dtype=np.float64)
        if all_finite(position):
            return JointEstimate(position, method, reason)
    return JointEstimate(np.full(3, np.nan), Method.FAILED, reason or 'not_finite')


def tracker_estimate(skeleton: BodySkeleton, joint: int, usable: np.ndarray,
                     reason: str) -> JointEstimate:
    """The tracker's own joint, passed on with ``reason`` (FAILED when it is unusable)."""
    if usable[joint]:
        return estimate(skeleton.positions[joint], Method.TRACKER_FALLBACK, reason)
    return JointEstimate(np.full(3, np.nan), Method.FAILED, reason or 'joint_not_usable')


def arm_offset_frame(axis: np.ndarray) -> np.ndarray:
    """(3, 3) rows: the arm's direction, across it in the image, and the third axis.

    The second row is perpendicular to the arm and the camera's viewing direction, the
    third completes a right-handed frame; an arm pointing at the camera takes the image's
    y instead of the viewing direction. ``axis`` is a unit vector.
    """
    x, y, z = np.asarray(axis, dtype=np.float64).reshape(3).tolist()
    across = (-y, x, 0.0)                       # the viewing direction (0, 0, 1) x axis
    if across[0] ** 2 + across[1] ** 2 < 1e-6:
        across = (z, 0.0, -x)                   # the image's y (0, 1, 0) x axis
    length = math.sqrt(across[0] ** 2 + across[1] ** 2 + across[2] ** 2)
    a, b, c = across[0] / length, across[1] / length, across[2] / length
    return np.array([[x, y, z], [a, b, c], [y * c - z * b, z * a - x * c, x * b - y * a]])
