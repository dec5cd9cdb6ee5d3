"""Tests of kinhand_ros.core.arm_following: the arm followed from the elbow to its end."""

import numpy as np
import pytest
from flat_scene import KINECT, bar, disc, plane, render

from kinhand_ros.core.arm_following import ArmGeometry, arm_candidates, follow_arm, wrist_fits_arm
from kinhand_ros.core.hand_cut import ArmPoints, arm_points

ARM_DEPTH_M = 1.8
TORSO_DEPTH_M = 2.0
# Between the arm and the torso, as the body's Otsu split would put it.
SPLIT_M = 1.9
# A hanging upper arm (38 cm), a forearm held out sideways (22 cm) and a hand 6 cm beyond
# the wrist, all 20 cm in front of the torso.
SHOULDER = np.array([0.15, -0.33, ARM_DEPTH_M])
ELBOW = np.array([0.15, 0.05, ARM_DEPTH_M])
FOREARM_M = 0.22
OUT = np.array([1.0, 0.0, 0.0])
WRIST = ELBOW + FOREARM_M * OUT
HAND = ELBOW + 0.28 * OUT
HAND_RADIUS_M = 0.045
# The reach of forearm and hand (forearm + 20 cm) and a margin, as arm_correction uses.
BALL_M = FOREARM_M + 0.25
MIN_PIXELS = 30


def _arm_scene(*extra) -> ArmPoints:
    depth = render((plane(TORSO_DEPTH_M), bar(SHOULDER, ELBOW, 0.04), bar(ELBOW, WRIST, 0.03),
                    disc(HAND, HAND_RADIUS_M)) + tuple(extra))
    return arm_points(depth, depth > 0, (0, 0), KINECT, ELBOW, BALL_M)


def _geometry(front_m: float = SPLIT_M, shoulder: np.ndarray = SHOULDER,
              other_upper_arm=None) -> ArmGeometry:
    return ArmGeometry(shoulder, ELBOW, FOREARM_M, front_m, other_upper_arm)


@pytest.fixture(scope='module')
def arm() -> ArmPoints:
    return _arm_scene()


def test_follow_arm_finds_the_hand_at_the_arm_end_in_front_of_the_torso(arm):
    end = follow_arm(arm, _geometry(), None, 0.1, MIN_PIXELS)
    assert end is not None
    assert end.in_front and not end.tracked
    assert np.linalg.norm(end.hand - HAND) < 0.015
    # The wrist is on the line from the elbow to the hand, a forearm from the elbow.
    assert np.linalg.norm(end.wrist - ELBOW) == pytest.approx(FOREARM_M, abs=1e-9)
    assert np.linalg.norm(end.wrist - WRIST) < 0.01
    np.testing.assert_allclose(end.direction, OUT, atol=0.05)
    assert np.linalg.norm(end.direction) == pytest.approx(1.0)
    # The end's points: at least the 6 cm ball's share of the hand disc.
    assert end.count >= 0.8 * np.pi * HAND_RADIUS_M ** 2 / (ARM_DEPTH_M / KINECT.fx) ** 2


def test_follow_arm_puts_a_near_hands_wrist_just_before_it(arm):
    # Told the forearm is longer than the reach to the hand's centre (a bent or foreshortened
    # arm), the wrist lies 4 cm before that centre on the line from the elbow.
    long_forearm = ArmGeometry(SHOULDER, ELBOW, 0.40, SPLIT_M)
    end = follow_arm(arm, long_forearm, None, 0.1, MIN_PIXELS)
    assert end is not None
    reach = np.linalg.norm(end.hand - ELBOW)
    assert np.linalg.norm(end.wrist - ELBOW) == pytest.approx(reach - 0.04, abs=1e-9)
    np.testing.assert_allclose(end.direction, OUT, atol=0.05)


