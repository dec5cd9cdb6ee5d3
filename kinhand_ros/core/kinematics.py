"""Step 3 of the paper: the wrist by forward kinematics (eq. 8-10) and its 3D generalisation.

The paper works in the Y-Z plane of the Kinect's camera space (Y up). The core works in the
depth camera's optical frame (y down, z forward), so eq. 8-10 read here as

    W(x) = E(x),   W(y) = E(y) + cos(beta - alpha) L,   W(z) = E(z) + sin(beta - alpha) L,

with alpha the upper-arm angle from the downward vertical, positive toward the camera (-z),
and beta the forearm angle relative to the upper arm, so that beta - alpha is the forearm's
own angle from the downward vertical toward +z (a straight arm has beta = 0).

Beyond the paper's plane, the forearm's direction is expressed in a frame attached to the
upper arm (``upper_arm_frame``): the same local direction gives the same elbow bend whatever
plane the arm swings in.
"""

import math
from typing import Optional

import numba
import numpy as np

from kinhand_ros.core import vector3
from kinhand_ros.core.joints import Joint
from kinhand_ros.core.medians import RecentValues

_SHOULDER_LEFT, _SHOULDER_RIGHT = int(Joint.SHOULDER_LEFT), int(Joint.SHOULDER_RIGHT)
_SPINE_BASE, _SPINE_SHOULDER = int(Joint.SPINE_BASE), int(Joint.SPINE_SHOULDER)
# A forearm length sample outside this range (metres) is a tracking error, not an arm.
FOREARM_PLAUSIBLE_M = (0.12, 0.45)
# The forearm length is trusted to move an INFERRED wrist once learned from this many TRACKED
# frames (a second at 30 Hz): a length from a few frames moved good guesses of a body seen
# late.
TRUSTED_LENGTH_SAMPLES = 30


def unit(vector: np.ndarray) -> Optional[np.ndarray]:
    """Return ``vector`` scaled to length 1, or None when it is degenerate or not finite."""
    vector = np.ascontiguousarray(vector, dtype=np.float64)
    if vector.shape != (3,):
        found, direction = vector3.unit(vector)
        return direction if found else None
    direction = np.empty(3)
    return direction if vector3.unit_into(vector, direction) else None


def paper_wrist(elbow: np.ndarray, alpha: float, beta: float,
                forearm_length: float) -> np.ndarray:
    """The wrist by the paper's eq. 8-10, in the optical frame.

    Args:
        elbow: (3,) elbow position E, metres.
        alpha: upper-arm angle (radians) from the downward vertical, positive toward -z.
        beta: forearm angle (radians) relative to the upper arm.
        forearm_length: L, metres.

    Returns:
        (3,) wrist position W.
    """
    swing = beta - alpha
    return np.array([elbow[0],
                     elbow[1] + np.cos(swing) * forearm_length,
                     elbow[2] + np.sin(swing) * forearm_length])


def paper_upper_arm_angle(shoulder: np.ndarray, elbow: np.ndarray) -> float:
    """Alpha of the paper: the upper arm's angle in the Y-Z plane (radians).

    Zero when the upper arm hangs straight down, positive when it swings toward the camera.
    """
    # Python floats: numpy's elementwise differences, without building the array.
    _, shoulder_y, shoulder_z = shoulder.tolist()
    _, elbow_y, elbow_z = elbow.tolist()
    return float(np.arctan2(-(elbow_z - shoulder_z), elbow_y - shoulder_y))


def paper_forearm_angle(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray) -> float:
    """Beta of the paper: the forearm's angle relative to the upper arm in the Y-Z plane."""
    _, elbow_y, elbow_z = elbow.tolist()
    _, wrist_y, wrist_z = wrist.tolist()
    swing = float(np.arctan2(wrist_z - elbow_z, wrist_y - elbow_y))
    return swing + paper_upper_arm_angle(shoulder, elbow)


def body_axes(positions: np.ndarray) -> np.ndarray:
    """The body's own axes from its skeleton: rows lateral, down and forward.

    Lateral points from the right shoulder to the left one, down from the spine's top to its
    base, forward out of the chest. For a person facing the camera upright these are the
    optical x, y and -z axes; degenerate joints fall back to those.

    Args:
        positions: (25, 3) joint positions.

    Returns:
        (3, 3) orthonormal rows (lateral, down, forward).
    """
    axes = np.empty((3, 3))
    _body_axes_into(np.ascontiguousarray(positions, dtype=np.float64), axes)
    return axes


