"""The values that enter and leave the core: intrinsics, skeletons, frames and results.

All positions are metres in the depth camera's optical frame (REP-103: x right, y down,
z forward), the frame of the depth image and of ``kinhand_msgs/Skeleton``.
"""

import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Optional

import numpy as np

from kinhand_ros.core.joints import JOINT_COUNT, Side

# Kinect v2 512x424 depth intrinsics (see REFERENCE.md); used until a CameraInfo arrives.
KINECT_V2_FX = 365.456
KINECT_V2_FY = 365.456
KINECT_V2_CX = 254.878
KINECT_V2_CY = 205.395
KINECT_V2_WIDTH = 512
KINECT_V2_HEIGHT = 424


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of the depth image (distortion is not modelled)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def kinect_v2(cls) -> 'Intrinsics':
        """Return the typical Kinect v2 depth intrinsics."""
        return cls(KINECT_V2_FX, KINECT_V2_FY, KINECT_V2_CX, KINECT_V2_CY,
                   KINECT_V2_WIDTH, KINECT_V2_HEIGHT)

    def is_valid(self) -> bool:
        """Return True when the focal lengths are positive and every value is finite."""
        # math.isfinite: np.isfinite's answer for a number, without a ufunc call per value.
        return (math.isfinite(self.fx) and math.isfinite(self.fy) and math.isfinite(self.cx)
                and math.isfinite(self.cy) and self.fx > 0 and self.fy > 0
                and self.width > 0 and self.height > 0)

    def project(self, points: np.ndarray) -> np.ndarray:
        """Project 3D points (..., 3) to pixel coordinates (..., 2) as (u, v) floats.

        Points with z <= 0 give NaN.
        """
        if type(points) is np.ndarray and points.shape == (3,) and points.dtype == np.float64:
            # One point in Python floats: the same double operations in the same order,
            # without the ufuncs' and ``errstate``'s cost (about 25 us a call).
            x, y, z = points.tolist()
            if z > 0:
                return np.array(self.pixel_of(x, y, z))
            return np.array((np.nan, np.nan))
        points = np.asarray(points, dtype=np.float64)
        z = points[..., 2]
        with np.errstate(divide='ignore', invalid='ignore'):
            u = np.where(z > 0, self.fx * points[..., 0] / z + self.cx, np.nan)
            v = np.where(z > 0, self.fy * points[..., 1] / z + self.cy, np.nan)
        return np.stack([u, v], axis=-1)

    def pixel_of(self, x: float, y: float, z: float) -> tuple[float, float]:
        """(u, v) of one point in front of the camera (``z`` > 0), in Python floats: the
        same double operations in the same order as ``project``."""
        return self.fx * x / z + self.cx, self.fy * y / z + self.cy

    def back_project(self, u: np.ndarray, v: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Back-project pixel coordinates with their depth (metres) to 3D points (..., 3)."""
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        z = np.asarray(z, dtype=np.float64)
        return np.stack([(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z], axis=-1)


@dataclass(frozen=True)
class BodySkeleton:
    """One body as reported by the tracker.

    Attributes:
        body_id: the tracker's id, stable while the body stays tracked.
        positions: (25, 3) float64 joint positions in metres, Kinect v2 JointType order.
        states: (25,) uint8 TrackingState per joint.
    """

    body_id: int
    positions: np.ndarray
    states: np.ndarray

    def __post_init__(self) -> None:
        if self.positions.shape != (JOINT_COUNT, 3) or self.states.shape != (JOINT_COUNT,):
            raise ValueError(
                f'skeleton arrays must be (25, 3) and (25,), got {self.positions.shape} '
                f'and {self.states.shape}')


@dataclass(frozen=True)
class Frame:
    """One depth frame with everything the core needs to correct its skeletons.

    Attributes:
        stamp_ns: capture time of the depth frame, nanoseconds.
        depth: (H, W) depth image; 0 or NaN means no reading.
        depth_unit_m: metres per depth unit (0.001 for 16UC1 millimetres, 1.0 for 32FC1).
        intrinsics: the depth image's intrinsics; width and height match ``depth``.
        skeletons: the bodies of this frame.
        body_index: optional (H, W) uint8 Kinect BodyIndexFrame, 255 = no body.
            ``body_index_ids`` maps a body index value to a ``body_id``; when it is None
            the core matches index values to bodies by the skeletons' projections.
    """

    stamp_ns: int
    depth: np.ndarray
    depth_unit_m: float
    intrinsics: Intrinsics
    skeletons: tuple[BodySkeleton, ...]
    body_index: Optional[np.ndarray] = None
    body_index_ids: Optional[dict[int, int]] = None


class Method(IntEnum):
    """How a corrected joint was obtained. Values are shared with kinhand_msgs."""

    PASSED_THROUGH = 0     # the tracker's value, unchanged (it agrees with the evidence)
    DEPTH_CENTROID = 1     # hand: centroid of the segmented hand pixels (eq. 11-12)
    KINEMATICS = 2         # wrist (or hand fallback): forward kinematics with the swing table
    DEPTH_REFINED = 3      # wrist: kinematic estimate snapped onto the arm's depth evidence
    TRACKER_FALLBACK = 4   # nothing better was possible; the tracker's value is passed on
    FAILED = 5             # no sensible output (e.g. no elbow); nothing is published


@dataclass(frozen=True)
class JointEstimate:
    """A corrected joint position with how it was obtained.

    Attributes:
        position: (3,) float64 metres; always finite unless ``method`` is FAILED.
        method: how it was obtained.
        reason: a short machine-readable note, e.g. 'hand_too_few_pixels'; '' when none.
    """

    position: np.ndarray
    method: Method
    reason: str = ''


@dataclass(frozen=True)
class ArmResult:
    """The corrected wrist and hand of one arm of one body."""

    side: Side
    wrist: JointEstimate
    hand: JointEstimate
    swing_table_size: int = 0
    hand_pixel_count: int = 0


@dataclass(frozen=True)
class BodyResult:
    """The corrected joints of one body.

    Attributes:
        body_id: the tracker's id.
        positions: (25, 3) corrected positions; joints that were not corrected are the input.
        states: (25,) tracking states, passed through from the input.
        methods: (25,) uint8 ``Method`` per joint (PASSED_THROUGH where not corrected).
        arms: the per-side results, for sides that could be processed.
    """

    body_id: int
    positions: np.ndarray
    states: np.ndarray
    methods: np.ndarray
    arms: dict[Side, ArmResult] = field(default_factory=dict)


@dataclass(frozen=True)
class FrameResult:
    """Everything the core computed for one frame."""

    stamp_ns: int
    bodies: tuple[BodyResult, ...]
    core_time_s: float = 0.0
