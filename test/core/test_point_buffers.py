"""Tests of kinhand_ros.core.point_buffers: reused point arrays and the compaction."""

import numpy as np

from kinhand_ros.core.point_buffers import MAX_SETS, PointBuffers, compact


def test_arrays_are_reused_once_no_view_of_them_is_held():
    buffers = PointBuffers()
    points, rows, cols = buffers.take(100)
    assert points.shape[0] >= 100 and rows.shape[0] >= 100 and cols.shape[0] >= 100
    first = id(points)
    del points, rows, cols
    points, rows, cols = buffers.take(50)
    assert id(points) == first
    assert buffers.set_count() == 1


def test_arrays_a_view_is_held_of_are_not_handed_out_again():
    buffers = PointBuffers()
    points, rows, cols = buffers.take(10)
    held = points[:5]
    held[:] = 7.0
    del points, rows, cols
    again, _, _ = buffers.take(10)
    assert not np.shares_memory(again, held)
    again[:] = 0.0
    np.testing.assert_array_equal(held, 7.0)
    assert buffers.set_count() == 2


def test_a_row_or_column_view_holds_its_set_too():
    buffers = PointBuffers()
    points, rows, cols = buffers.take(10)
    held = cols[:3]
    del points, rows, cols
    again = buffers.take(10)
    assert not any(np.shares_memory(array, held) for array in again)


def test_a_set_too_small_grows():
    buffers = PointBuffers()
    buffers.take(10)
    points, rows, cols = buffers.take(1000)
    assert points.shape == (1000, 3) and rows.shape == (1000,) and cols.shape == (1000,)
    assert buffers.set_count() == 1


def test_beyond_the_sets_kept_arrays_are_fresh():
    buffers = PointBuffers()
    held = [buffers.take(4)[0] for _ in range(MAX_SETS + 3)]
    assert buffers.set_count() == MAX_SETS
    assert len({id(points) for points in held}) == MAX_SETS + 3


def test_compact_is_boolean_indexing():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(500, 3))
    rows = rng.integers(0, 400, 500)
    cols = rng.integers(0, 500, 500)
    keep = rng.random(500) < 0.6
    kept = compact(keep, points, rows, cols, PointBuffers())
    np.testing.assert_array_equal(kept[0], points[keep])
    np.testing.assert_array_equal(kept[1], rows[keep])
    np.testing.assert_array_equal(kept[2], cols[keep])
    assert kept[0].flags.c_contiguous
    none = compact(np.zeros(500, np.bool_), points, rows, cols, PointBuffers())
    assert none[0].shape == (0, 3)


def test_take_largest_hands_out_the_largest_free_set():
    buffers = PointBuffers()
    large = buffers.take(500)
    small = buffers.take(10)        # a second set: the first is held
    del large, small
    assert buffers.take(0)[0].shape[0] == 10        # the most recently used
    assert buffers.take_largest()[0].shape[0] == 500
    held = buffers.take_largest()[0][:1]
    assert buffers.take_largest()[0].shape[0] == 10
    assert held.base.shape[0] == 500
