"""Step 3 of the paper: the arm-swing table, beta (and the 3D forearm direction) by alpha.

Built from frames where shoulder, elbow and wrist are all TRACKED, the table maps the
upper-arm angle alpha to the forearm's pose relative to the upper arm: the paper's beta,
and, beyond the paper's plane, the forearm's unit direction in the upper-arm frame. The
same alpha occurs twice per swing (once swinging forward, once back), and the elbow bends
differently on the way out and back, so each half of the swing has its own table.

The table is bounded: a fixed number of alpha bins per half, each holding a running mean
that follows the person, and entries older than ``max_age_s`` are forgotten.
"""

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Optional

import numba
import numpy as np

from kinhand_ros.core.vector3 import all_finite, blend, norm


# Expiry is checked again this long before the oldest entry could reach max_age_s, so a
# rounding difference never keeps an expired entry.
_EXPIRY_MARGIN_S = 1e-3


class SwingHalf(IntEnum):
    """Which half of the swing: alpha increasing (forward) or decreasing (backward)."""

    FORWARD = 0
    BACKWARD = 1


_OTHER_HALF = {SwingHalf.FORWARD: SwingHalf.BACKWARD, SwingHalf.BACKWARD: SwingHalf.FORWARD}


@dataclass(frozen=True)
class SwingEntry:
    """The result of a table lookup.

    Attributes:
        beta: the paper's forearm angle (radians).
        local: (3,) unit forearm direction in the upper-arm frame.
        half: the half the entry came from (differs from the asked one on a fallback).
        interpolated: True when two entries bracketing alpha were blended.
    """

    beta: float
    local: np.ndarray
    half: SwingHalf
    interpolated: bool


