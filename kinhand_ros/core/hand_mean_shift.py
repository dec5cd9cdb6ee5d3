"""The compiled mean shift of the hand search (step 4), called by ``hand_kernels``.

Over the kept pixels' coordinates across the forearm (beyond the wrist cut, outside the
excluded parts), a hand-shaped cylinder is moved from each guess to the mean of the pixels
it holds, its reach narrowing step by step; the guess that ends on the most pixels gives
the hand's narrow core, which is then grown to the whole hand around it.
"""

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def within(across: float, other: float, reach: float) -> bool:
    """``math.hypot(across, other) <= reach``, with hypot only where the plain squared sum
    is too close to tell (within a relative 1e-9, far beyond the rounding of either)."""
    squared = across * across + other * other
    limit = reach * reach
    if squared < limit * (1.0 - 1e-9):
        return True
    if squared > limit * (1.0 + 1e-9):
        return False
    return math.hypot(across, other) <= reach


@numba.njit(cache=True, nogil=True)
def guesses_across(starts: np.ndarray, basis: np.ndarray, front_count: int, front_re: float,
                   front_im: float):
    """The mean shift's starting points across the forearm: every start, then region B's
    centroid (its sums over ``front_count`` pixels) where region B holds any.

    Returns:
        (guess_re, guess_im), each (G,).
    """
    guesses = starts.shape[0] + (1 if front_count > 0 else 0)
    guess_re = np.empty(guesses, np.float64)
    guess_im = np.empty(guesses, np.float64)
    for guess in range(starts.shape[0]):
        start = starts[guess]
        guess_re[guess] = basis[1, 0] * start[0] + basis[1, 1] * start[1] + basis[1, 2] * start[2]
        guess_im[guess] = basis[2, 0] * start[0] + basis[2, 1] * start[1] + basis[2, 2] * start[2]
    if front_count > 0:
        guess_re[guesses - 1] = front_re / front_count
        guess_im[guesses - 1] = front_im / front_count
    return guess_re, guess_im


@numba.njit(cache=True, nogil=True)
def mean_shift(kept_re: np.ndarray, kept_im: np.ndarray, guess_re: np.ndarray,
               guess_im: np.ndarray, kernel: float, kernel_steps: np.ndarray):
    """The mean shift of every guess; the first to end on the most pixels wins.

    Its pixels are those of its last step that found some: that step's centre and reach
    are returned with the final centre, so that the pixels can be marked once (the same
    test, the same pixels).

    Returns:
        (pixel count, final centre re, im, marked centre re, im, marked reach); the count
        0 where no guess holds a pixel.
    """
    best_count = 0
    best_re = 0.0
    best_im = 0.0
    marked_re, marked_im, marked_reach = 0.0, 0.0, 0.0
    for guess in range(guess_re.size):
        centre_re, centre_im = guess_re[guess], guess_im[guess]
        last_count = 0
        last_re, last_im, last_reach = 0.0, 0.0, 0.0
        for step in range(kernel_steps.size):
            reach = kernel * kernel_steps[step]
            step_count = 0
            sum_re = 0.0
            sum_im = 0.0
            for index in range(kept_re.size):
                if within(kept_re[index] - centre_re, kept_im[index] - centre_im, reach):
                    step_count += 1
                    sum_re += kept_re[index]
                    sum_im += kept_im[index]
            if step_count == 0:
                break
            last_count = step_count
            last_re, last_im, last_reach = centre_re, centre_im, reach
            centre_re, centre_im = sum_re / step_count, sum_im / step_count
        if last_count > best_count:
            best_count = last_count
            best_re, best_im = centre_re, centre_im
            marked_re, marked_im, marked_reach = last_re, last_im, last_reach
    return best_count, best_re, best_im, marked_re, marked_im, marked_reach


@numba.njit(cache=True, nogil=True)
def grown_hand(kept_re: np.ndarray, kept_im: np.ndarray, kept_z: np.ndarray, core_count: int,
               centre_re: float, centre_im: float, marked_re: float, marked_im: float,
               marked_reach: float, grow_radius: float, grow_depth: float) -> np.ndarray:
    """(K,) bool: the kept pixels of the hand, its narrow core (within the marked reach of
    the marked centre) grown to the whole hand: within ``grow_radius`` of the core's final
    centre and ``grow_depth`` of the core's median depth (no growing at a radius of 0)."""
    hand = np.zeros(kept_re.size, np.bool_)
    for index in range(kept_re.size):
        hand[index] = within(kept_re[index] - marked_re, kept_im[index] - marked_im,
                             marked_reach)
    if grow_radius > 0:
        core_depths = np.empty(core_count, np.float64)
        filled = 0
        for index in range(kept_re.size):
            if hand[index]:
                core_depths[filled] = kept_z[index]
                filled += 1
        core_depth = np.median(core_depths)
        for index in range(kept_re.size):
            if (not hand[index]
                    and within(kept_re[index] - centre_re, kept_im[index] - centre_im,
                               grow_radius)
                    and abs(kept_z[index] - core_depth) <= grow_depth):
                hand[index] = True
    return hand
