"""Tests of kinhand_ros.core.hand_track: a hand's track as the seed and gate of its search."""

import numpy as np
import pytest

from kinhand_ros.core.hand_track import (MAX_HAND_SPEED_MPS, MAX_TRACK_AGE_S, MIN_GATE_M,
                                         HandTrack)

START = np.array([0.3, 0.1, 1.8])
ELBOW = np.array([0.25, 0.3, 1.9])


def test_a_new_track_predicts_nothing_and_gates_at_the_minimum():
    track = HandTrack()
    assert track.predict(0.0) is None
    assert track.gate(5.0) == MIN_GATE_M
    np.testing.assert_array_equal(track.velocity, np.zeros(3))


def test_prediction_moves_with_the_smoothed_velocity():
    track = HandTrack()
    track.update(START, 10.0)
    np.testing.assert_allclose(track.predict(10.0), START)
    # The first update has no velocity: the hand is expected where it was.
    np.testing.assert_allclose(track.predict(10.2), START)
    track.update(START + np.array([0.1, 0.0, 0.0]), 10.1)
    # Measured 1 m/s; half of it is taken (from zero), half of that is predicted.
    np.testing.assert_allclose(track.velocity, [0.5, 0.0, 0.0])
    np.testing.assert_allclose(track.predict(10.3), START + np.array([0.1 + 0.2 * 0.25, 0, 0]))
    track.update(START + np.array([0.2, -0.1, 0.0]), 10.2)
    # Measured (1, -1) m/s: velocity (0.5, 0) + 0.5 * ((1, -1) - (0.5, 0)).
    np.testing.assert_allclose(track.velocity, [0.75, -0.5, 0.0])


def test_gate_grows_with_the_elapsed_time_never_below_the_minimum():
    track = HandTrack()
    track.update(START, 1.0)
    assert track.gate(1.0) == MIN_GATE_M
    assert track.gate(1.01) == MIN_GATE_M
    # A time before the track's own is no elapsed time.
    assert track.gate(0.5) == MIN_GATE_M
    assert track.gate(1.1) == pytest.approx(0.4)
    assert track.gate(1.25) == pytest.approx(1.0)
    gates = [track.gate(1.0 + elapsed) for elapsed in np.linspace(0.0, 1.0, 21)]
    assert all(later >= earlier for earlier, later in zip(gates, gates[1:]))
    assert gates[-1] == pytest.approx(MAX_HAND_SPEED_MPS)


def test_an_old_track_predicts_nothing():
    track = HandTrack()
    track.update(START, 2.0)
    assert track.predict(2.0 + MAX_TRACK_AGE_S) is not None
    assert track.predict(2.0 + MAX_TRACK_AGE_S + 1e-3) is None
    assert track.predict(1.99) is None
    # An update after the gap starts again without the old velocity.
    track.update(START + np.array([0.05, 0.0, 0.0]), 2.1)
    assert track.velocity[0] > 0.0
    track.update(START, 3.0)
    np.testing.assert_array_equal(track.velocity, np.zeros(3))
    np.testing.assert_allclose(track.predict(3.1), START)


@pytest.mark.parametrize('bad', [[np.nan, 0.0, 1.8], [0.3, np.inf, 1.8], [0.3, 0.1, -np.inf]])
def test_non_finite_updates_are_ignored(bad):
    track = HandTrack()
    track.update(START, 1.0)
    track.update(START + np.array([0.03, 0.0, 0.0]), 1.03)
    velocity = track.velocity.copy()
    track.update(np.array(bad), 1.06)
    np.testing.assert_allclose(track.position, START + np.array([0.03, 0.0, 0.0]))
    np.testing.assert_array_equal(track.velocity, velocity)
    assert track.stamp_s == 1.03
    fresh = HandTrack()
    fresh.update(np.array(bad), 1.0)
    assert fresh.position is None and fresh.predict(1.0) is None


def test_update_keeps_its_own_copy():
    track = HandTrack()
    position = START.copy()
    track.update(position, 1.0)
    position[0] = 9.0
    np.testing.assert_allclose(track.predict(1.0), START)


