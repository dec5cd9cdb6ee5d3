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
    history = RecentValues(2)
    history.append(0.0)
    history.medians()
    history.deviation_quantile(0.0, 0.9)


class RecentValues:
    """The most recent values of a bounded history (a ring of rows) and their medians.

    Appending is the only way in; the oldest value goes when the history is full. The
    medians are those of ``np.median`` over the values held, kept until the next append.
    """

    def __init__(self, capacity: int, width: int = 1) -> None:
        """Create an empty history of ``capacity`` values of ``width`` numbers each."""
        # The ring's rows, and one more: the value being added, before it takes its place.
        self._rows = np.empty((capacity + 1, width), dtype=np.float64)
        self._capacity = capacity
        # Each column's values held, in ascending order (np.sort's: NaN last).
        self._sorted = np.empty((width, capacity), dtype=np.float64)
        self._count = 0
        self._next = 0
        self._medians: Optional[np.ndarray] = None

    def append(self, value) -> None:
        """Add a value (a number, or ``width`` numbers)."""
        capacity = self._capacity
        self._rows[capacity] = value
        _take_in(self._rows, self._sorted, self._next, self._count)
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
        start = self._next if self._count == self._capacity else 0
        order = np.roll(np.arange(self._count), -start) if start else range(self._count)
        for index in order:
            row = self._rows[index]
            yield float(row[0]) if row.size == 1 else row.copy()

    def medians(self) -> np.ndarray:
        """(width,) the median of every column of the values held (at least one)."""
        medians = self._medians
        if medians is None:
            medians = self._medians = _sorted_medians(self._sorted, self._count)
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


@numba.njit(cache=True, nogil=True)
def _take_in(rows: np.ndarray, ordered: np.ndarray, index: int, count: int) -> None:
    """The ring's last row (the value added) into row ``index`` of the ``count`` held, and
    into each column's ``ordered`` values: the row it replaces (a full ring's oldest) taken
    out of them first, the same bits, so they hold exactly the values held."""
    capacity = rows.shape[0] - 1
    for column in range(rows.shape[1]):
        values = ordered[column]
        held = count
        if count == capacity:
            old = rows[index, column]
            position = 0
            while position < held - 1 and not _same(values[position], old):
                position += 1
            for later in range(position, held - 1):
                values[later] = values[later + 1]
            held -= 1
        new = rows[capacity, column]
        # After every value it does not sort before (NaN after every number, as np.sort).
        position = held
        while position > 0 and not _before(values[position - 1], new):
            values[position] = values[position - 1]
            position -= 1
        values[position] = new
        rows[index, column] = new


@numba.njit(cache=True, nogil=True)
def _same(first: float, second: float) -> bool:
    """Whether two floats are the same value (NaN as NaN, a zero's sign told apart)."""
    if first != first:
        return second != second
    return first == second and math.copysign(1.0, first) == math.copysign(1.0, second)


@numba.njit(cache=True, nogil=True)
def _before(first: float, second: float) -> bool:
    """Whether ``first`` may stay before ``second`` in ascending order (NaN last)."""
    return second != second or first <= second


@numba.njit(cache=True, nogil=True)
def _sorted_medians(ordered: np.ndarray, count: int) -> np.ndarray:
    """``_column_medians`` of the ``count`` values of each column of ``ordered`` (sorted)."""
    middle = count // 2
    result = np.empty(ordered.shape[0])
    for column in range(ordered.shape[0]):
        if count % 2:
            result[column] = ordered[column, middle]
        else:
            result[column] = (ordered[column, middle - 1] + ordered[column, middle]) / 2.0
    return result
