"""Tests of kinhand_ros.core.swing_table: matching on alpha, halves, interpolation, bounds."""

import numpy as np
import pytest

from kinhand_ros.core.swing_table import SwingHalf, SwingTable


def local_at(angle_deg: float) -> np.ndarray:
    angle = np.radians(angle_deg)
    return np.array([np.cos(angle), 0.0, np.sin(angle)])


def test_exact_match_returns_the_entry():
    table = SwingTable(bins=90)
    table.update(np.radians(10), SwingHalf.FORWARD, np.radians(30), local_at(30), 0.0)
    entry = table.lookup(np.radians(10), SwingHalf.FORWARD, 0.1)
    assert entry.beta == pytest.approx(np.radians(30))
    np.testing.assert_allclose(entry.local, local_at(30), atol=1e-12)
    assert entry.half == SwingHalf.FORWARD


def test_interpolates_between_bracketing_entries():
    table = SwingTable(bins=90)  # 4-degree bins
    table.update(np.radians(0), SwingHalf.FORWARD, np.radians(10), local_at(10), 0.0)
    table.update(np.radians(12), SwingHalf.FORWARD, np.radians(40), local_at(40), 0.0)
    entry = table.lookup(np.radians(4), SwingHalf.FORWARD, 0.0)
    assert entry.interpolated
    assert entry.beta == pytest.approx(np.radians(20))
    # The blended direction lies between the two and is a unit vector.
    assert np.linalg.norm(entry.local) == pytest.approx(1.0)
    angle = np.degrees(np.arctan2(entry.local[2], entry.local[0]))
    assert 10 < angle < 40


def test_forward_and_backward_halves_are_told_apart():
    table = SwingTable(bins=90)
    for alpha in (-10, 0, 10):
        table.update(np.radians(alpha), SwingHalf.FORWARD, np.radians(20), local_at(20), 0.0)
        table.update(np.radians(alpha), SwingHalf.BACKWARD, np.radians(60), local_at(60), 0.0)
    forward = table.lookup(np.radians(5), SwingHalf.FORWARD, 0.0)
    backward = table.lookup(np.radians(5), SwingHalf.BACKWARD, 0.0)
    assert forward.beta == pytest.approx(np.radians(20))
    assert backward.beta == pytest.approx(np.radians(60))


def test_falls_back_to_the_other_half_and_says_so():
    table = SwingTable(bins=90)
    table.update(np.radians(0), SwingHalf.BACKWARD, np.radians(60), local_at(60), 0.0)
    entry = table.lookup(np.radians(1), SwingHalf.FORWARD, 0.0)
    assert entry.half == SwingHalf.BACKWARD


def test_far_from_every_entry_gives_nothing():
    table = SwingTable(bins=90, max_gap_deg=25, max_extrapolation_deg=8)
    table.update(np.radians(0), SwingHalf.FORWARD, 0.1, local_at(0), 0.0)
    table.update(np.radians(60), SwingHalf.FORWARD, 0.2, local_at(0), 0.0)
    assert table.lookup(np.radians(30), SwingHalf.FORWARD, 0.0) is None  # gap too wide
    assert table.lookup(np.radians(-20), SwingHalf.FORWARD, 0.0) is None
    assert table.lookup(np.radians(-5), SwingHalf.FORWARD, 0.0) is not None
    assert SwingTable().lookup(0.0, SwingHalf.FORWARD, 0.0) is None


def test_table_is_bounded_and_follows_the_person():
    table = SwingTable(bins=36, min_rate=0.2)
    rng = np.random.default_rng(1)
    for stamp in range(5000):
        table.update(rng.uniform(-np.pi, np.pi), SwingHalf(stamp % 2), 0.5, local_at(0),
                     stamp * 0.001)
    assert table.size() <= 2 * 36
    for stamp in range(30):
        table.update(np.radians(2), SwingHalf.FORWARD, 1.0, local_at(0), 10.0 + stamp * 0.01)
    assert table.lookup(np.radians(2), SwingHalf.FORWARD, 10.5).beta == pytest.approx(1.0,
                                                                                    abs=1e-2)


