"""The tracker's own INFERRED hand, where the depth bears it out.

A tracker that marks a hand INFERRED still often puts it on the hand (at a desk, a hand
held still in front of the body), and there the paper's hand beyond the wrist is often 2-3
cm off: the hand rests against the desk or the body. Such a guess is borne out by the depth
when around its pixel the body's own surface lies just in front of it (as in front of a
joint inside the hand), near its wrist, with the tracker's own wrist on the arm, and when it
lies within a few centimetres of the hand found in the depth: then the two are averaged. A
guess that froze where the hand was, or drifted toward the hip, fails one of these, and the
depth's hand is kept.
"""

from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.occlusion import depth_around
from kinhand_ros.core.types import Intrinsics

# The visible surface lies this far in front of the hand joint at most (a hand is 3-5 cm
# thick) and not behind it by more than the depth noise.
_SURFACE_IN_FRONT_M = 0.04
_SURFACE_BEHIND_M = 0.015
# The share of the pixel window (``occlusion.depth_around``) that must show that surface.
_SURFACE_SHARE = 0.6
# A hand joint lies at most this far from its wrist.
_HAND_REACH_M = 0.2
# The guess and the depth's hand agree within this, on every axis. The matrix's desk
# cells: 0.03-0.04 m bring a tracker whose INFERRED hands are right from 67% back to
# 82-91% and change no other cell for the worse; real depth loses 0.3 points (40.3 -> 40.0).
_AGREE_M = 0.04


def agreed_hand(region: BodyRegion, intrinsics: Intrinsics, guess: np.ndarray,
                found: np.ndarray, wrist: np.ndarray,
                wrist_fits_arm: Callable[[], bool]) -> Optional[np.ndarray]:
    """The mean of the tracker's INFERRED hand and the depth's, where the depth bears it out.

    Args:
        region: the body's region.
        intrinsics: the intrinsics of the grid ``region`` lies on.
        guess: (3,) the tracker's INFERRED hand.
        found: (3,) the hand found in the depth (the paper's hand beyond the wrist).
        wrist: (3,) the wrist used for this arm.
        wrist_fits_arm: whether the tracker's own wrist lies on the arm at the forearm
            length (called last: it gathers the arm's points).

    Returns:
        (3,) the mean of the two, or None where the guess is not borne out.
    """
    if not (np.all(np.isfinite(found)) and np.abs(found - guess).max() <= _AGREE_M):
        return None
    if not guess_on_hand(region, intrinsics, guess, wrist) or not wrist_fits_arm():
        return None
    return 0.5 * (guess + found)


def guess_on_hand(region: BodyRegion, intrinsics: Intrinsics, guess: np.ndarray,
                  wrist: np.ndarray) -> bool:
    """True where the tracker's hand ``guess`` sits just behind the body's own surface.

    Args:
        region: the body's region (``raw_depth`` in metres, 0 off the body).
        intrinsics: the intrinsics of the grid ``region`` lies on.
        guess: (3,) the tracker's INFERRED hand, camera frame, metres.
        wrist: (3,) the wrist used for this arm.

    Returns:
        Whether most of the window around the guess's pixel is this body's surface, at most
        a hand's thickness in front of the guess, and the guess is within reach of the wrist.
    """
    if not (np.all(np.isfinite(guess)) and np.all(np.isfinite(wrist))) or guess[2] <= 0:
        return False
    if float(np.linalg.norm(guess - wrist)) > _HAND_REACH_M:
        return False
    window = depth_around(region, intrinsics, guess)
    if window is None:
        return False
    surface = ((window > 0) & (window >= guess[2] - _SURFACE_IN_FRONT_M)
               & (window <= guess[2] + _SURFACE_BEHIND_M))
    return bool(np.count_nonzero(surface) >= _SURFACE_SHARE * window.size)
