"""The front of a sitting body's chest, where the arm is followed in front of it.

The paper's split of the body's depth (step 2) removes the dominant depth, the torso's on a
person standing or walking, and puts region B in front of it. A person sitting faces the
camera with the thighs and shins: the shins are the body's largest flat part, 0.4 m nearer
than the chest (the matrix's desk cells: dominant depth 0.87 m, chest 1.26 m), and the split
lies in front of the knees, so that no forearm held in front of the chest is in front of it:
the arm followed from its elbow (``arm_following``) ended on the chest behind a hand raised
to the chin (12-27 cm off). Where both knees lie well nearer than their hips (``sitting``)
and the chest lies well behind the dominant depth, the chest's depth is measured where only
the torso can be: the body's pixels between the shoulders, from the top of the spine to its
middle, their 75th percentile (a forearm across them is nearer). The arm's points nearer
than the chest are then in front of the body (``ArmSplit.front_m``); there the knees lie
within the arm's reach too, so an arm followed to a thigh is followed again off the thighs.
Such an end is still only an end beside the body (the paper's search is kept where it finds
a hand), but its wrist is the arm's, and a searched hand on the chest behind it, or off it
and off the hand's track, gives way to it (``misplaced_search.end_over_search_behind``).
Matrix: desk_face INFERRED hands 169 -> 183 of 199, wrist 41 -> 27 mm; desk_cross 184 -> 187
of 210; desk_chest 173 -> 175 of 180. A standing or bending body (real depth: a lunge in
bowling puts a knee forward, and it is the dominant depth) keeps the split as it is.
"""

from dataclasses import replace
from typing import Optional

import numpy as np

from kinhand_ros.core.arm_following import ArmEnd, ArmGeometry
from kinhand_ros.core.arm_segmentation import ArmSplit
from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.capsules import inside_table
from kinhand_ros.core.hand_cut import ArmPoints
from kinhand_ros.core.joints import Joint
from kinhand_ros.core.other_arm import follow_without_other
from kinhand_ros.core.types import BodySkeleton, Intrinsics

# The torso's box: this share of the shoulders' span on each side of their middle.
_HALF_SPAN_SHARE = 0.3
# The dominant depth lies this far nearer than the chest at least: it is not the torso's (a
# body bending forward, its chest nearer than its legs, keeps the split as it is).
NOT_TORSO_M = 0.15
# The arm's points this far in front of the chest are in front of the body.
FRONT_OF_CHEST_M = 0.0
# Fewer torso pixels than this share of the box give no depth.
_MIN_SHARE = 0.3
# The chest's depth: this quantile of the box's depths (a forearm across it is nearer).
_CHEST_QUANTILE = 0.75
# A sitting body's knees lie this much nearer the camera than its hips at least.
THIGH_TOWARD_M = 0.2
_THIGHS = ((Joint.HIP_LEFT, Joint.KNEE_LEFT), (Joint.HIP_RIGHT, Joint.KNEE_RIGHT))
_BOX_JOINTS = (Joint.SHOULDER_LEFT, Joint.SHOULDER_RIGHT, Joint.SPINE_SHOULDER,
               Joint.SPINE_MID)


def chest_depth(region: BodyRegion, intrinsics: Intrinsics, skeleton: BodySkeleton,
                usable: np.ndarray) -> Optional[float]:
    """The _CHEST_QUANTILE depth of the body's pixels in the chest's box, metres (None: none).

    Args:
        region: the body's region (``depth`` median-filtered, metres, 0 off the body).
        intrinsics: the intrinsics of the grid ``region`` lies on.
        skeleton: the body.
        usable: (25,) which joints are usable.

    Returns:
        The depth, or None where a joint of the box is not usable, the box is empty or
        mostly off the body.
    """
    if not all(usable[joint] for joint in _BOX_JOINTS):
        return None
    pixels = [intrinsics.pixel_of(*(float(value) for value in skeleton.positions[joint]))
              for joint in _BOX_JOINTS]
    middle = 0.5 * (pixels[0][0] + pixels[1][0])
    half = _HALF_SPAN_SHARE * abs(pixels[0][0] - pixels[1][0])
    left = int(round(middle - half)) - region.roi.left
    right = int(round(middle + half)) + 1 - region.roi.left
    top = int(round(pixels[2][1])) - region.roi.top
    bottom = int(round(pixels[3][1])) + 1 - region.roi.top
    height, width = region.depth.shape
    left, right, top, bottom = max(left, 0), min(right, width), max(top, 0), min(bottom, height)
    if right <= left or bottom <= top:
        return None
    box = region.depth[top:bottom, left:right]
    body = box[region.mask[top:bottom, left:right] & (box > 0)]
    if body.size < _MIN_SHARE * box.size or body.size == 0:
        return None
    return float(np.quantile(body, _CHEST_QUANTILE))


