"""Tests of kinhand_ros.core.medians: the same values as np.median, odd and even sizes."""

import numpy as np
import pytest

from kinhand_ros.core import medians


def test_column_medians_equal_numpy():
    rng = np.random.default_rng(4)
    for rows in (1, 2, 5, 60):
        values = rng.normal(size=(rows, 3))
        np.testing.assert_array_equal(medians.column_medians(values),
                                      np.median(values, axis=0))


def test_recent_values_keep_the_newest_in_order_and_their_medians():
    history = medians.RecentValues(3, 2)
    for value in ([1.0, 10.0], [5.0, 20.0], [3.0, 40.0], [7.0, 30.0]):
        history.append(value)
    assert len(history) == 3
    # The oldest ([1, 10]) went; the rest come back oldest first.
    assert [row.tolist() for row in history] == [[5.0, 20.0], [3.0, 40.0], [7.0, 30.0]]
    np.testing.assert_array_equal(history.medians(), [5.0, 30.0])
    history.append([1.0, 1.0])
    np.testing.assert_array_equal(history.medians(), np.median([[3, 40], [7, 30], [1, 1]], axis=0))
    scalars = medians.RecentValues(4)
    for value in (4.0, 1.0, 3.0, 2.0, 9.0):
        scalars.append(value)
    assert list(scalars) == [1.0, 3.0, 2.0, 9.0]
    assert scalars.median() == np.median([1.0, 3.0, 2.0, 9.0])


def test_recent_values_medians_equal_numpy_for_odd_and_even_counts_and_after_clear():
    rng = np.random.default_rng(3)
    history = medians.RecentValues(121)
    for size in range(1, 200):
        history.append(rng.normal())
        held = np.array(list(history))
        assert len(held) == min(size, 121)
        assert history.median() == np.median(held)
    history.clear()
    assert len(history) == 0 and list(history) == []
    history.append(2.5)
    assert history.median() == 2.5


def test_recent_values_kept_in_order_give_numpy_medians_with_ties_and_infinities():
    # The columns are kept sorted as values come and go: ties (the oldest taken out is one
    # of several equal values) and infinities must leave the same medians as np.median.
    rng = np.random.default_rng(8)
    history = medians.RecentValues(7, 3)
    held = []
    for step in range(300):
        value = np.round(rng.normal(size=3), 1)
        if step % 11 == 0:
            value[step % 3] = np.inf if step % 2 else -np.inf
        history.append(value)
        held = (held + [value])[-7:]
        np.testing.assert_array_equal(history.medians(), np.median(held, axis=0))
    assert [row.tolist() for row in history] == [row.tolist() for row in held]


@pytest.mark.parametrize('share', [0.0, 0.05, 0.5, 0.9, 0.95, 1.0])
def test_quantile_linear_equals_numpy_bit_for_bit(share):
    rng = np.random.default_rng(7)
    for size in list(range(1, 40)) + [99, 100, 101, 1000, 4321]:
        values = rng.normal(size=size) * 0.3 + 1.0
        if size % 5 == 0:
            values[: size // 2] = values[0]         # ties
        assert medians.quantile_linear(values, share) == np.quantile(values, share)
        assert medians.quantile_linear(values, share) == np.percentile(values, 100 * share)


def test_recent_values_deviation_quantile_equals_numpy_over_the_values_held():
    rng = np.random.default_rng(5)
    history = medians.RecentValues(50)
    assert np.isnan(history.deviation_quantile(0.3, 0.9))
    for size in range(1, 130):
        history.append(0.25 + 0.02 * rng.normal())
        held = np.fromiter(history, dtype=np.float64)
        centre = history.median()
        assert history.deviation_quantile(centre, 0.9) == float(
            np.quantile(np.abs(held - centre), 0.9))
