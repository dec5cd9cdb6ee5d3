"""Tests of kinhand_ros.core.capsules: the body parts a hand is not."""

import numpy as np

from kinhand_ros.core.capsules import Capsule, capsule_table, inside_capsules, with_capsule


def test_inside_capsules_is_the_distance_to_the_segment():
    capsule = Capsule(np.zeros(3), np.array([0.0, 0.4, 0.0]), 0.08)
    points = np.array([[0.0, 0.2, 0.0], [0.079, 0.2, 0.0], [0.081, 0.2, 0.0],
                       [0.0, 0.47, 0.0], [0.0, 0.49, 0.0], [0.05, -0.05, 0.05]])
    np.testing.assert_array_equal(inside_capsules(points, (capsule,)),
                                  [True, True, False, True, False, False])
    assert not inside_capsules(points, ()).any()


def test_inside_capsules_agrees_with_the_point_to_segment_distance():
    rng = np.random.default_rng(5)
    points = rng.uniform(-0.3, 0.3, size=(400, 3)) + (0.0, 0.0, 2.0)
    capsules = (Capsule(np.array([0.05, -0.1, 2.0]), np.array([0.1, 0.2, 2.1]), 0.07),
                Capsule(np.array([-0.1, 0.0, 1.9]), np.array([-0.1, 0.0, 1.9]), 0.1))
    expected = np.zeros(len(points), dtype=bool)
    for capsule in capsules:
        segment = capsule.end - capsule.start
        for index, point in enumerate(points):
            along = np.clip((point - capsule.start) @ segment / max(segment @ segment, 1e-12),
                            0.0, 1.0)
            closest = capsule.start + along * segment
            expected[index] |= np.linalg.norm(point - closest) <= capsule.radius_m
    assert 0 < expected.sum() < len(points)
    np.testing.assert_array_equal(inside_capsules(points, capsules), expected)
    assert inside_capsules(points, ()).sum() == 0
    assert inside_capsules(points[:0], capsules).shape == (0,)


def test_with_capsule_appends_one_row_to_any_table():
    ball = Capsule(np.array([0.1, 0.2, 1.0]), np.array([0.1, 0.2, 1.0]), 0.05)
    empty = with_capsule(np.zeros((0, 8)), ball)
    np.testing.assert_array_equal(empty, capsule_table((ball,)))
    line = Capsule(np.zeros(3), np.array([0.0, 0.0, 0.3]), 0.02)
    both = with_capsule(capsule_table((line,)).ravel(), ball)
    np.testing.assert_array_equal(both, capsule_table((line, ball)))
    assert both.flags.c_contiguous
