"""Tests of core/torso_front.py: a sitting body's chest, its front, the arm off the thighs."""

import numpy as np

from kinhand_ros.core.arm_following import ArmGeometry
from kinhand_ros.core.arm_segmentation import ArmSplit, BlockDepths
from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.capsules import Capsule, capsule_table
from kinhand_ros.core.hand_cut import ArmPoints
from kinhand_ros.core.joints import JOINT_COUNT, Joint
from kinhand_ros.core.torso_front import (FRONT_OF_CHEST_M, NOT_TORSO_M, chest_depth,
                                          follow_off_thighs, off_thighs, sitting,
                                          with_chest_front)
from kinhand_ros.core.types import BodySkeleton, Intrinsics

INTRINSICS = Intrinsics(365.0, 365.0, 256.0, 212.0, 512, 424)
ROI = Roi(100, 150, 324, 362)
CHEST_M = 1.26


def skeleton(knee_m: float = 0.92) -> BodySkeleton:
    """A body facing the camera, its spine 1.35 m away, its knees ``knee_m`` (sitting)."""
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 1.35
    positions[Joint.HIP_LEFT] = [0.09, 0.05, 1.35]
    positions[Joint.HIP_RIGHT] = [-0.09, 0.05, 1.35]
    positions[Joint.KNEE_LEFT] = [0.09, 0.1, knee_m]
    positions[Joint.KNEE_RIGHT] = [-0.09, 0.1, knee_m]
    positions[Joint.SHOULDER_LEFT] = [0.18, -0.25, 1.35]
    positions[Joint.SHOULDER_RIGHT] = [-0.18, -0.25, 1.35]
    positions[Joint.SPINE_SHOULDER] = [0.0, -0.27, 1.35]
    positions[Joint.SPINE_MID] = [0.0, -0.02, 1.35]
    return BodySkeleton(1, positions, np.full(JOINT_COUNT, 2, np.uint8))


def region(forearm_share: float = 0.0) -> BodyRegion:
    """The chest at CHEST_M over the whole crop, a forearm 10 cm nearer over a share of it."""
    shape = (ROI.bottom - ROI.top, ROI.right - ROI.left)
    depth = np.full(shape, CHEST_M, dtype=np.float32)
    depth[:int(round(forearm_share * shape[0]))] = CHEST_M - 0.10
    return BodyRegion(ROI, depth > 0, depth, 'body_index', depth.copy())


def split(torso_m: float) -> ArmSplit:
    return ArmSplit(torso_m - 0.03, torso_m, BlockDepths(np.zeros((1, 1)), 8, (0, 0)))


def test_the_chest_is_the_body_between_the_shoulders_a_forearm_across_it_or_not():
    usable = np.ones(JOINT_COUNT, np.bool_)
    assert abs(chest_depth(region(), INTRINSICS, skeleton(), usable) - CHEST_M) < 1e-6
    # A forearm over a third of the crop (more over the box's rows) is nearer: not the chest.
    assert abs(chest_depth(region(0.3), INTRINSICS, skeleton(), usable) - CHEST_M) < 1e-6
    usable[Joint.SPINE_MID] = False
    assert chest_depth(region(), INTRINSICS, skeleton(), usable) is None


def test_a_chest_far_from_the_dominant_depth_gives_the_front():
    usable = np.ones(JOINT_COUNT, np.bool_)
    # A sitting body: its shins, 0.4 m nearer, are the dominant depth.
    seated = with_chest_front(split(0.87), region(), INTRINSICS, skeleton(), usable)
    assert abs(seated.front_m - (CHEST_M - FRONT_OF_CHEST_M)) < 1e-6
    # A standing body: the dominant depth is the torso's, and nothing changes.
    standing = split(CHEST_M + NOT_TORSO_M - 0.01)
    assert with_chest_front(standing, region(), INTRINSICS, skeleton(), usable) is standing
    # A body bending forward: its legs, behind the chest, are the dominant depth.
    bending = split(CHEST_M + 0.3)
    assert with_chest_front(bending, region(), INTRINSICS, skeleton(), usable) is bending
    # A standing body, or one lunging (one knee forward), whose legs are the dominant depth.
    shins = split(0.87)
    for knees in ((1.35, 1.35), (1.1, 1.4)):
        body = skeleton()
        body.positions[Joint.KNEE_LEFT][2], body.positions[Joint.KNEE_RIGHT][2] = knees
        assert not sitting(body, usable)
        assert with_chest_front(shins, region(), INTRINSICS, body, usable) is shins
    assert sitting(skeleton(), usable)
    none = ArmSplit(None, None, standing.blocks)
    assert with_chest_front(none, region(), INTRINSICS, skeleton(), usable) is none


HIP = np.array([0.09, 0.0, 1.3])
KNEE = np.array([0.09, 0.05, 0.9])
THIGHS = capsule_table((Capsule(HIP, KNEE, 0.075),))


def points(rows: list) -> ArmPoints:
    values = np.array(rows, dtype=np.float64)
    index = np.arange(values.shape[0])
    return ArmPoints(values, index, index.copy(), 0.004)


def test_the_arms_points_off_the_thighs():
    arm = points([KNEE + [0.0, 0.0, -0.02], [0.0, -0.2, 1.15], HIP])
    off = off_thighs(arm, THIGHS)
    np.testing.assert_array_equal(off.points, [[0.0, -0.2, 1.15]])
    clear = points([[0.0, -0.2, 1.15]])
    assert off_thighs(clear, THIGHS) is clear
    assert off_thighs(arm, np.zeros((0, 8))) is arm


def test_an_arm_followed_to_a_knee_is_followed_again_off_the_thighs():
    elbow = np.array([0.2, 0.0, 1.22])
    hand = [np.array([0.02, -0.2, 1.15]) + [0.01 * k, 0.0, 0.0] for k in range(-2, 3)]
    knee = [KNEE + [0.01 * k, 0.0, -0.05] for k in range(-3, 4)]
    arm = points(hand + knee)
    geometry = ArmGeometry(np.array([0.2, -0.3, 1.35]), elbow, 0.26, 1.3)
    end, used = follow_off_thighs(arm, geometry, None, None, 0.15, 3, None)
    assert np.linalg.norm(end.hand - KNEE) < 0.08 and used is arm
    end, used = follow_off_thighs(arm, geometry, None, None, 0.15, 3, THIGHS)
    assert np.linalg.norm(end.hand - hand[2]) < 0.03 and used.count == len(hand)
