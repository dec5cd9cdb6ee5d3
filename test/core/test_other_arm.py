"""Tests of kinhand_ros.core.other_arm: the other arm's forearm kept out of the followed arm."""

import numpy as np
from flat_scene import KINECT, bar, disc, plane, render

from kinhand_ros.core.arm_following import ArmGeometry, follow_arm
from kinhand_ros.core.hand_cut import ArmPoints, arm_points
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.other_arm import (FOREARM_RADIUS_M, INFERRED_SHARE, follow_without_other,
                                        other_forearm, without_other_forearm)
from kinhand_ros.core.types import BodySkeleton

ARM_DEPTH_M = 1.8
SPLIT_M = 1.9
# This arm: a hanging upper arm, a forearm held out sideways (22 cm), the hand 6 cm beyond
# the wrist; all in front of a torso 20 cm behind.
SHOULDER = np.array([0.15, -0.33, ARM_DEPTH_M])
ELBOW = np.array([0.15, 0.05, ARM_DEPTH_M])
FOREARM_M = 0.22
HAND = ELBOW + np.array([0.28, 0.0, 0.0])
HAND_RADIUS_M = 0.045
MIN_PIXELS = 30
# The other arm's forearm crossing below this one (arm cross), 35-46 cm from this elbow at
# its far end: farther than this hand's far side (32.5 cm), within the followed reach.
OTHER_ELBOW = np.array([0.50, 0.32, ARM_DEPTH_M])
OTHER_WRIST = np.array([0.28, 0.24, ARM_DEPTH_M])


def _points(*extra) -> ArmPoints:
    depth = render((plane(2.0), bar(SHOULDER, ELBOW, 0.04), bar(ELBOW, HAND, 0.03),
                    disc(HAND, HAND_RADIUS_M)) + tuple(extra))
    return arm_points(depth, depth > 0, (0, 0), KINECT, ELBOW, FOREARM_M + 0.25)


def _end(arm: ArmPoints):
    geometry = ArmGeometry(SHOULDER, ELBOW, FOREARM_M, SPLIT_M, None)
    return follow_arm(arm, geometry, None, 0.1, MIN_PIXELS)


def _skeleton(elbow_state: TrackingState = TrackingState.TRACKED,
              wrist_state: TrackingState = TrackingState.TRACKED
              ) -> tuple[BodySkeleton, np.ndarray]:
    positions = np.zeros((JOINT_COUNT, 3))
    states = np.full(JOINT_COUNT, int(TrackingState.TRACKED), dtype=np.uint8)
    other = ARMS[Side.RIGHT]
    positions[other.elbow], positions[other.wrist] = OTHER_ELBOW, OTHER_WRIST
    states[other.elbow], states[other.wrist] = int(elbow_state), int(wrist_state)
    return BodySkeleton(1, positions, states), np.ones(JOINT_COUNT, bool)


def test_the_followed_arm_ends_at_its_own_hand_not_on_the_other_forearm():
    arm = _points(bar(OTHER_ELBOW, OTHER_WRIST, 0.035))
    fooled = _end(arm)
    assert fooled is not None and np.linalg.norm(fooled.hand - HAND) > 0.08
    skeleton, usable = _skeleton()
    forearm = other_forearm(skeleton, usable, ARMS[Side.RIGHT])
    np.testing.assert_array_equal(forearm, [OTHER_ELBOW, OTHER_WRIST])
    kept = without_other_forearm(arm, forearm)
    assert kept.count < arm.count
    end = _end(kept)
    assert end is not None and np.linalg.norm(end.hand - HAND) < 0.015
    geometry = ArmGeometry(SHOULDER, ELBOW, FOREARM_M, SPLIT_M, None)
    followed = follow_without_other(arm, geometry, forearm, None, 0.1, MIN_PIXELS)
    np.testing.assert_array_equal(followed.hand, end.hand)


