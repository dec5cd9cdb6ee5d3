"""Medians and quantiles of recent values without ``np.median``'s per-call overhead.

The core takes medians of a few dozen to a hundred values several times per arm and frame
(forearm lengths, learned hand and tracker offsets, hand sizes); a compiled sort of each
column of a ring buffer gives the same values several times faster there (the middle
values are the same whichever way they are found, and the even case averages them as
``np.median`` does). ``quantile_linear`` is ``np.quantile``'s default method compiled, with
numpy's arithmetic, for the quantiles the core takes of a few thousand distances or of a
history's deviations.
"""

import math
from typing import Iterator, Optional

import numba
import numpy as np


def column_medians(values: np.ndarray) -> np.ndarray:
    """``np.median(values, axis=0)`` of a non-empty (n, k) array."""
    return _column_medians(np.ascontiguousarray(values, dtype=np.float64))


@numba.njit(cache=True, nogil=True)
def _column_medians(values: np.ndarray) -> np.ndarray:
    size, width = values.shape
    middle = size // 2
    result = np.empty(width)
    for column in range(width):
        ordered = np.sort(values[:, column])
        if size % 2:
            result[column] = ordered[middle]
        else:
            result[column] = (ordered[middle - 1] + ordered[middle]) / 2.0
    return result


@numba.njit(cache=True, nogil=True)
def quantile_linear(values: np.ndarray, share: float) -> float:
    """``np.quantile(values, share)`` of a non-empty 1-D array, with numpy's arithmetic.

    numpy's 'linear' method: the order statistics around (n - 1) * share, interpolated from
    the nearer one (``a + (b - a) * t`` below half way, ``b - (b - a) * (1 - t)`` from it).
    ``np.percentile(values, q)`` is ``share = q / 100``.
    """
    count = values.shape[0]
    virtual = (count - 1) * share
    if virtual >= count - 1:
        return values.max()
    below = int(math.floor(virtual))
    ordered = np.partition(values, below)
    lower = ordered[below]
    upper = ordered[below + 1:].min()
    gamma = virtual - below
    difference = upper - lower
    if gamma >= 0.5:
        return upper - difference * (1.0 - gamma)
    return lower + difference * gamma


@numba.njit(cache=True, nogil=True)
def _deviation_quantile(values: np.ndarray, centre: float, share: float) -> float:
    if values.shape[0] == 0:
        return np.nan
    return quantile_linear(np.abs(values - centre), share)


def warm_up() -> None:
    """Compile the median and quantile kernels (or load them from numba's cache)."""
    column_medians(np.zeros((2, 3)))
    RecentValues(2).deviation_quantile(0.0, 0.9)


class RecentValues:
    """The most recent values of a bounded history (a ring of rows) and their medians.

    Appending is the only way in; the oldest value goes when the history is full. The
    medians are those of ``np.median`` over the values held, kept until the next append.
    """

    def __init__(self, capacity: int, width: int = 1) -> None:
        """Create an empty history of ``capacity`` values of ``width`` numbers each."""
        self._rows = np.empty((capacity, width), dtype=np.float64)
        self._count = 0
        self._next = 0
        self._medians: Optional[np.ndarray] = None

    def append(self, value) -> None:
        """Add a value (a number, or ``width`` numbers)."""
        self._rows[self._next] = value
        capacity = self._rows.shape[0]
        self._next = (self._next + 1) % capacity
        if self._count < capacity:
            self._count += 1
        self._medians = None

    def clear(self) -> None:
        """Forget every value."""
        self._count = 0
        self._next = 0
        self._medians = None

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator:
        """The values from the oldest: floats for a width of 1, else (width,) arrays."""
        start = self._next if self._count == len(self._rows) else 0
        order = np.roll(np.arange(self._count), -start) if start else range(self._count)
        for index in order:
            row = self._rows[index]
            yield float(row[0]) if row.size == 1 else row.copy()

    def medians(self) -> np.ndarray:
        """(width,) the median of every column of the values held (at least one)."""
        medians = self._medians
        if medians is None:
            # The first rows of the (C-contiguous, float64) ring: the kernel takes them as
            # they are.
            medians = self._medians = _column_medians(self._rows[:self._count])
            medians.flags.writeable = False
        return medians

    def median(self) -> float:
        """The median of the values held (width 1, at least one)."""
        medians = self._medians
        return float((self.medians() if medians is None else medians)[0])

    def deviation_quantile(self, centre: float, share: float) -> float:
        """``np.quantile(np.abs(values - centre), share)`` of the values held (width 1; NaN
        when there are none). A quantile does not depend on the values' order, so the ring
        is read as it lies."""
        return float(_deviation_quantile(self._rows[:self._count, 0], float(centre),
                                         float(share)))