def test_follow_arm_prefers_the_points_in_front_of_the_body(arm):
    # The torso 20 cm behind reaches 37 cm sideways within the forearm's reach of the
    # elbow, farther than the hand (32.5 cm): without a split its ring is the arm's end.
    behind = follow_arm(arm, _geometry(front_m=np.nan), None, 0.1, MIN_PIXELS)
    assert behind is not None and not behind.in_front
    assert behind.hand[2] > ARM_DEPTH_M + 0.1
    assert np.linalg.norm(behind.hand - HAND) > 0.1
    # A split nothing lies in front of: the front points are too few and all points count.
    nothing_in_front = follow_arm(arm, _geometry(front_m=1.7), None, 0.1, MIN_PIXELS)
    assert nothing_in_front is not None and not nothing_in_front.in_front
    np.testing.assert_allclose(nothing_in_front.hand, behind.hand)


def test_follow_arm_ignores_the_upper_arm(arm):
    # Told the upper arm hangs the other way, the end is found up the upper arm (its
    # shoulder end is 38 cm from the elbow, the hand's far side 32.5 cm).
    wrong_shoulder = ELBOW + (ELBOW - SHOULDER)
    fooled = follow_arm(arm, _geometry(shoulder=wrong_shoulder), None, 0.1, MIN_PIXELS)
    assert fooled is not None
    assert abs(fooled.hand[0] - SHOULDER[0]) < 0.04
    assert fooled.hand[1] < ELBOW[1] - 0.15
    end = follow_arm(arm, _geometry(), None, 0.1, MIN_PIXELS)
    assert np.linalg.norm(end.hand - HAND) < 0.015


def test_follow_arm_ignores_the_other_upper_arm():
    # The other arm's upper arm in front of the torso, up to 39 cm from this elbow.
    other = np.array([[-0.10, -0.25, ARM_DEPTH_M], [-0.10, 0.10, ARM_DEPTH_M]])
    arm = _arm_scene(bar(other[0], other[1], 0.04))
    fooled = follow_arm(arm, _geometry(), None, 0.1, MIN_PIXELS)
    assert fooled is not None and fooled.hand[0] < ELBOW[0] - 0.1
    end = follow_arm(arm, _geometry(other_upper_arm=other), None, 0.1, MIN_PIXELS)
    assert np.linalg.norm(end.hand - HAND) < 0.015


def test_follow_arm_is_gated_by_the_prediction(arm):
    near = follow_arm(arm, _geometry(), HAND + np.array([0.03, 0.0, 0.0]), 0.1, MIN_PIXELS)
    assert near is not None and near.tracked
    assert np.linalg.norm(near.hand - HAND) < 0.015
    # No arm point within a hand's radius of a prediction 35 cm below the hand.
    assert follow_arm(arm, _geometry(), HAND + np.array([0.0, 0.35, 0.0]), 0.1,
                      MIN_PIXELS) is None
    # Predicted on the middle of the forearm, the hand 15 cm away is beyond the gate: the
    # end is the forearm's points there, not a jump to the hand.
    middle = ELBOW + 0.13 * OUT
    held = follow_arm(arm, _geometry(), middle, 0.1, MIN_PIXELS)
    assert held is not None and held.tracked
    assert np.linalg.norm(held.hand - middle) < 0.03
    assert np.linalg.norm(held.hand - HAND) > 0.1


def test_follow_arm_needs_min_pixels(arm):
    assert follow_arm(arm, _geometry(), None, 0.1, 100000) is None
    empty = ArmPoints(np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0, np.int64), 0.005)
    assert follow_arm(empty, _geometry(), None, 0.1, 1) is None