class SwingTable:
    """One arm's arm-swing table (one per body and per side)."""

    def __init__(self, bins: int = 90, max_age_s: float = 30.0, max_gap_deg: float = 25.0,
                 max_extrapolation_deg: float = 8.0, min_rate: float = 0.2) -> None:
        """Create an empty table.

        Args:
            bins: alpha bins per half over [-180, 180) degrees.
            max_age_s: entries not updated for this long are ignored and dropped.
            max_gap_deg: two entries farther apart than this are not interpolated.
            max_extrapolation_deg: a lone entry serves alphas at most this far away.
            min_rate: the running mean's smallest update weight, so it keeps following.
        """
        self.bins = int(bins)
        self.max_age_s = float(max_age_s)
        # Python floats (np.radians' values): compared with Python floats every lookup.
        self.max_gap = float(np.radians(max_gap_deg))
        self.max_extrapolation = float(np.radians(max_extrapolation_deg))
        self.min_rate = float(min_rate)
        self.clear()

    @property
    def max_age_s(self) -> float:
        """Entries not updated for this long are ignored and dropped (settable at run time)."""
        return self._max_age_s

    @max_age_s.setter
    def max_age_s(self, seconds: float) -> None:
        self._max_age_s = float(seconds)
        # A shorter age may expire entries before the time the last scan gave.
        self._expiry_s = -np.inf

    def clear(self) -> None:
        """Forget every entry."""
        shape = (2, self.bins)
        self._count = np.zeros(shape, dtype=np.int64)
        self._alpha = np.zeros(shape)
        self._beta = np.zeros(shape)
        self._local = np.zeros(shape + (3,))
        self._stamp = np.full(shape, -np.inf)
        # Each half's rows (views, updated in place with the arrays), as lookups read them.
        self._halves = tuple((self._count[row], self._alpha[row], self._beta[row],
                              self._local[row]) for row in range(2))
        self._restored = False
        self._size: Optional[int] = 0      # filled entries, None until counted again
        # No entry can be older than max_age_s before this time (a lower bound: updates
        # only make entries younger), so most frames skip the expiry scan.
        self._expiry_s = -np.inf

    def _bin(self, alpha: float) -> int:
        wrapped = (alpha + np.pi) % (2.0 * np.pi)
        return min(int(wrapped / (2.0 * np.pi) * self.bins), self.bins - 1)

    def update(self, alpha: float, half: SwingHalf, beta: float, local: np.ndarray,
               stamp_s: float) -> None:
        """Add one TRACKED frame.

        Args:
            alpha: upper-arm angle (radians).
            half: the swing half the arm is in.
            beta: the paper's forearm angle (radians).
            local: (3,) forearm direction in the upper-arm frame.
            stamp_s: frame time, seconds.
        """
        if not (math.isfinite(alpha) and math.isfinite(beta) and all_finite(local)):
            return
        self.expire(stamp_s)
        half_index, bin_index = int(half), self._bin(alpha)
        # Python floats: the same double arithmetic as numpy's scalars, without their cost.
        count = int(self._count[half_index, bin_index]) + 1
        rate = max(1.0 / count, self.min_rate)
        if count == 1:
            rate = 1.0
        old_alpha = float(self._alpha[half_index, bin_index])
        self._alpha[half_index, bin_index] = old_alpha + rate * (alpha - old_alpha)
        old_beta = float(self._beta[half_index, bin_index])
        self._beta[half_index, bin_index] = old_beta + rate * (beta - old_beta)
        old_x, old_y, old_z = self._local[half_index, bin_index].tolist()
        x, y, z = local.tolist()
        x, y, z = old_x + rate * (x - old_x), old_y + rate * (y - old_y), old_z + rate * (z - old_z)
        length = max(norm(np.array((x, y, z))), 1e-9)
        self._local[half_index, bin_index] = (x / length, y / length, z / length)
        if count == 1:
            self._size = None
        self._count[half_index, bin_index] = count
        self._stamp[half_index, bin_index] = stamp_s
        self._expiry_s = min(self._expiry_s, stamp_s + self.max_age_s - _EXPIRY_MARGIN_S)

    def expire(self, stamp_s: float) -> None:
        """Drop entries older than ``max_age_s`` at time ``stamp_s``."""
        # Entries restored by load_dict carry no clock of this session: they start now.
        if self._restored:
            self._stamp[np.isnan(self._stamp)] = stamp_s
            self._restored = False
            self._expiry_s = -np.inf
        if stamp_s <= self._expiry_s:
            return
        self._expiry_s = _expire(self._count, self._stamp, float(stamp_s), self._max_age_s)
        self._size = None

    def updated_s(self, alpha: float, half: SwingHalf) -> float:
        """When the bin of ``alpha`` in ``half`` was last updated (-inf: never)."""
        return float(self._stamp[int(half), self._bin(alpha)])

    def size(self) -> int:
        """The number of filled entries (both halves)."""
        if self._size is None:      # counted once per change (it is read every frame)
            self._size = int(np.count_nonzero(self._count))
        return self._size

    def lookup(self, alpha: float, half: SwingHalf, stamp_s: float) -> Optional[SwingEntry]:
        """Beta and the local forearm direction at ``alpha`` in the given half.

        Interpolates linearly between the nearest entries on each side of alpha; a lone
        entry serves alphas close to it. When the asked half has nothing near, the other
        half is used (and ``half`` of the result says so).

        Returns:
            The entry, or None when neither half has anything near alpha.
        """
        if not math.isfinite(alpha):
            return None
        self.expire(stamp_s)
        for candidate in (half, _OTHER_HALF[half]):
            entry = self._lookup_half(alpha, candidate)
            if entry is not None:
                return entry
        return None

    def _lookup_half(self, alpha: float, half: SwingHalf) -> Optional[SwingEntry]:
        counts, alphas, betas, locals_ = self._halves[half]
        low, high = _bracket(counts, alphas, alpha)
        low = low if low >= 0 else None
        high = high if high >= 0 else None
        if low is None and high is None:
            return None
        # Python floats: the same double arithmetic as numpy's scalars, without their cost.
        if low is not None and high is not None:
            low_alpha, high_alpha = float(alphas[low]), float(alphas[high])
            gap = high_alpha - low_alpha
            if gap <= self.max_gap:
                weight = (alpha - low_alpha) / max(gap, 1e-12)
                beta = (1 - weight) * float(betas[low]) + weight * float(betas[high])
                # (1 - weight) * low + weight * high: a sum of two products, either order.
                local = blend(locals_[high], locals_[low], weight)
                length = norm(local)
                if length > 1e-6:
                    return SwingEntry(beta, local / length, half, True)
        nearest = None
        distance = math.inf
        for index in (low, high):
            if index is not None and abs(float(alphas[index]) - alpha) < distance:
                nearest, distance = index, abs(float(alphas[index]) - alpha)
        if nearest is None or distance > self.max_extrapolation:
            return None
        return SwingEntry(float(betas[nearest]), locals_[nearest].copy(), half, False)

    def to_dict(self) -> dict:
        """The table as a plain dict of lists (JSON-friendly)."""
        filled = np.argwhere(self._count > 0)
        return {
            'bins': self.bins,
            'entries': [
                {'half': int(h), 'bin': int(b), 'count': int(self._count[h, b]),
                 'alpha': float(self._alpha[h, b]), 'beta': float(self._beta[h, b]),
                 'local': [float(v) for v in self._local[h, b]]}
                for h, b in filled],
        }

    def load_dict(self, state: dict) -> None:
        """Restore a table saved by ``to_dict``; malformed entries are skipped.

        Restored entries are aged from the first frame seen after loading, since the saved
        stamps may come from another clock.
        """
        self.clear()
        for entry in state.get('entries', []):
            try:
                half = SwingHalf(int(entry['half']))
                alpha = float(entry['alpha'])
                beta = float(entry['beta'])
                local = np.asarray(entry['local'], dtype=np.float64).reshape(3)
                count = max(int(entry['count']), 1)
            except (KeyError, TypeError, ValueError):
                continue
            if not (np.isfinite(alpha) and np.isfinite(beta) and all_finite(local)):
                continue
            length = norm(local)
            if length < 1e-6:
                continue
            index = (int(half), self._bin(alpha))
            self._count[index] = count
            self._alpha[index] = alpha
            self._beta[index] = beta
            self._local[index] = local / length
            self._stamp[index] = np.nan
            self._restored = True
            self._size = None


