"""Tests of kinhand_ros.core.types: the pinhole projection's one-point path."""

import numpy as np

from kinhand_ros.core.types import Intrinsics


def test_one_point_projects_bit_for_bit_as_the_array_path():
    intrinsics = Intrinsics(285.63, 285.12, 160.3, 119.7, 320, 240)
    rng = np.random.default_rng(4)
    points = rng.normal(size=(3000, 3)) * (1.0, 1.0, 2.0)
    points[::17, 2] = 0.0
    points[::23, 0] = np.nan
    points[::29, 1] = np.inf
    batch = intrinsics.project(points)          # the ufunc path, for many points at once
    for point, want in zip(points, batch):
        got = intrinsics.project(point)
        assert got.shape == (2,) and got.dtype == np.float64
        np.testing.assert_array_equal(got, want)
    assert np.isnan(intrinsics.project(np.array([0.1, 0.2, -1.0]))).all()
    np.testing.assert_array_equal(intrinsics.project([0.0, 0.0, 1.0]), (160.3, 119.7))