def test_old_entries_are_forgotten():
    table = SwingTable(bins=90, max_age_s=5.0)
    table.update(0.0, SwingHalf.FORWARD, 0.3, local_at(0), 0.0)
    assert table.lookup(0.0, SwingHalf.FORWARD, 4.0) is not None
    assert table.lookup(0.0, SwingHalf.FORWARD, 6.0) is None
    assert table.size() == 0
    table.update(0.0, SwingHalf.FORWARD, 0.3, local_at(0), 10.0)
    assert table.lookup(0.0, SwingHalf.FORWARD, 11.0) is not None
    table.max_age_s = 0.5  # shortened at run time, as set_config does
    assert table.lookup(0.0, SwingHalf.FORWARD, 11.01) is None


def test_save_and_load_round_trip():
    table = SwingTable(bins=90)
    table.update(np.radians(10), SwingHalf.BACKWARD, 0.7, local_at(45), 100.0)
    restored = SwingTable(bins=90)
    restored.load_dict(table.to_dict())
    entry = restored.lookup(np.radians(10), SwingHalf.BACKWARD, 0.0)  # another clock
    assert entry.beta == pytest.approx(0.7)
    np.testing.assert_allclose(entry.local, local_at(45))
    assert restored.size() == 1
    restored.load_dict({'entries': [{'half': 0, 'alpha': 'bad'}]})
    assert restored.size() == 0


def test_size_counts_the_filled_entries_after_every_change():
    table = SwingTable(bins=36, max_age_s=1.0)
    rng = np.random.default_rng(3)
    for stamp in range(400):
        alpha = rng.uniform(-np.pi, np.pi)
        table.update(alpha, SwingHalf(stamp % 2), 0.5, local_at(0), stamp * 0.05)
        if stamp % 3 == 0:
            table.lookup(alpha, SwingHalf.FORWARD, stamp * 0.05 + 0.9)
        assert table.size() == len(table.to_dict()['entries']), stamp
    table.clear()
    assert table.size() == 0


def test_rejects_non_finite_samples():
    table = SwingTable()
    table.update(np.nan, SwingHalf.FORWARD, 0.1, local_at(0), 0.0)
    table.update(0.1, SwingHalf.FORWARD, 0.1, np.array([np.nan, 0, 0]), 0.0)
    assert table.size() == 0
    assert table.lookup(np.nan, SwingHalf.FORWARD, 0.0) is None


def reference_lookup(table: SwingTable, alpha: float, half: SwingHalf, stamp_s: float):
    """The lookup done the plain way: expire every entry, argmax/argmin over filled bins."""
    count = table._count.copy()
    count[(stamp_s - table._stamp) > table.max_age_s] = 0
    for candidate in (half, SwingHalf(1 - int(half))):
        filled = np.flatnonzero(count[candidate] > 0)
        if filled.size == 0:
            continue
        alphas = table._alpha[candidate, filled]
        below = alphas <= alpha
        low = filled[below][np.argmax(alphas[below])] if below.any() else None
        high = filled[~below][np.argmin(alphas[~below])] if (~below).any() else None
        if low is not None and high is not None:
            gap = table._alpha[candidate, high] - table._alpha[candidate, low]
            if gap <= table.max_gap:
                return candidate, (low, high)
        distances = [(abs(table._alpha[candidate, i] - alpha), i)
                     for i in (low, high) if i is not None]
        distance, nearest = min(distances)
        if distance <= table.max_extrapolation:
            return candidate, (nearest,)
    return None


def test_lookups_and_expiry_match_a_plain_scan_over_a_long_random_run():
    rng = np.random.default_rng(4)
    table = SwingTable(bins=36, max_age_s=2.0, max_gap_deg=30.0, max_extrapolation_deg=12.0)
    stamp_s = 0.0
    for step in range(3000):
        stamp_s += rng.choice([0.033, 0.033, 0.5, 1.9, 2.0, -0.2])
        if step == 1500:
            table.max_age_s = 0.5  # changed at run time, as set_config does
        alpha = rng.uniform(-np.pi, np.pi)
        half = SwingHalf(int(rng.integers(2)))
        if rng.random() < 0.4:
            table.update(alpha, half, rng.uniform(-1, 1), local_at(rng.uniform(0, 90)), stamp_s)
        want = reference_lookup(table, alpha, half, stamp_s)
        entry = table.lookup(alpha, half, stamp_s)
        assert (entry is None) == (want is None), step
        if entry is not None:
            assert entry.half == want[0] and entry.interpolated == (len(want[1]) == 2), step
            bins = want[1]
            beta = (table._beta[want[0], bins[0]] if len(bins) == 1 else None)
            if beta is not None:
                assert entry.beta == beta, step
        expired = (stamp_s - table._stamp) > table.max_age_s
        assert not table._count[expired].any(), step