@numba.njit(cache=True, nogil=True)
def _body_axes_into(positions: np.ndarray, axes: np.ndarray) -> None:
    found, lateral = vector3.unit(positions[_SHOULDER_LEFT] - positions[_SHOULDER_RIGHT])
    if not found:
        lateral = np.array([1.0, 0.0, 0.0])
    down = positions[_SPINE_BASE] - positions[_SPINE_SHOULDER]
    found = False
    if np.isfinite(down[0]) and np.isfinite(down[1]) and np.isfinite(down[2]):
        found, down = vector3.unit(down - vector3.dot(down, lateral) * lateral)
    if not found:
        found, down = vector3.unit(np.array([0.0, 1.0, 0.0]) - lateral[1] * lateral)
        if not found:
            down = np.array([0.0, 0.0, 1.0])
    axes[0] = lateral
    axes[1] = down
    axes[2] = vector3.cross(down, lateral)


def upper_arm_angle(shoulder: np.ndarray, elbow: np.ndarray, axes: np.ndarray) -> float:
    """Alpha generalised: the upper arm's angle in the body's sagittal plane (radians).

    Equals ``paper_upper_arm_angle`` for a person facing the camera upright.
    """
    forward, down = _upper_arm_components(np.asarray(shoulder, dtype=np.float64),
                                          np.asarray(elbow, dtype=np.float64), axes)
    # numpy's arctan2, not libm's: they differ in the last bit.
    return float(np.arctan2(forward, down))


@numba.njit(cache=True, nogil=True)
def _upper_arm_components(shoulder: np.ndarray, elbow: np.ndarray,
                          axes: np.ndarray) -> tuple[float, float]:
    upper = elbow - shoulder
    return vector3.dot(upper, axes[2]), vector3.dot(upper, axes[1])


def upper_arm_frame(shoulder: np.ndarray, elbow: np.ndarray,
                    axes: np.ndarray) -> Optional[np.ndarray]:
    """An orthonormal frame attached to the upper arm.

    Rows: along the upper arm (shoulder to elbow), the body's lateral axis made orthogonal
    to it, and their cross product. None when the upper arm is degenerate.
    """
    return upper_arm(shoulder, elbow, axes)[0]


def upper_arm(shoulder: np.ndarray, elbow: np.ndarray,
              axes: np.ndarray) -> tuple[Optional[np.ndarray], float]:
    """``upper_arm_frame`` and ``upper_arm_angle`` of one upper arm, in one compiled call."""
    frame = np.empty((3, 3))
    found, forward, down = _upper_arm_into(np.asarray(shoulder, dtype=np.float64),
                                           np.asarray(elbow, dtype=np.float64), axes, frame)
    # numpy's arctan2, not libm's: they differ in the last bit.
    return (frame if found else None), float(np.arctan2(forward, down))


@numba.njit(cache=True, nogil=True)
def _upper_arm_into(shoulder: np.ndarray, elbow: np.ndarray, axes: np.ndarray,
                    frame: np.ndarray) -> tuple[bool, float, float]:
    """The upper-arm frame into ``frame`` (False: degenerate), and ``_upper_arm_components``.

    Returns no array: numba's boxing of a returned array costs more than the call.
    """
    forward, down = _upper_arm_components(shoulder, elbow, axes)
    found, along = vector3.unit(elbow - shoulder)
    if not found:
        return False, forward, down
    found, side = vector3.unit(axes[0] - vector3.dot(axes[0], along) * along)
    if not found:
        found, side = vector3.unit(axes[2] - vector3.dot(axes[2], along) * along)
        if not found:
            return False, forward, down
    frame[0] = along
    frame[1] = side
    frame[2] = vector3.cross(along, side)
    return True, forward, down


def forearm_local(frame: np.ndarray, elbow: np.ndarray, wrist: np.ndarray) -> Optional[np.ndarray]:
    """The forearm's unit direction expressed in the upper-arm frame."""
    direction = unit(wrist - elbow)
    if direction is None:
        return None
    return frame @ direction


def wrist_from_local(elbow: np.ndarray, frame: np.ndarray, local: np.ndarray,
                     forearm_length: float) -> Optional[np.ndarray]:
    """Forward kinematics in 3D: the wrist from the elbow, the upper-arm frame and a local
    forearm direction (the generalisation of eq. 8-10 to any swing plane)."""
    wrist = np.empty(3)
    found = _wrist_from_local(np.asarray(elbow, dtype=np.float64),
                              np.asarray(frame, dtype=np.float64),
                              np.asarray(local, dtype=np.float64), float(forearm_length), wrist)
    return wrist if found else None