def test_the_other_forearm_needs_a_tracked_elbow_and_a_usable_wrist():
    other = ARMS[Side.RIGHT]
    # An INFERRED wrist: only the share of the forearm nearest the TRACKED elbow.
    skeleton, usable = _skeleton(wrist_state=TrackingState.INFERRED)
    np.testing.assert_allclose(other_forearm(skeleton, usable, other), [
        OTHER_ELBOW, OTHER_ELBOW + INFERRED_SHARE * (OTHER_WRIST - OTHER_ELBOW)])
    assert INFERRED_SHARE < 1.0
    skeleton, usable = _skeleton(elbow_state=TrackingState.INFERRED)
    assert other_forearm(skeleton, usable, other) is None
    for joint in (other.elbow, other.wrist):
        skeleton, usable = _skeleton()
        usable[joint] = False
        assert other_forearm(skeleton, usable, other) is None
    arm = _points()
    assert without_other_forearm(arm, None) is arm


def _cloud(*parts: np.ndarray) -> ArmPoints:
    points = np.concatenate(parts)
    index = np.arange(len(points), dtype=np.int64)
    return ArmPoints(points, index, index, 0.005)


def test_an_end_nearer_the_other_elbow_is_followed_through_all_points():
    # This arm hangs (its points within 20 cm of the elbow); the other forearm starts 36 cm
    # away, and a blob (the chest) 10 cm from the other elbow is the farthest left without
    # that forearm: such an end is not this arm's hand, and all points are followed.
    elbow = np.array([0.0, 0.0, 2.0])
    geometry = ArmGeometry(np.array([0.0, -0.3, 2.0]), elbow, FOREARM_M, np.nan, None)
    steps = np.linspace(0.0, 1.0, 60)[:, None]
    own = elbow + np.array([0.0, 0.08, 0.0]) + steps * np.array([0.0, 0.12, 0.0])
    forearm = np.array([[0.36, 0.0, 2.0], [0.36, 0.3, 2.0]])
    other = forearm[0] + steps * (forearm[1] - forearm[0])
    angle = 2.0 * np.pi * steps[:, 0]
    chest = np.array([0.27, -0.05, 2.0]) + 0.015 * np.stack(
        [np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
    arm = _cloud(own, other, chest)
    cut = follow_arm(without_other_forearm(arm, forearm), geometry, None, 0.1, 20)
    assert np.linalg.norm(cut.hand - chest.mean(axis=0)) < 0.02
    plain = follow_arm(arm, geometry, None, 0.1, 20)
    followed = follow_without_other(arm, geometry, forearm, None, 0.1, 20)
    np.testing.assert_array_equal(followed.hand, plain.hand)


def test_a_clasped_other_hand_beyond_its_wrist_leaves_this_hand_whole():
    # Clap: the other forearm comes in from the far side, its wrist 14 cm beyond this hand
    # and its hand touching this one; the capsule ends at the other wrist.
    other_wrist = HAND + np.array([0.14, 0.0, 0.0])
    other_elbow = other_wrist + np.array([0.20, 0.05, 0.0])
    arm = _points(bar(other_elbow, other_wrist, 0.03))
    hand = np.linalg.norm(arm.points - HAND, axis=1) <= HAND_RADIUS_M
    kept = without_other_forearm(arm, np.array([other_elbow, other_wrist]))
    kept_hand = np.linalg.norm(kept.points - HAND, axis=1) <= HAND_RADIUS_M
    assert kept_hand.sum() == hand.sum() > 0
    # Every point kept is farther than the radius from the other forearm; rows and
    # columns stay with their points.
    far = np.linalg.norm(kept.points - other_wrist, axis=1)
    assert far.min() > FOREARM_RADIUS_M - 1e-9
    index = {(r, c): i for i, (r, c) in enumerate(zip(arm.rows, arm.cols))}
    for point, row, col in zip(kept.points, kept.rows, kept.cols):
        np.testing.assert_array_equal(point, arm.points[index[(row, col)]])