def sitting(skeleton: BodySkeleton, usable: np.ndarray) -> bool:
    """Whether both thighs point at the camera: each knee ``THIGH_TOWARD_M`` or more nearer
    than its hip (a standing body's knees lie below its hips; a lunge brings one forward)."""
    positions = skeleton.positions
    for hip, knee in _THIGHS:
        if not (usable[hip] and usable[knee]
                and positions[hip][2] - positions[knee][2] >= THIGH_TOWARD_M):
            return False
    return True


def with_chest_front(split: ArmSplit, region: BodyRegion, intrinsics: Intrinsics,
                     skeleton: BodySkeleton, usable: np.ndarray) -> ArmSplit:
    """``split``, given the chest's front where a sitting body's dominant depth is not
    the torso's.

    Args:
        split: the body's split (step 2).
        region: the body's region.
        intrinsics: the intrinsics of the grid ``region`` lies on.
        skeleton: the body.
        usable: (25,) which joints are usable.

    Returns:
        ``split``, or a copy whose ``front_m`` lies ``FRONT_OF_CHEST_M`` in front of the
        chest where the dominant depth lies ``NOT_TORSO_M`` or more nearer than it.
    """
    if split.torso_depth_m is None or not sitting(skeleton, usable):
        return split
    chest = chest_depth(region, intrinsics, skeleton, usable)
    if chest is None or not chest - split.torso_depth_m >= NOT_TORSO_M:
        return split
    return replace(split, front_m=chest - FRONT_OF_CHEST_M)


def off_thighs(arm: ArmPoints, thighs: np.ndarray) -> ArmPoints:
    """``arm`` without its points inside the thighs' capsules (``arm`` where none is).

    In front of a sitting body's chest, the knees are within the arm's reach of the elbow
    and may lie farther from it than the hand: they are not the arm's end.
    """
    if arm.count == 0 or thighs.shape[0] == 0:
        return arm
    return arm.kept(~inside_table(arm.points, thighs))


def follow_off_thighs(arm: ArmPoints, geometry: ArmGeometry, forearm: Optional[np.ndarray],
                      prediction: Optional[np.ndarray], gate_m: float, min_pixels: int,
                      thighs: Optional[np.ndarray]) -> tuple[Optional[ArmEnd], ArmPoints]:
    """The arm followed (``follow_without_other``), again off the thighs where it ended in one
    or found no end.

    Args:
        arm: the body's points around the arm.
        geometry: the arm's joints and lengths.
        forearm: the other arm's elbow and wrist, or None.
        prediction: where the hand's track expects the hand, or None.
        gate_m: an end farther than this from ``prediction`` is refused.
        min_pixels: fewer points at the end give None.
        thighs: the thighs' capsule table, where the arm is followed in front of a chest
            (``ArmSplit.front_m``); None: followed as it is.

    Returns:
        The end (None: none) and the points it was followed through.
    """
    end = follow_without_other(arm, geometry, forearm, prediction, gate_m, min_pixels)
    if thighs is None or thighs.shape[0] == 0 or (
            end is not None and not inside_table(end.hand, thighs)[0]):
        return end, arm
    arm = off_thighs(arm, thighs)
    return follow_without_other(arm, geometry, forearm, prediction, gate_m, min_pixels), arm
