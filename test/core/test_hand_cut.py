"""Tests of kinhand_ros.core.hand_cut: the arm's points around an elbow and the hand cut."""

import math

import numpy as np
import pytest
from flat_scene import KINECT, bar, box, disc, pixel_area_m2, plane, render, shape_points

from kinhand_ros.core.capsules import Capsule, capsule_table
from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.hand_cut import (LOST_HAND_REACH_M, ArmPoints, arm_points, cut_hand,
                                       near_guess, points_around_arm)

HAND_DEPTH_M = 1.8
TORSO_DEPTH_M = 2.0
WRIST = np.array([0.10, 0.05, HAND_DEPTH_M])
ELBOW = np.array([-0.15, 0.05, HAND_DEPTH_M])
FOREARM_DIRECTION = np.array([1.0, 0.0, 0.0])
HAND_CENTRE = WRIST + 0.09 * FOREARM_DIRECTION
HAND_RADIUS_M = 0.04
NO_CAPSULES = np.zeros((0, 8))
# The cut as arm_correction uses it: 20 cm long, 10 cm around the line, a 6 cm depth band.
LENGTH_M, RADIUS_M, BAND_M, CUT_M = 0.20, 0.10, 0.06, 0.03


def _points_of(depth: np.ndarray, centre: np.ndarray = ELBOW, radius_m: float = 0.6,
               origin: tuple[int, int] = (0, 0)):
    return arm_points(depth, depth > 0, origin, KINECT, centre, radius_m)


def _straight_scene(*extra):
    """A torso at 2 m, a forearm ending at the wrist and a round hand beyond it at 1.8 m."""
    return render((plane(TORSO_DEPTH_M), bar(ELBOW, WRIST, 0.03),
                   disc(HAND_CENTRE, HAND_RADIUS_M)) + tuple(extra))


def _expected_count(area_m2: float) -> float:
    return area_m2 / pixel_area_m2(HAND_DEPTH_M)


def test_cut_is_the_hand_blob_not_the_torso_behind_it():
    arm = _points_of(_straight_scene())
    # A cylinder 25 cm wide holds the torso 20 cm behind the hand: only the depth band
    # around the hand's depth keeps it out.
    cut = cut_hand(arm, WRIST, FOREARM_DIRECTION, HAND_CENTRE, LENGTH_M, 0.25, BAND_M, CUT_M,
                   NO_CAPSULES, 20)
    assert cut is not None
    np.testing.assert_allclose(cut.position, HAND_CENTRE, atol=0.003)
    expected = _expected_count(math.pi * HAND_RADIUS_M ** 2)
    assert abs(cut.count - expected) <= 0.08 * expected
    # 95% of a disc's area lies before 0.8054 of its radius beyond its centre (the root of
    # 1/2 + (x sqrt(1 - x^2) + asin x) / pi = 0.95).
    assert cut.extent_m == pytest.approx(0.09 + 0.8054 * HAND_RADIUS_M, abs=0.003)
    wide = cut_hand(arm, WRIST, FOREARM_DIRECTION, HAND_CENTRE, LENGTH_M, 0.25, 0.5, CUT_M,
                    NO_CAPSULES, 20)
    # Without the band the torso comes in: many more points, the mean pulled back.
    assert wide.count > 2 * cut.count
    assert wide.position[2] > HAND_DEPTH_M + 0.05


