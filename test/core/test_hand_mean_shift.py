"""Tests of the hand search's compiled mean shift (``core/hand_mean_shift``)."""

import math

import numpy as np

from kinhand_ros.core.hand_mean_shift import grown_hand, guesses_across, mean_shift, within

_STEPS = np.array([2.0, 1.5, 1.0])


def _cluster(centre: tuple, count: int, spread: float, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(centre, spread, (count, 2))


def test_within_is_hypot_at_and_beside_the_reach():
    for across, other in ((0.03, 0.04), (0.3, 0.4), (1e-3, 0.0), (0.02, -0.05)):
        reach = math.hypot(across, other)
        assert within(across, other, reach) == (math.hypot(across, other) <= reach)
        assert within(across, other, reach * (1 + 1e-6))
        assert not within(across, other, reach * (1 - 1e-6))


def test_guesses_are_the_starts_across_then_region_b():
    basis = np.eye(3)
    starts = np.array([[0.0, 0.1, 0.2], [0.0, -0.3, 0.4]])
    guess_re, guess_im = guesses_across(starts, basis, 4, 0.8, 1.2)
    np.testing.assert_array_equal(guess_re, [0.1, -0.3, 0.2])
    np.testing.assert_array_equal(guess_im, [0.2, 0.4, 0.3])
    guess_re, _ = guesses_across(starts, basis, 0, 0.0, 0.0)
    assert guess_re.size == 2


def test_mean_shift_ends_on_the_larger_cluster_from_either_guess():
    small = _cluster((0.0, 0.0), 30, 0.005, 1)
    large = _cluster((0.05, 0.0), 80, 0.005, 2)
    kept = np.vstack([small, large])
    for guesses in (([0.001, 0.049], [0.0, 0.0]), ([0.049, 0.001], [0.0, 0.0])):
        count, centre_re, centre_im, *_ = mean_shift(
            kept[:, 0].copy(), kept[:, 1].copy(), np.array(guesses[0]), np.array(guesses[1]),
            0.01, _STEPS)
        assert count > 40   # more than the small cluster holds
        assert abs(centre_re - 0.05) < 0.003 and abs(centre_im) < 0.003


def test_mean_shift_without_pixels_near_any_guess_finds_nothing():
    kept = _cluster((0.5, 0.5), 20, 0.005, 3)
    count, *_ = mean_shift(kept[:, 0].copy(), kept[:, 1].copy(), np.array([0.0]),
                           np.array([0.0]), 0.01, _STEPS)
    assert count == 0


def test_grown_hand_takes_pixels_near_the_core_in_depth_only():
    kept_re = np.array([0.0, 0.001, 0.02, 0.02, 0.2])
    kept_im = np.zeros(5)
    kept_z = np.array([1.0, 1.0, 1.01, 1.3, 1.0])
    hand = grown_hand(kept_re, kept_im, kept_z, 2, 0.0005, 0.0, 0.0005, 0.0, 0.005, 0.05,
                      0.03)
    np.testing.assert_array_equal(hand, [True, True, True, False, False])
    core_only = grown_hand(kept_re, kept_im, kept_z, 2, 0.0005, 0.0, 0.0005, 0.0, 0.005,
                           0.0, 0.03)
    np.testing.assert_array_equal(core_only, [True, True, False, False, False])
