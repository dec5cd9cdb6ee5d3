"""Tests of kinhand_ros.core.frozen_guess: a frozen INFERRED guess told by its motion."""

import numpy as np

from kinhand_ros.core.frozen_guess import NOISE_M, STILL_M, FrozenGuess

START = np.array([0.2, -0.1, 2.0])


def test_a_guess_repeated_to_the_bit_is_frozen_and_a_tracked_joint_never():
    test = FrozenGuess()
    assert not test.observe(START, True)
    assert not test.observe(START, True)                     # TRACKED: never frozen
    assert test.observe(START, False) and test.observe(START, False)
    assert test.frames == 2
    assert not test.observe(START, True) and test.frames == 0


def test_a_guess_jittering_around_where_it_stood_is_frozen():
    rng = np.random.default_rng(3)
    test = FrozenGuess()
    test.observe(START, True)
    steps = []
    for _ in range(30):
        guess = START + rng.normal(0.0, 0.004, 3)
        steps.append(np.linalg.norm(guess - test.previous))
        assert test.observe(guess, False)
    assert test.frames == 30 and np.mean(steps) > 5 * STILL_M


def test_a_drifting_guess_is_not_frozen_once_it_left_the_bound_even_if_it_slows():
    test = FrozenGuess()
    test.observe(START, True)
    step = np.array([0.0, -0.6 * NOISE_M, 0.0])
    assert test.observe(START + step, False)                  # not yet told from jitter
    assert not test.observe(START + 3 * step, False)
    assert not test.observe(START + 3.5 * step, False)        # back within NOISE_M of the last
    assert not test.observe(START + 3.5 * step + [0, 0, 0.005], False)
    test.observe(START, True)                                 # a new spell
    assert test.observe(START + [0.0, 0.0, 0.01], False)


def test_a_spell_without_a_tracked_start_is_anchored_at_its_first_guess():
    test = FrozenGuess()
    assert not test.observe(START, False)
    assert test.observe(START + [0.01, 0.0, 0.0], False)
    assert not test.observe(np.full(3, np.nan), False) and test.frames == 0
    assert not test.observe(START, False)


def test_a_tracker_seen_repeating_its_guesses_is_held_to_the_bit():
    test = FrozenGuess()
    test.observe(START, True)
    assert test.observe(START, False) and test.repeats       # repeated: held to the bit
    test.observe(START, True)
    assert not test.observe(START + [0.0, 0.0, 0.005], False)  # a step is a move now
    assert test.observe(START + [0.0, 0.0, 0.005], False)