def test_arm_candidates_keep_forearm_and_hand_only():
    mid_upper = (SHOULDER + ELBOW) / 2.0
    other = np.array([[-0.15, -0.25, ARM_DEPTH_M], [-0.15, 0.10, ARM_DEPTH_M]])
    points = np.array([
        ELBOW + 0.05 * OUT,                       # the elbow's own points
        ELBOW + 0.10 * OUT,                       # forearm
        ELBOW + 0.41 * OUT,                       # within forearm + 20 cm
        ELBOW + 0.43 * OUT,                       # beyond it
        mid_upper,                                # on the upper arm
        mid_upper + np.array([0.05, 0.0, 0.0]),   # inside its 6 cm capsule
        mid_upper + np.array([0.07, 0.0, 0.0]),   # outside it
        np.array([-0.15, 0.0, ARM_DEPTH_M]),      # on the other upper arm
        np.array([-0.06, 0.0, ARM_DEPTH_M]),      # inside its 10 cm capsule
        np.array([-0.04, 0.0, ARM_DEPTH_M]),      # outside it
    ])
    arm = ArmPoints(points, np.zeros(len(points), np.int64), np.zeros(len(points), np.int64),
                    0.005)
    keep, distance = arm_candidates(arm, _geometry())
    np.testing.assert_array_equal(keep, [False, True, True, False, False, False, True, True,
                                         True, True])
    np.testing.assert_allclose(distance, np.linalg.norm(points - ELBOW, axis=1))
    keep, _ = arm_candidates(arm, _geometry(other_upper_arm=other))
    np.testing.assert_array_equal(keep, [False, True, True, False, False, False, True, False,
                                         False, True])


def test_wrist_fits_arm_accepts_a_wrist_on_the_arm_at_the_forearm_length(arm):
    assert wrist_fits_arm(arm, ELBOW, FOREARM_M, WRIST)
    # 4 cm too far, still on the arm's points (the hand): within the length tolerance.
    assert wrist_fits_arm(arm, ELBOW, FOREARM_M, ELBOW + 0.26 * OUT)


def test_wrist_fits_arm_refuses_a_wrist_off_the_arm_or_drifted_toward_the_hip():
    # The hip beside the hanging arm, 13 cm below the elbow.
    hip = ELBOW + np.array([0.0, 0.13, 0.05])
    arm = _arm_scene(disc(hip, 0.06))
    # Frozen where the arm hung before: the forearm's length below the elbow, past the hip,
    # in front of the torso, on no point.
    frozen = ELBOW + np.array([0.0, FOREARM_M, 0.0])
    assert not wrist_fits_arm(arm, ELBOW, FOREARM_M, frozen)
    # Drifted onto the hip: on the body's points, but 9 cm short of the forearm.
    assert not wrist_fits_arm(arm, ELBOW, FOREARM_M, hip)
    assert wrist_fits_arm(arm, ELBOW, float(np.linalg.norm(hip - ELBOW)), hip)
    # On the hand, 8 cm beyond the forearm length (a wrist may be 7 cm off it).
    assert not wrist_fits_arm(arm, ELBOW, FOREARM_M, ELBOW + (FOREARM_M + 0.08) * OUT)
    empty = ArmPoints(np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0, np.int64), 0.005)
    assert not wrist_fits_arm(empty, ELBOW, FOREARM_M, WRIST)


def _reference_near(points, start, end, radius_m, max_fraction=1.0):
    """The numpy code the compiled step replaced (arm_following before the kernel)."""
    segment = end - start
    length_sq = max(float(segment @ segment), 1e-12)
    fraction = np.clip((points - start) @ segment / length_sq, 0.0, 1.0)
    offset = points - start - fraction[:, None] * segment
    return (np.einsum('ij,ij->i', offset, offset) <= radius_m ** 2) & (fraction < max_fraction)


def _reference_shift(points, start):
    centre, count = start, 0
    for _ in range(4):
        offsets = points - centre
        near = np.einsum('ij,ij->i', offsets, offsets) <= 0.06 ** 2
        if not near.any():
            break
        centre, count = points[near].mean(axis=0), int(near.sum())
    return centre, count


