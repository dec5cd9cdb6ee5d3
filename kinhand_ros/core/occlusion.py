"""A tracker's INFERRED wrist hidden behind the body's own surface.

A wrist behind the torso (a body turned away, an arm hanging on the far side) leaves no
arm pixels where the tracker puts it. There the missing arm is no evidence against the
tracker's guess, and the arm followed through the depth ends on what is seen instead: the
near half of the torso. Such a guess, at the forearm length from the TRACKED elbow, is
kept (the simulator's crossing scene: 5 wrists 0.35 m off from the followed arm; real depth,
UTD-MHAD subjects 1-4: the INFERRED wrist mean unchanged, 79 mm).
"""

import math
from typing import Optional

import numba
import numpy as np

from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.joints import ArmChain
from kinhand_ros.core.types import BodySkeleton, Intrinsics, JointEstimate, Method
from kinhand_ros.core.vector3 import norm

# The body's surface must lie this much in front of the guess (a joint lies a few
# centimetres inside its own visible surface).
_HIDDEN_MARGIN_M = 0.10
# Half the side of the pixel window looked at, and the share of it that must hide the guess.
_WINDOW_PX = 2
_HIDDEN_SHARE = 0.6
# A hidden guess is kept within this of the forearm length from the elbow.
_LENGTH_TOLERANCE_M = 0.07
HIDDEN = 'tracker_wrist_hidden'


def depth_around(region: BodyRegion, intrinsics: Intrinsics,
                 point: np.ndarray) -> Optional[np.ndarray]:
    """The body's raw depth (metres, 0 off the body) in a 5x5 window around ``point``'s pixel.

    Returns:
        The window (clipped at the region's edges), or None where ``point`` is not finite,
        not in front of the camera or projects outside the region.
    """
    x, y, z = np.asarray(point, dtype=np.float64).reshape(3).tolist()   # float() of each
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)) or z <= 0:
        return None
    u, v = intrinsics.pixel_of(x, y, z)
    row = int(round(v)) - region.roi.top
    column = int(round(u)) - region.roi.left
    height, width = region.raw_depth.shape
    if not (0 <= row < height and 0 <= column < width):
        return None
    return region.raw_depth[max(0, row - _WINDOW_PX):row + _WINDOW_PX + 1,
                            max(0, column - _WINDOW_PX):column + _WINDOW_PX + 1]


def behind_body(region: BodyRegion, intrinsics: Intrinsics, point: np.ndarray) -> bool:
    """Whether most pixels around ``point``'s projection show the body well in front of it.

    Args:
        region: the body's region (``raw_depth`` in metres, 0 off the body).
        intrinsics: the intrinsics of the grid ``region`` lies on.
        point: (3,) camera frame, metres.

    Returns:
        True where at least 60% of a 5x5 window around the pixel is this body's surface
        more than 10 cm nearer than ``point``; False outside the region.
    """
    window = depth_around(region, intrinsics, point)
    if window is None:
        return False
    nearer = (window > 0) & (window < point[2] - _HIDDEN_MARGIN_M)
    return bool(np.count_nonzero(nearer) >= _HIDDEN_SHARE * window.size)


def hidden_guess(skeleton: BodySkeleton, chain: ArmChain,
                 forearm_m: float) -> Optional[JointEstimate]:
    """The tracker's hidden wrist, where it lies at the forearm length (None: it does not)."""
    guess = skeleton.positions[chain.wrist]
    length = norm(guess - skeleton.positions[chain.elbow])
    if not abs(length - forearm_m) <= _LENGTH_TOLERANCE_M:
        return None
    return JointEstimate(guess.copy(), Method.TRACKER_FALLBACK, HIDDEN)


@numba.njit(cache=True, nogil=True)
def surface_count(window: np.ndarray, low: float, high: float) -> int:
    """``np.count_nonzero((window > 0) & (window >= low) & (window <= high))`` of a float32
    window (``depth_around``'s) in one compiled pass, without five ufunc calls and their casts:
    the depths compared as float64, as numpy compares them with a float64 bound (a float32
    bound passed as a float orders them alike)."""
    count = 0
    for row in range(window.shape[0]):
        for column in range(window.shape[1]):
            value = window[row, column]
            if value > 0 and value >= low and value <= high:
                count += 1
    return count


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel of this module, for the views of a
    region's float32 depth ``depth_around`` gives (strided, or contiguous: a single row, a
    region as narrow as the window)."""
    depth = np.zeros((6, 6), np.float32)
    for window in (depth[1:4, 1:4], depth[1:2, 1:4], depth):
        surface_count(window, 0.0, 1.0)