@numba.njit(cache=True, nogil=True)
def _wrist_from_local(elbow: np.ndarray, frame: np.ndarray, local: np.ndarray,
                      forearm_length: float, wrist: np.ndarray) -> bool:
    """``elbow + forearm_length * unit(frame.T @ local)`` into ``wrist`` (False: degenerate).

    numpy's ``frame.T @ local`` of a (3, 3) frame is the plain sum of products down each
    column (no fused rounding); the rest is ``unit``'s and numpy's elementwise arithmetic.
    """
    rotated = np.empty(3)
    for column in range(3):
        rotated[column] = (frame[0, column] * local[0] + frame[1, column] * local[1]
                           + frame[2, column] * local[2])
    norm = math.sqrt(vector3.dot(rotated, rotated))
    if not math.isfinite(norm) or norm < 1e-9:
        return False
    for index in range(3):
        wrist[index] = elbow[index] + forearm_length * (rotated[index] / norm)
    return True


def beta_to_local(shoulder: np.ndarray, elbow: np.ndarray, beta: float,
                  axes: np.ndarray) -> Optional[np.ndarray]:
    """The local forearm direction of the paper's in-plane beta (for a table seeded in-plane)."""
    frame, alpha = upper_arm(shoulder, elbow, axes)
    if frame is None:
        return None
    swing = beta - alpha
    direction = np.cos(swing) * axes[1] - np.sin(swing) * axes[2]
    return frame @ direction


class ForearmLengthEstimator:
    """A robust forearm length L: the median of recent TRACKED elbow-wrist distances.

    Implausible samples are ignored and the history is bounded, so the estimate follows
    the person without being moved by single tracking errors.
    """

    def __init__(self, min_samples: int = 5, capacity: int = 120) -> None:
        """Create an empty estimator.

        Args:
            min_samples: samples needed before ``length`` returns a value.
            capacity: the number of most recent samples kept.
        """
        self.min_samples = min_samples
        self._samples = RecentValues(capacity)
        # The median and the spread, kept until the samples change (read several times per
        # arm and frame).
        self._median: Optional[float] = None
        self._spread: Optional[tuple[float, float]] = None

    def add(self, elbow: np.ndarray, wrist: np.ndarray) -> bool:
        """Add one TRACKED frame; returns False when the sample was rejected."""
        length = vector3.norm(wrist - elbow)
        low, high = FOREARM_PLAUSIBLE_M
        if not math.isfinite(length) or not low <= length <= high:
            return False
        self._samples.append(length)
        self._median = self._spread = None
        return True

    @property
    def count(self) -> int:
        """The number of samples held."""
        return len(self._samples)

    def length(self) -> Optional[float]:
        """The median length, or None before ``min_samples`` samples were seen."""
        if len(self._samples) < self.min_samples:
            return None
        if self._median is None:
            self._median = self._samples.median()
        return self._median

    def trusted_length(self) -> Optional[float]:
        """The median length once ``TRUSTED_LENGTH_SAMPLES`` samples are held, else None."""
        if len(self._samples) < TRUSTED_LENGTH_SAMPLES:
            return None
        return self.length()

    def spread(self, share: float = 0.9) -> Optional[float]:
        """How far the samples lie from their median: the ``share`` quantile of the absolute
        deviations (the tracker's own forearm-length noise), or None before ``min_samples``.
        """
        length = self.length()
        if length is None:
            return None
        if self._spread is None or self._spread[0] != share:
            self._spread = (share, self._samples.deviation_quantile(length, share))
        return self._spread[1]

    def to_dict(self) -> dict:
        """The samples as a plain dict."""
        return {'samples': list(self._samples)}

    def load_dict(self, state: dict) -> None:
        """Restore samples saved by ``to_dict`` (implausible values are dropped)."""
        self._samples.clear()
        self._median = self._spread = None
        samples = state.get('samples', []) if isinstance(state, dict) else []
        for value in samples if isinstance(samples, list) else []:
            try:
                value = float(value)
            except (TypeError, ValueError):
                continue
            if np.isfinite(value) and FOREARM_PLAUSIBLE_M[0] <= value <= FOREARM_PLAUSIBLE_M[1]:
                self._samples.append(value)
                self._median = self._spread = None


def warm_up() -> None:
    """Compile this step's kernels (or load them from numba's cache)."""
    positions = np.zeros((25, 3))
    positions[:, 2] = 2.0
    axes = body_axes(positions)
    upper_arm(positions[0], positions[1] + 0.1, axes)
    upper_arm_angle(positions[0], positions[1] + 0.1, axes)
    unit(positions[1])
    vector3.cross(positions[1], positions[2])     # hand_bend's, called from Python
    wrist_from_local(positions[1], axes, positions[2], 0.25)
