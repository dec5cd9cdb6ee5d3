"""A lost hand bent toward the camera at its TRACKED wrist, cut along that bend.

``hand_at_wrist`` cuts a lost hand beside a TRACKED wrist along the forearm. Where the hand is
bent at the wrist toward the camera (a fist or a palm held toward it in front of the body, the
forearm across the chest), the forearm's cut runs past the hand, which covers the wrist in the
image, onto what lies beyond it (the other arm, the chest): its mean is several centimetres off
along the forearm and lies deeper than the hand. The depth shows that bend: the cut along the
forearm turned ``TILT_DEG`` toward the camera (in the plane of the forearm and the wrist's
line of sight) finds a surface whose mean depth is at least ``NEARER_M`` less than that of
the forearm's cut. The hand is then that tilted cut. A forearm already pointing within
``TILT_DEG`` of the camera is not turned (its cut is the hand's). Metres and degrees only: the
same at any camera and distance.

Real depth, subjects 1-4, the 198 INFERRED hands with reason ``hand_at_tracked_wrist`` (the
wrist the SDK's): on the 44 wrong ones in front of the torso the forearm lies a median 56
degrees off the SDK's hand direction, which points at the camera (z -0.85) while the forearm
lies across the body (z -0.16); on the right ones 18 degrees. Measured (run.sh): INFERRED
hands 735 -> 761 of 1244 (in front of the torso 157 -> 181 of 310, all of them one held arm
cross, s1 right; drop-outs +2; s3 left +1), the matrix and the four sim scenes unchanged.
Replayed in numpy: at a 45 degree tilt the gain falls apart between 2.5 and 3 cm; at 60
degrees it holds from 2.5 to 3.5 cm (+23 to +25).
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ArmChain
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, norm

REASON = 'hand_toward_camera'
# The reason of the hands this step may take over (``inferred_hand.cut_wrist``).
AT_TRACKED_WRIST = 'hand_at_tracked_wrist'
# The cut along the forearm is turned this far toward the camera...
TILT_DEG = 60.0
# ...and taken where its mean lies at least this much nearer the camera than the forearm's.
NEARER_M = 0.03
_MIN_FOREARM_M = 0.05


def toward_camera(elbow: np.ndarray, wrist: np.ndarray,
                  tilt_deg: float = TILT_DEG) -> Optional[np.ndarray]:
    """The forearm's direction turned ``tilt_deg`` toward the camera (the origin).

    The turn lies in the plane of the forearm and the wrist's line of sight. None where the
    forearm is too short, or already points within ``tilt_deg`` of the camera.

    Args:
        elbow: (3,) the elbow, camera frame (metres).
        wrist: (3,) the wrist.
        tilt_deg: how far to turn.
    """
    wrist = np.asarray(wrist, np.float64)
    forearm = wrist - np.asarray(elbow, np.float64)
    length, distance = norm(forearm), norm(wrist)
    if not (np.isfinite(length) and length >= _MIN_FOREARM_M and distance > 0.0):
        return None
    along = forearm / length
    to_camera = -wrist / distance
    tilt = np.radians(tilt_deg)
    if float(along @ to_camera) >= np.cos(tilt):
        return None
    across = to_camera - float(to_camera @ along) * along
    across_length = norm(across)
    if across_length < 1e-9:
        return None
    return np.cos(tilt) * along + np.sin(tilt) * across / across_length


def hand_toward_camera(result: ArmResult, skeleton: BodySkeleton, chain: ArmChain,
                       cut_along: Callable[[np.ndarray, Optional[np.ndarray]],
                                           Optional[HandCut]]) -> ArmResult:
    """The arm's result with a hand cut at its TRACKED wrist re-cut where bent toward the camera.

    Args:
        result: the arm's result so far.
        skeleton: the body's skeleton (its wrist is TRACKED where the hand's reason is
            ``AT_TRACKED_WRIST``: the wrist that hand was cut at).
        chain: the arm's joints.
        cut_along: the paper's hand cut beyond a wrist along a unit direction.

    Returns:
        ``result``, its hand the cut along ``toward_camera`` (reason ``REASON``) where the
        hand's reason is ``AT_TRACKED_WRIST`` and that cut's mean lies at least ``NEARER_M``
        less deep than the hand cut along the forearm.
    """
    hand = result.hand
    if hand.reason != AT_TRACKED_WRIST:
        return result
    elbow = skeleton.positions[chain.elbow]
    wrist = np.asarray(skeleton.positions[chain.wrist], np.float64)
    if not (all_finite(wrist) and all_finite(hand.position)):
        return result
    direction = toward_camera(elbow, wrist)
    if direction is None:
        return result
    cut = cut_along(wrist, direction)
    if cut is None or float(hand.position[2]) - float(cut.position[2]) < NEARER_M:
        return result
    return replace(result, hand=JointEstimate(cut.position, Method.DEPTH_CENTROID, REASON),
                   hand_pixel_count=cut.count)
