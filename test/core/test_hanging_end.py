"""Tests of core/hanging_end.py: a hanging arm's end slid onto the hip, followed again."""

import numpy as np

from kinhand_ros.core.arm_following import ArmEnd
from kinhand_ros.core.hand_cut import ArmPoints
from kinhand_ros.core.hanging_end import (KEEP_M, SLID_M, beside_body, follow_beside_hip,
                                          slid_inward)

# A body facing the camera upright: lateral +x (toward its left), down +y, forward -z.
AXES = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
CENTRE = np.array([0.0, 0.0, 2.0])
# The right arm hangs at the side: the shoulder 18 cm, the elbow 20 cm right of the axis.
SHOULDER = np.array([-0.18, -0.45, 2.0])
ELBOW = np.array([-0.20, -0.17, 2.0])


def end(x: float, y: float = 0.1, in_front: bool = False) -> ArmEnd:
    """An end at (x, y) at the body's depth."""
    hand = np.array([x, y, 2.0])
    return ArmEnd(hand, ELBOW + np.array([0.0, 0.25, 0.0]), np.array([0.0, 1.0, 0.0]), 50,
                  in_front, True)


def points(xs: list[float]) -> ArmPoints:
    """Points at the given x, 10 cm below the spine's base."""
    cloud = np.array([[x, 0.1, 2.0] for x in xs])
    index = np.arange(len(xs))
    return ArmPoints(cloud, index, index, 0.004)


def test_an_end_slid_onto_the_hip_is_told() -> None:
    assert slid_inward(end(ELBOW[0] + SLID_M + 0.03), SHOULDER, ELBOW, CENTRE, AXES)


def test_an_end_beside_the_elbow_is_not_slid() -> None:
    assert not slid_inward(end(ELBOW[0] + SLID_M - 0.02), SHOULDER, ELBOW, CENTRE, AXES)
    assert not slid_inward(end(ELBOW[0] - 0.05), SHOULDER, ELBOW, CENTRE, AXES)


def test_an_end_in_front_or_of_a_raised_arm_is_not_slid() -> None:
    inward = ELBOW[0] + SLID_M + 0.05
    assert not slid_inward(end(inward, in_front=True), SHOULDER, ELBOW, CENTRE, AXES)
    raised = np.array([-0.45, -0.40, 2.0])     # the upper arm held out sideways
    assert not slid_inward(end(inward), SHOULDER, raised, CENTRE, AXES)
    assert not slid_inward(end(inward, y=-0.3), SHOULDER, ELBOW, CENTRE, AXES)   # above
    ahead = ArmEnd(np.array([inward, -0.15, 1.7]), ELBOW, np.array([0.0, 0.0, -1.0]), 50,
                   False, True)     # the forearm reaching toward the camera
    assert not slid_inward(ahead, SHOULDER, ELBOW, CENTRE, AXES)
    assert not slid_inward(None, SHOULDER, ELBOW, CENTRE, AXES)


def test_the_left_arm_mirrors_the_right() -> None:
    left_shoulder, left_elbow = SHOULDER * [-1, 1, 1], ELBOW * [-1, 1, 1]
    assert slid_inward(end(-ELBOW[0] - SLID_M - 0.03), left_shoulder, left_elbow, CENTRE,
                       AXES)
    assert not slid_inward(end(-ELBOW[0] + 0.02), left_shoulder, left_elbow, CENTRE, AXES)


def test_points_inside_the_elbow_are_left_out() -> None:
    kept = beside_body(points([-0.25, -0.20, ELBOW[0] + KEEP_M - 0.01, -0.05, 0.0]), ELBOW,
                       CENTRE, AXES)
    assert np.allclose(kept.points[:, 0], [-0.25, -0.20, ELBOW[0] + KEEP_M - 0.01])


def test_a_slid_end_is_followed_again_beside_the_body() -> None:
    arm = points([-0.22, -0.20, -0.05, -0.02])
    seen = []

    def follow(through: ArmPoints) -> ArmEnd:
        seen.append(through)
        return end(float(through.points[:, 0].mean()))

    slid = end(-0.08)
    again, through = follow_beside_hip(slid, arm, SHOULDER, ELBOW, CENTRE, AXES, follow)
    assert len(seen) == 1 and through is seen[0]
    assert np.allclose(through.points[:, 0], [-0.22, -0.20])
    assert np.isclose(again.hand[0], -0.21)
    kept, same = follow_beside_hip(end(-0.19), arm, SHOULDER, ELBOW, CENTRE, AXES, follow)
    assert kept.hand[0] == -0.19 and same is arm and len(seen) == 1


def test_a_slid_end_is_kept_where_none_is_found_beside_the_body() -> None:
    slid = end(-0.08)
    kept, arm = follow_beside_hip(slid, points([-0.22, -0.05]), SHOULDER, ELBOW, CENTRE,
                                  AXES, lambda through: None)
    assert kept is slid and arm.count == 2