def test_a_thin_rear_band_leaves_out_the_body_right_behind_the_hand():
    # A hand lying on the body: the body 4 cm behind it, within the even 6 cm band.
    body_depth = HAND_DEPTH_M + 0.04
    arm = _points_of(render((plane(body_depth), bar(ELBOW, WRIST, 0.03),
                             disc(HAND_CENTRE, HAND_RADIUS_M))))
    even = cut_hand(arm, WRIST, FOREARM_DIRECTION, HAND_CENTRE, LENGTH_M, RADIUS_M, BAND_M,
                    CUT_M, NO_CAPSULES, 20)
    assert even.position[2] > HAND_DEPTH_M + 0.02
    thin = cut_hand(arm, WRIST, FOREARM_DIRECTION, HAND_CENTRE, LENGTH_M, RADIUS_M, BAND_M,
                    CUT_M, NO_CAPSULES, 20, behind_m=0.03)
    np.testing.assert_allclose(thin.position, HAND_CENTRE, atol=0.003)
    # The front half of the band stays: a rear band as wide as the band is the even cut.
    same = cut_hand(arm, WRIST, FOREARM_DIRECTION, HAND_CENTRE, LENGTH_M, RADIUS_M, BAND_M,
                    CUT_M, NO_CAPSULES, 20, behind_m=BAND_M)
    np.testing.assert_allclose(same.position, even.position)
    assert same.count == even.count


def test_the_seed_gives_the_depth_of_what_is_cut():
    arm = _points_of(_straight_scene())
    behind = np.array([HAND_CENTRE[0] + 0.07, HAND_CENTRE[1], TORSO_DEPTH_M])
    cut = cut_hand(arm, WRIST, FOREARM_DIRECTION, behind, LENGTH_M, 0.25, BAND_M, CUT_M,
                   NO_CAPSULES, 20)
    # Seeded on the torso, the band is the torso's: the points kept are all at 2 m.
    assert cut is not None
    assert cut.position[2] == pytest.approx(TORSO_DEPTH_M, abs=1e-6)
    nowhere = np.array([HAND_CENTRE[0], HAND_CENTRE[1], 1.2])
    assert cut_hand(arm, WRIST, FOREARM_DIRECTION, nowhere, LENGTH_M, 0.25, BAND_M, CUT_M,
                    NO_CAPSULES, 20) is None


def test_an_excluded_capsule_is_left_out_of_the_cut():
    # Something at the hand's depth beside it, inside the cut's cylinder (a thigh, the
    # other hand): 7.5 cm off the line, 2 cm round.
    beside = HAND_CENTRE + np.array([0.0, 0.075, 0.0])
    arm = _points_of(_straight_scene(disc(beside, 0.02)))
    exclude = capsule_table((Capsule(beside, beside, 0.028),))
    cut = cut_hand(arm, WRIST, FOREARM_DIRECTION, HAND_CENTRE, LENGTH_M, RADIUS_M, BAND_M,
                   CUT_M, exclude, 20)
    np.testing.assert_allclose(cut.position, HAND_CENTRE, atol=0.003)
    unexcluded = cut_hand(arm, WRIST, FOREARM_DIRECTION, HAND_CENTRE, LENGTH_M, RADIUS_M,
                          BAND_M, CUT_M, NO_CAPSULES, 20)
    # The blob holds (2 / 4)^2 of the hand's points, 7.5 cm off: the mean moves 1.5 cm.
    extra = _expected_count(math.pi * 0.02 ** 2)
    assert unexcluded.count - cut.count == pytest.approx(extra, rel=0.15)
    assert unexcluded.position[1] - HAND_CENTRE[1] == pytest.approx(0.075 * 0.2, abs=0.003)


