"""A frozen guess's wrist drawn toward the elbow bend of the nearest recent upper-arm pose.

While the tracker's INFERRED wrist is frozen, the wrist is made from the last TRACKED elbow
bend carried along with the upper arm (``inferred_wrist.unfreeze``): the bend is held while
the upper arm moves on. In a gesture the bend goes with the upper arm's pose: the same
upper-arm direction came with much the same bend a moment before. The TRACKED frames of the
last two seconds (``PoseBends``) are searched for the upper-arm directions nearest this
frame's; the mean of their forearm directions (in the upper-arm frame) is a second bend,
and the frozen wrist is drawn part of the way toward the wrist it gives.

On real depth (UTD-MHAD, subjects 1-4) the 251 wrists left with reason ``frozen_guess``
are 75 mm off the SDK wrist, and their error grows with the frames frozen; the pose bend
alone is farther off (88 mm), but drawn a third of the way toward it they come nearer: the
INFERRED wrist mean falls from 51.2 to 49.7 mm and the INFERRED hands rise from 723 to 731
of 1244, no subject-arm's wrist worse; the matrix's freeze cells' wrists come nearer too
(walk 29.9 -> 28.6 mm, desk_reach 24.6 -> 23.7). The carried bend re-aimed at the arm's
points at the forearm length, the followed arm's wrist and the wrist toward the depth's
nearest hand were all farther off than the wrist they would replace.
"""

from collections import deque
from typing import Optional

import numpy as np

from kinhand_ros.core import kinematics
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.types import BodySkeleton, JointEstimate
from kinhand_ros.core.vector3 import all_finite, blend

# The TRACKED poses remembered: two seconds at 30 Hz.
POSE_FRAMES = 60
# The poses whose upper-arm directions are nearest this frame's, averaged.
_NEAREST = 5
# The share of the way from the frozen wrist toward the pose bend's wrist. Real depth
# (subjects 1-4), INFERRED hands of 1244 / wrist mean mm (main: 723 / 51.2): 0.3 729 / 49.7,
# 0.35 731 / 49.7, 0.4 730 / 49.7 (60 poses, 5 nearest); 90 poses 727 / 49.7, 150 poses
# 729 / 50.3 and 3 nearest 724 / 49.9 (at 0.4) let a subject-arm's wrist get worse.
_POSE_WEIGHT = 0.35
_TRACKED = int(TrackingState.TRACKED)


class PoseBends:
    """The upper-arm directions and forearm directions of an arm's last TRACKED frames."""

    def __init__(self, capacity: int = POSE_FRAMES) -> None:
        """Remember at most ``capacity`` poses (the oldest dropped first)."""
        self._poses: deque = deque(maxlen=capacity)

    def __len__(self) -> int:
        return len(self._poses)

    def add(self, upper_frame: np.ndarray, forearm_local: np.ndarray) -> None:
        """Remember a TRACKED frame's upper-arm frame (its first row, the upper arm's
        direction) and forearm direction in that frame."""
        self._poses.append((np.array(upper_frame[0], dtype=np.float64),
                            np.array(forearm_local, dtype=np.float64)))

    def nearest_bend(self, upper_frame: np.ndarray,
                     count: int = _NEAREST) -> Optional[np.ndarray]:
        """The mean forearm direction (upper-arm frame, unit) of the ``count`` poses whose
        upper-arm directions are nearest ``upper_frame``'s; the earlier pose first on a tie
        (None: no pose remembered, or a degenerate mean)."""
        if not self._poses:
            return None
        directions = np.array([pose[0] for pose in self._poses])
        gaps = np.linalg.norm(directions - upper_frame[0], axis=1)
        nearest = np.argsort(gaps, kind='stable')[:count]
        mean = np.mean([self._poses[index][1] for index in nearest], axis=0)
        return kinematics.unit(mean)


def toward_pose_bend(wrist: JointEstimate, skeleton: BodySkeleton, chain: ArmChain,
                     bends: PoseBends, upper_frame: Optional[np.ndarray],
                     forearm_length: Optional[float], reason: str) -> JointEstimate:
    """A frozen guess's wrist drawn ``_POSE_WEIGHT`` of the way toward the wrist of the
    nearest poses' bend (``PoseBends.nearest_bend``), its method and reason kept.

    Only an estimate with ``reason`` (``inferred_wrist.FROZEN``) is moved, only from a
    TRACKED elbow with a known upper arm and forearm length; else it is returned as it is.
    """
    if (wrist.reason != reason or upper_frame is None or not forearm_length
            or skeleton.states[chain.elbow] != _TRACKED or not all_finite(wrist.position)):
        return wrist
    local = bends.nearest_bend(upper_frame)
    if local is None:
        return wrist
    bent = kinematics.wrist_from_local(skeleton.positions[chain.elbow], upper_frame, local,
                                       forearm_length)
    if bent is None or not all_finite(bent):
        return wrist
    return JointEstimate(blend(wrist.position, bent, 1.0 - _POSE_WEIGHT), wrist.method,
                         wrist.reason)
