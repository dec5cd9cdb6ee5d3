"""Tests of kinhand_ros.core.frozen_guess: a frozen INFERRED guess told by its motion."""

import numpy as np

from kinhand_ros.core.frozen_guess import ARM_MOVED_M, NOISE_M, STILL_M, FrozenGuess

START = np.array([0.2, -0.1, 2.0])
ELBOW = np.array([0.15, 0.15, 2.05])
# The elbow once the arm moved: a guess that stays put now is frozen.
MOVED_ELBOW = ELBOW + np.array([0.0, 0.0, 1.5 * ARM_MOVED_M])


def test_a_guess_repeated_to_the_bit_is_frozen_and_a_tracked_joint_never():
    test = FrozenGuess()
    assert not test.observe(START, True, ELBOW)
    assert not test.observe(START, True, ELBOW)               # TRACKED: never frozen
    assert test.observe(START, False, ELBOW) and test.observe(START, False)
    assert test.frames == 2
    assert not test.observe(START, True, ELBOW) and test.frames == 0


def test_a_guess_jittering_where_it_stood_is_frozen_once_the_arm_moved():
    rng = np.random.default_rng(3)
    test = FrozenGuess()
    test.observe(START, True, ELBOW)
    steps = []
    for frame in range(30):
        guess = START + rng.normal(0.0, 0.004, 3)
        steps.append(np.linalg.norm(guess - test.previous))
        # Standing still with a still arm tells nothing; once the arm moved, it is frozen.
        assert test.observe(guess, False, ELBOW if frame < 5 else MOVED_ELBOW) == (frame >= 5)
    assert test.frames == 25 and np.mean(steps) > 5 * STILL_M
    assert test.observe(START, False, ELBOW)                  # the arm moved in this spell
    fresh = FrozenGuess()
    fresh.observe(START, True, None)
    assert not fresh.observe(START + [0.0, 0.0, 0.002], False, None)   # no elbow: moved


def test_a_drifting_guess_is_not_frozen_once_it_left_the_bound_even_if_it_slows():
    test = FrozenGuess()
    test.observe(START, True, ELBOW)
    step = np.array([0.0, -0.6 * NOISE_M, 0.0])
    assert test.observe(START + step, False, MOVED_ELBOW)     # not yet told from jitter
    assert not test.observe(START + 3 * step, False, MOVED_ELBOW)
    assert not test.observe(START + 3.5 * step, False, MOVED_ELBOW)   # near the last again
    assert not test.observe(START + 3.5 * step + [0, 0, 0.005], False, MOVED_ELBOW)
    test.observe(START, True, ELBOW)                          # a new spell
    assert test.observe(START + [0.0, 0.0, 0.01], False, MOVED_ELBOW)


def test_a_spell_without_a_tracked_start_is_anchored_at_its_first_guess():
    test = FrozenGuess()
    assert not test.observe(START, False, ELBOW)
    assert test.observe(START + [0.01, 0.0, 0.0], False, MOVED_ELBOW)
    assert not test.observe(np.full(3, np.nan), False, MOVED_ELBOW) and test.frames == 0
    assert not test.observe(START, False, MOVED_ELBOW)


def test_a_tracker_seen_repeating_its_guesses_is_held_to_the_bit():
    test = FrozenGuess()
    test.observe(START, True, ELBOW)
    assert test.observe(START, False, ELBOW) and test.repeats  # repeated: held to the bit
    test.observe(START, True, ELBOW)
    assert not test.observe(START + [0.0, 0.0, 0.005], False, MOVED_ELBOW)   # a step: moved
    assert test.observe(START + [0.0, 0.0, 0.005], False, MOVED_ELBOW)


def test_a_guess_standing_with_a_still_arm_stands_but_is_not_frozen():
    test = FrozenGuess()
    test.observe(START, True, ELBOW)
    assert not test.observe(START + [0.0, 0.006, 0.0], False, ELBOW) and test.standing
    assert not test.observe(START + [0.0, 0.05, 0.0], False, ELBOW) and not test.standing
    assert not test.observe(START, True, ELBOW) and not test.standing