def test_cut_follows_a_bent_wrist():
    bent = np.array([math.cos(math.radians(60)), math.sin(math.radians(60)), 0.0])
    # An open hand 12 cm long, 8 cm wide, starting 4 cm beyond the wrist, at 60 degrees
    # from the forearm.
    hand = box(WRIST, bent, 0.04, 0.16, 0.04)
    depth = render((plane(TORSO_DEPTH_M), bar(ELBOW, WRIST, 0.03), hand))
    arm = _points_of(depth)
    hand_centre = WRIST + 0.10 * bent
    cut = cut_hand(arm, WRIST, bent, hand_centre, LENGTH_M, RADIUS_M, BAND_M, CUT_M,
                   NO_CAPSULES, 20)
    assert cut is not None
    np.testing.assert_allclose(cut.position, hand_centre, atol=0.003)
    expected = _expected_count(0.12 * 0.08)
    assert abs(cut.count - expected) <= 0.08 * expected
    # 'along' is uniform over [0.04, 0.16] m: its 95th percentile is 0.154 m.
    assert cut.extent_m == pytest.approx(0.04 + 0.95 * 0.12, abs=0.005)
    np.testing.assert_allclose(shape_points(hand).mean(axis=0), hand_centre, atol=0.002)
    # Cut along the forearm instead, the same seed finds only the part of the hand near
    # the forearm's line.
    straight = cut_hand(arm, WRIST, FOREARM_DIRECTION, hand_centre, LENGTH_M, RADIUS_M,
                        BAND_M, CUT_M, NO_CAPSULES, 20)
    assert straight is None or np.linalg.norm(straight.position - hand_centre) > 0.02


def test_cut_needs_min_pixels():
    arm = _points_of(_straight_scene())
    expected = _expected_count(math.pi * HAND_RADIUS_M ** 2)
    assert cut_hand(arm, WRIST, FOREARM_DIRECTION, HAND_CENTRE, LENGTH_M, RADIUS_M, BAND_M,
                    CUT_M, NO_CAPSULES, int(1.2 * expected)) is None
    assert cut_hand(arm, WRIST, FOREARM_DIRECTION, HAND_CENTRE, LENGTH_M, RADIUS_M, BAND_M,
                    CUT_M, NO_CAPSULES, int(0.8 * expected)) is not None


def _brute_force_ball(depth, mask, origin, centre, radius_m):
    """The crop's body pixels within the ball, as image (rows, cols) and points."""
    rows, cols = np.nonzero(mask & (depth > 0))
    z = depth[rows, cols].astype(np.float64)
    image_rows, image_cols = rows + origin[0], cols + origin[1]
    points = np.stack([(image_cols - KINECT.cx) * z / KINECT.fx,
                       (image_rows - KINECT.cy) * z / KINECT.fy, z], axis=-1)
    inside = np.linalg.norm(points - centre, axis=1) <= radius_m
    return image_rows[inside], image_cols[inside], points[inside]


def test_arm_points_are_the_pixels_inside_the_ball():
    rng = np.random.default_rng(11)
    origin = (150, 200)
    depth = rng.uniform(1.5, 2.1, size=(120, 160)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.1] = 0.0
    mask = rng.random(depth.shape) < 0.7
    # The ball around the crop pixel (60, 80) at 1.8 m.
    centre = KINECT.back_project(np.array(280.0), np.array(210.0), np.array(1.8))
    arm = arm_points(depth, mask, origin, KINECT, centre, 0.3)
    rows, cols, points = _brute_force_ball(depth, mask, origin, centre, 0.3)
    assert 100 < len(rows) < int((mask & (depth > 0)).sum()) - 100
    np.testing.assert_array_equal(arm.rows, rows)
    np.testing.assert_array_equal(arm.cols, cols)
    np.testing.assert_allclose(arm.points, points, atol=1e-9)
    assert arm.count == len(rows)
    assert arm.metres_per_pixel == pytest.approx(1.8 / KINECT.fx)
    # The image rows and columns hold the points' projections.
    np.testing.assert_allclose(KINECT.project(arm.points), np.stack([cols, rows], axis=-1),
                               atol=1e-6)


def test_arm_points_of_a_ball_outside_the_crop_are_none():
    depth = np.full((50, 50), 1.8, dtype=np.float32)
    far = np.array([1.5, 0.0, 1.8])
    assert arm_points(depth, depth > 0, (0, 0), KINECT, far, 0.3).count == 0