def _reference_follow(arm, geometry, prediction, gate_m, min_pixels):
    """(hand, count, in_front) of the numpy follow_arm, or None."""
    points = arm.points
    distance = np.linalg.norm(points - geometry.elbow, axis=1)
    keep = (distance >= 0.08) & (distance <= geometry.forearm_m + 0.20)
    keep &= ~_reference_near(points, geometry.shoulder, geometry.elbow, 0.06, 0.9)
    if geometry.other_upper_arm is not None:
        keep &= ~_reference_near(points, *geometry.other_upper_arm, 0.10)
    in_front = False
    if np.isfinite(geometry.front_depth_m):
        front = keep & (points[:, 2] < geometry.front_depth_m - 0.02)
        if front.sum() >= min_pixels:
            keep, in_front = front, True
    if keep.sum() < min_pixels:
        return None
    chosen, reach = points[keep], distance[keep]
    end = reach >= np.percentile(reach, 90.0) - 0.06
    hand, count = _reference_shift(chosen, chosen[end].mean(axis=0))
    if prediction is not None and np.linalg.norm(hand - prediction) > gate_m:
        hand, count = _reference_shift(chosen, prediction)
        if count == 0 or np.linalg.norm(hand - prediction) > gate_m:
            return None
    return None if count < min_pixels else (hand, count, in_front)


@pytest.mark.parametrize('front_m', [SPLIT_M, np.nan, 1.7])
def test_follow_arm_gives_what_the_numpy_code_gave(front_m):
    # The compiled step sums its products left to right where numpy's BLAS and einsum
    # round in their own order: the same ends, to the last bits.
    other = np.array([[-0.10, -0.25, ARM_DEPTH_M], [-0.10, 0.10, ARM_DEPTH_M]])
    rng = np.random.default_rng(4)
    arm = _arm_scene(bar(other[0], other[1], 0.04))
    noisy = ArmPoints(arm.points + rng.normal(scale=0.004, size=arm.points.shape), arm.rows,
                      arm.cols, arm.metres_per_pixel)
    for points in (arm, noisy):
        for geometry in (_geometry(front_m), _geometry(front_m, other_upper_arm=other),
                         _geometry(front_m, shoulder=ELBOW + (ELBOW - SHOULDER))):
            for prediction in (None, HAND + 0.03 * OUT, ELBOW + 0.13 * OUT,
                               HAND + np.array([0.0, 0.35, 0.0])):
                expected = _reference_follow(points, geometry, prediction, 0.1, MIN_PIXELS)
                end = follow_arm(points, geometry, prediction, 0.1, MIN_PIXELS)
                assert (end is None) == (expected is None)
                if end is not None:
                    np.testing.assert_allclose(end.hand, expected[0], rtol=0, atol=1e-12)
                    assert (end.count, end.in_front) == expected[1:]


def test_follow_arm_does_not_depend_on_what_it_followed_before(arm):
    # The compiled step's working memory is kept from call to call: an arm followed after a
    # larger one (memory holding its points) or a smaller one ends where it ends alone.
    first = follow_arm(arm, _geometry(), None, 0.1, MIN_PIXELS)
    depth = render((plane(TORSO_DEPTH_M), bar(SHOULDER, ELBOW, 0.04), bar(ELBOW, WRIST, 0.03),
                    disc(HAND, HAND_RADIUS_M)))
    torso = arm_points(depth, depth > 0, (0, 0), KINECT, ELBOW, BALL_M + 0.2)
    few = ArmPoints(arm.points[::7], arm.rows[::7], arm.cols[::7], arm.metres_per_pixel)
    alone = follow_arm(few, _geometry(), None, 0.1, 5)
    assert torso.count > arm.count > few.count
    for before in (torso, few, arm):
        follow_arm(before, _geometry(), None, 0.1, MIN_PIXELS)
        again = follow_arm(arm, _geometry(), None, 0.1, MIN_PIXELS)
        np.testing.assert_array_equal(again.hand, first.hand)
        assert again.count == first.count
        after = follow_arm(few, _geometry(), None, 0.1, 5)
        np.testing.assert_array_equal(after.hand, alone.hand)
