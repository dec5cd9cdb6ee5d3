"""Arrays for an arm's gathered points, reused from call to call while nothing holds them.

The points around an arm (``hand_cut.arm_points``) and those left of them without the other
forearm (``other_arm``) take up to about 600 KB for a near arm at 320x240 (15,000 points).
Allocated afresh on every call, those arrays were handed back to the system and their pages
faulted in again by the next call (1.2 m: about 160 minor page faults a frame, half a
millisecond of system time). ``PointBuffers`` keeps a few sets of arrays; the points handed
out are views of one set, and a set is handed out again only when no view of it is alive
(its arrays' reference counts say so), so a caller keeping its points (a followed arm's end
kept for the wrist) never sees them overwritten.
"""

import sys
import threading

import numba
import numpy as np

# At most this many sets are kept; beyond them (points held on to for longer than a frame)
# each call gets fresh arrays, as before.
MAX_SETS = 8


class PointBuffers(threading.local):
    """A few sets of (points (n, 3) float64, rows (n,) int64, cols (n,) int64); one per
    thread."""

    def __init__(self) -> None:
        self._sets: list[list[np.ndarray]] = []

    def take(self, capacity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arrays of at least ``capacity`` elements that no earlier caller still holds a
        view of (their contents are left over: the caller writes what it hands out)."""
        sets = self._sets
        largest = -1
        for index, arrays in enumerate(sets):        # the most recently used first
            if not _unheld(arrays):
                continue
            if arrays[0].shape[0] >= capacity:
                sets.insert(0, sets.pop(index))
                return arrays[0], arrays[1], arrays[2]
            if largest < 0 or arrays[0].shape[0] > sets[largest][0].shape[0]:
                largest = index
        size = max(int(capacity), 1)
        if largest >= 0:      # grown, its old arrays left to the garbage
            arrays = sets.pop(largest)
            arrays[:] = _new_arrays(max(size, 2 * arrays[0].shape[0]))
            sets.insert(0, arrays)
        elif len(sets) < MAX_SETS:
            arrays = _new_arrays(size)
            sets.insert(0, arrays)
        else:
            arrays = _new_arrays(size)
        return arrays[0], arrays[1], arrays[2]

    def take_largest(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The largest arrays no earlier caller holds a view of (``take(0)`` where there are
        none), for a caller that learns only from trying how many elements it needs."""
        sets = self._sets
        largest = -1
        for index, arrays in enumerate(sets):
            if _unheld(arrays) and (largest < 0
                                    or arrays[0].shape[0] > sets[largest][0].shape[0]):
                largest = index
        if largest < 0:
            return self.take(0)
        sets.insert(0, sets.pop(largest))
        return sets[0][0], sets[0][1], sets[0][2]

    def set_count(self) -> int:
        """The number of sets kept."""
        return len(self._sets)


def compact(keep: np.ndarray, points: np.ndarray, rows: np.ndarray, cols: np.ndarray,
            buffers: PointBuffers) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``points[keep]``, ``rows[keep]`` and ``cols[keep]`` (the same values in the same
    order), as views of arrays from ``buffers``.

    Args:
        keep: (n,) bool, the points kept.
        points: (n, 3) float64.
        rows: (n,) int64.
        cols: (n,) int64.
        buffers: where the arrays come from.
    """
    count = int(np.count_nonzero(keep))
    kept_points, kept_rows, kept_cols = buffers.take(count)
    _compact_into(keep, points, rows, cols, kept_points, kept_rows, kept_cols)
    return kept_points[:count], kept_rows[:count], kept_cols[:count]


@numba.njit(cache=True, nogil=True)
def _compact_into(keep: np.ndarray, points: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                  kept_points: np.ndarray, kept_rows: np.ndarray,
                  kept_cols: np.ndarray) -> None:
    """The kept points, rows and columns to the start of the ``kept_`` arrays, in order."""
    count = 0
    for index in range(keep.shape[0]):
        if keep[index]:
            kept_points[count, 0] = points[index, 0]
            kept_points[count, 1] = points[index, 1]
            kept_points[count, 2] = points[index, 2]
            kept_rows[count] = rows[index]
            kept_cols[count] = cols[index]
            count += 1


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel of this module."""
    compact(np.ones(1, np.bool_), np.zeros((1, 3)), np.zeros(1, np.int64),
            np.zeros(1, np.int64), PointBuffers())


def _new_arrays(size: int) -> list[np.ndarray]:
    return [np.empty((size, 3)), np.empty(size, np.int64), np.empty(size, np.int64)]


def _unheld(arrays: list[np.ndarray]) -> bool:
    """Whether only the list refers to each of ``arrays`` (a view holds its base array, so
    a live view of one counts)."""
    return (sys.getrefcount(arrays[0]) <= _OWN_REFERENCES
            and sys.getrefcount(arrays[1]) <= _OWN_REFERENCES
            and sys.getrefcount(arrays[2]) <= _OWN_REFERENCES)


def _own_references() -> int:
    """The reference count ``_unheld`` sees of an array held by its list alone."""
    arrays = _new_arrays(1)
    return sys.getrefcount(arrays[0])


_OWN_REFERENCES = _own_references()
# The buffers of the points gathered around an arm and of those kept of them (one per thread).
BUFFERS = PointBuffers()