def test_arm_points_of_a_ball_off_the_optical_axis():
    # A ball 30 cm round 2.1 m away, centred on image column 448: its outer limb reaches
    # column 511, the window ends near column 508.
    centre = KINECT.back_project(np.array(448.0), np.array(205.0), np.array(2.1))
    radius = 0.3
    depth = np.zeros((KINECT.height, KINECT.width), dtype=np.float32)
    row, col = 205, 510
    ray = np.array([(col - KINECT.cx) / KINECT.fx, (row - KINECT.cy) / KINECT.fy, 1.0])
    # The depth at which the pixel's ray passes nearest the centre.
    depth[row, col] = (centre @ ray) / (ray @ ray)
    rows, cols, _ = _brute_force_ball(depth, depth > 0, (0, 0), centre, radius)
    assert list(zip(rows, cols)) == [(row, col)]
    arm = arm_points(depth, depth > 0, (0, 0), KINECT, centre, radius)
    assert list(zip(arm.rows, arm.cols)) == [(row, col)]


def test_points_around_arm_reach_a_hand_beyond_the_forearm():
    depth = _straight_scene()
    region = BodyRegion(Roi(0, 0, depth.shape[0], depth.shape[1]), depth > 0, depth, 'test',
                        depth)
    forearm = float(np.linalg.norm(WRIST - ELBOW))
    around = points_around_arm(region, KINECT, ELBOW, forearm)
    expected = _points_of(depth, ELBOW, forearm + 0.25)
    assert around.count == expected.count > 0
    np.testing.assert_array_equal(around.points, expected.points)
    # Without the reach beyond the forearm the hand's far side is left out.
    assert points_around_arm(region, KINECT, ELBOW, forearm, 0.0).count < around.count


def test_points_around_arm_are_gathered_once_per_region_and_question():
    depth = _straight_scene()
    region = BodyRegion(Roi(0, 0, depth.shape[0], depth.shape[1]), depth > 0, depth, 'test',
                        depth)
    forearm = float(np.linalg.norm(WRIST - ELBOW))
    around = points_around_arm(region, KINECT, ELBOW, forearm)
    assert points_around_arm(region, KINECT, ELBOW.copy(), forearm) is around
    near = points_around_arm(region, KINECT, ELBOW, forearm, near=(WRIST, 0.1))
    assert near is not around and 0 < near.count < around.count
    assert points_around_arm(region, KINECT, ELBOW, forearm, near=(WRIST, 0.1)) is near
    assert points_around_arm(region, KINECT, ELBOW + 0.01, forearm) is not around
    # Another region (its own depth) gathers its own points.
    other = BodyRegion(region.roi, region.mask, depth, 'test', np.zeros_like(depth))
    assert points_around_arm(other, KINECT, ELBOW, forearm).count == 0


def test_a_hand_found_only_at_the_arm_end_must_lie_near_the_trackers_guess():
    guess = np.array([0.1, -0.2, 1.2])
    offset = np.array([0.0, 0.6, 0.8])      # a unit direction
    assert near_guess(guess + (LOST_HAND_REACH_M - 1e-6) * offset, guess)
    assert not near_guess(guess + (LOST_HAND_REACH_M + 1e-6) * offset, guess)
    assert not near_guess(guess, np.full(3, np.nan))


def test_arm_points_kept_are_the_kept_points_in_order_and_all_kept_is_the_same_object():
    arm = ArmPoints(np.arange(12, dtype=np.float64).reshape(4, 3), np.array([5, 6, 7, 8]),
                    np.array([1, 2, 3, 4]), 0.002)
    kept = arm.kept(np.array([True, False, True, False]))
    np.testing.assert_array_equal(kept.points, arm.points[[0, 2]])
    np.testing.assert_array_equal(kept.rows, [5, 7])
    np.testing.assert_array_equal(kept.cols, [1, 3])
    assert kept.metres_per_pixel == 0.002 and kept.count == 2
    assert arm.kept(np.ones(4, dtype=bool)) is arm
    assert arm.kept(np.zeros(4, dtype=bool)).count == 0