@numba.njit(cache=True, nogil=True)
def _expire(count: np.ndarray, stamp: np.ndarray, stamp_s: float, max_age_s: float) -> float:
    """Zero the counts of entries older than ``max_age_s``; returns when the next may expire."""
    earliest = np.inf
    for half in range(count.shape[0]):
        for index in range(count.shape[1]):
            if stamp_s - stamp[half, index] > max_age_s:
                count[half, index] = 0
            elif count[half, index] > 0 and stamp[half, index] < earliest:
                earliest = stamp[half, index]
    return earliest + max_age_s - _EXPIRY_MARGIN_S


@numba.njit(cache=True, nogil=True)
def _bracket(count: np.ndarray, alphas: np.ndarray, alpha: float) -> tuple[int, int]:
    """The filled bins nearest ``alpha`` from below (alpha included) and above; -1 if none.

    Ties go to the lowest bin, as ``np.argmax`` / ``np.argmin`` over the filled bins would.
    """
    low, high = -1, -1
    for index in range(count.size):
        if count[index] <= 0:
            continue
        value = alphas[index]
        if value <= alpha:
            if low < 0 or value > alphas[low]:
                low = index
        elif high < 0 or value < alphas[high]:
            high = index
    return low, high


def warm_up() -> None:
    """Compile this module's kernels (or load them from numba's cache)."""
    table = SwingTable(4)
    table.update(0.1, SwingHalf.FORWARD, 0.2, np.array([1.0, 0.0, 0.0]), 0.0)
    table.lookup(0.15, SwingHalf.FORWARD, 0.1)