def test_reset_forgets_the_track():
    track = HandTrack()
    track.update(START, 1.0)
    track.update(START + np.array([0.1, 0.0, 0.0]), 1.1)
    track.reset()
    assert track.position is None
    assert track.predict(1.1) is None
    assert track.gate(1.3) == MIN_GATE_M
    np.testing.assert_array_equal(track.velocity, np.zeros(3))
    # After a reset the next update starts without a velocity.
    track.update(START, 1.2)
    np.testing.assert_array_equal(track.velocity, np.zeros(3))


def test_a_guess_repeated_to_the_last_bit_has_not_moved():
    track = HandTrack()
    guess = np.array([0.1, 0.2, 1.5])
    assert track.guess_moved(guess)            # the first one seen
    assert not track.guess_moved(guess.copy())
    assert track.guess_moved(guess + [1e-6, 0.0, 0.0])
    track.reset()
    assert track.guess_moved(guess + [1e-6, 0.0, 0.0])


def test_a_guess_repeated_to_the_last_bit_is_held():
    track = HandTrack()
    assert not track.guess_held(START)          # the first guess seen
    assert track.guess_held(START.copy())
    assert not track.guess_held(START + 1e-9)   # a live joint's noise
    assert track.guess_held(START + 1e-9)
    track.reset()
    assert not track.guess_held(START + 1e-9)


def test_coasting_counts_the_track_s_own_predictions_until_a_hand_is_taken():
    track = HandTrack()
    track.update(START, 1.0)
    track.update(START + np.array([0.03, 0.0, 0.0]), 1.1)
    for count in (1, 2):
        stamp = 1.1 + 0.1 * count
        track.coast(track.predict(stamp), stamp)
        assert track.coasted == count
    # A hand taken from its own prediction slows the track down.
    assert 0.0 < track.velocity[0] < 0.15
    track.update(START, 1.5)
    assert track.coasted == 0
    track.coast(START, 1.6)
    track.reset()
    assert track.coasted == 0


def test_guess_held_is_array_equal_to_the_last_bit():
    track = HandTrack()
    guess = np.array([0.1, 0.2, 1.5])
    assert not track.guess_held(guess)
    assert track.guess_held(guess.copy())
    assert not track.guess_held(np.nextafter(guess, 2.0))
    frozen_nan = np.array([np.nan, 0.2, 1.5])
    track.guess_held(frozen_nan)
    assert not track.guess_held(frozen_nan.copy())      # NaN equals nothing, as in numpy
    assert track.guess_moved(guess)                     # the first guess counts as moved
    assert not track.guess_moved(guess.copy())


def test_the_velocity_is_numpy_s_smoothing_to_the_last_bit():
    rng = np.random.default_rng(3)
    track, velocity = HandTrack(), np.zeros(3)
    previous, stamp = START.copy(), 0.0
    track.update(previous, stamp)
    for _ in range(50):
        position, last_stamp = previous + rng.normal(0.0, 0.02, 3), stamp
        stamp += float(rng.uniform(0.01, 0.1))
        track.update(position, stamp)
        velocity = velocity + 0.5 * ((position - previous) / (stamp - last_stamp) - velocity)
        assert np.array_equal(track.velocity, velocity)
        previous = position


def test_a_jittering_guess_is_frozen_once_a_frame_and_forgotten_with_the_track():
    track = HandTrack()
    assert not track.guess_frozen(START, True, ELBOW, 1.0)
    jittered = START + np.array([0.004, -0.003, 0.005])
    assert track.guess_frozen(jittered, False, ELBOW + [0.05, 0.0, 0.0], 1.033)
    # A second look at the frame repeats the answer, whatever it is shown.
    assert track.guess_frozen(START + np.array([0.2, 0.0, 0.0]), False, ELBOW, 1.033)
    assert not track.guess_frozen(START + np.array([0.05, 0.0, 0.0]), False, ELBOW, 1.067)
    track.reset()
    assert not track.guess_frozen(jittered, False, ELBOW, 1.1)
