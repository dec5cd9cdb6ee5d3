"""The tracker's INFERRED hand on a hand narrower than the window that would bear it out.

``inferred_hand.guess_on_hand`` bears a guess out where most of a pixel window around its
pixel is the body's surface just in front of it. Far from the camera a hand seen edge-on
(a walker's hand hanging beside the thigh, 3 cm thick at 3.5 m) is one or two pixels wide:
the window then holds mostly what lies beside the hand (the thigh in front of it, the wall
behind), and no guess on such a hand can be borne out by it. There the hand found in the
depth is the surface looked at instead: the guess is borne out where it projects within 2
cm (at the hand's depth) of that hand's own pixels and lies at most a hand's thickness
behind the hand's depth, not in front of it by more than the depth noise (the window's own
bounds). The hand's width is measured in metres, across the forearm's image direction, at
the hand's depth. ``inferred_hand.borne_out_guess`` asks this only of a moving guess of a
tracker shown to report the visible hand centre (``tracker_centre_like``): with the window
blind, the palm's or knuckles' point of another tracker, or a frozen guess, would pass.
Measured: the matrix's walkers (hands 1-3 pixels wide at 3.3-3.9 m) gain 7 INFERRED hands
(mixed_near +2, mixed_wide +3, mixed_far +1, close +1), the paper scene 5 (93.5 -> 96.8%);
real depth (Kinect v1, whose SDK is not centre-like) is unchanged.
"""

import math

import numpy as np

from kinhand_ros.core.hand_centroid import HandSegment
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.core.vector3 import all_finite, norm

# inferred_hand.guess_on_hand's bounds: the hand's surface lies at most this far in front of
# the guess and not behind it by more than the depth noise.
_SURFACE_IN_FRONT_M = 0.04
_SURFACE_BEHIND_M = 0.015
# That test's pixel window is this many pixels wide (occlusion.depth_around: 5x5).
_WINDOW_SIDE_PX = 5
# The guess's pixel lies at most this far (on each image axis, at the hand's depth) from a
# hand pixel's.
_ON_PIXELS_M = 0.02
# A hand joint lies at most this far from its wrist (as in inferred_hand).
_HAND_REACH_M = 0.2
# A forearm whose image direction is shorter than this (pointing at the camera) has no
# across-the-arm direction to measure a width along.
_MIN_IMAGE_LENGTH_PX = 1.0


def hand_width_m(segment: HandSegment, intrinsics: Intrinsics, elbow: np.ndarray,
                 wrist: np.ndarray) -> float:
    """The width of the hand's pixels across the forearm's image direction, in metres.

    Args:
        segment: the hand found in the depth (crop pixels; its centroid in the image).
        intrinsics: the intrinsics of the grid the segment was found on.
        elbow: (3,) the arm's elbow.
        wrist: (3,) the arm's wrist.

    Returns:
        The pixels' extent across the forearm (one pixel for a single column) times the
        size of a pixel at the hand's depth; NaN for an empty segment or a forearm seen
        end-on.
    """
    if segment.count == 0 or not (all_finite(segment.position) and all_finite(elbow)
                                  and all_finite(wrist)) or elbow[2] <= 0 or wrist[2] <= 0:
        return math.nan
    elbow_u, elbow_v = intrinsics.pixel_of(*elbow.tolist())
    wrist_u, wrist_v = intrinsics.pixel_of(*wrist.tolist())
    length = math.hypot(wrist_u - elbow_u, wrist_v - elbow_v)
    if length < _MIN_IMAGE_LENGTH_PX:
        return math.nan
    normal_u, normal_v = -(wrist_v - elbow_v) / length, (wrist_u - elbow_u) / length
    across = segment.cols * normal_u + segment.rows * normal_v
    width_px = float(across.max() - across.min()) + 1.0
    return width_px * float(segment.position[2]) / intrinsics.fx


def guess_on_narrow_hand(segment: HandSegment, intrinsics: Intrinsics, guess: np.ndarray,
                         elbow: np.ndarray, wrist: np.ndarray) -> bool:
    """Whether the guess lies on a hand found in the depth that is narrower than the window.

    Args:
        segment: the hand found in the depth beyond the wrist.
        intrinsics: the intrinsics of the grid the segment was found on.
        guess: (3,) the tracker's INFERRED hand.
        elbow: (3,) the arm's elbow.
        wrist: (3,) the wrist used for this arm.

    Returns:
        True where the guess lies within reach of the wrist, the hand is narrower than
        ``guess_on_hand``'s window at the hand's depth, the guess's pixel lies within
        ``_ON_PIXELS_M`` of the hand's pixels, and the guess lies no more than a hand's
        thickness behind the hand's depth nor in front of it beyond the noise.
    """
    if not (all_finite(guess) and all_finite(wrist)) or guess[2] <= 0:
        return False
    if norm(guess - wrist) > _HAND_REACH_M:
        return False
    hand_depth = float(segment.position[2])
    # The depth test first: it is the cheaper, and either failing gives False.
    if not hand_depth - _SURFACE_BEHIND_M <= float(guess[2]) <= hand_depth + _SURFACE_IN_FRONT_M:
        return False
    width = hand_width_m(segment, intrinsics, elbow, wrist)
    if not width < _WINDOW_SIDE_PX * hand_depth / intrinsics.fx:
        return False
    # The segment's crop offset is what its centroid adds to the mean of its pixels.
    count = segment.count
    left = segment.centroid[0] - int(segment.cols.sum()) / count
    top = segment.centroid[1] - int(segment.rows.sum()) / count
    u, v = intrinsics.pixel_of(float(guess[0]), float(guess[1]), float(guess[2]))
    column, row = int(round(u - left)), int(round(v - top))
    reach_px = _ON_PIXELS_M * intrinsics.fx / hand_depth
    near = ((np.abs(segment.cols - column) <= reach_px)
            & (np.abs(segment.rows - row) <= reach_px))
    return bool(near.any())
