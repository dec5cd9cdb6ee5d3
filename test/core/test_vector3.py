"""Tests of kinhand_ros.core.vector3: numpy's rounding of 3-vector products, compiled."""

from fractions import Fraction

import numpy as np
import pytest

from kinhand_ros.core import kinematics, vector3


def exact_fma(first: float, second: float, third: float) -> float:
    return float(Fraction(first) * Fraction(second) + Fraction(third))


def test_dot_is_a_fused_multiply_add_chain_and_within_an_ulp_of_numpy():
    rng = np.random.default_rng(1)
    for _ in range(2000):
        first, second = rng.normal(size=3), rng.normal(size=3)
        chain = exact_fma(first[2], second[2], exact_fma(first[1], second[1], exact_fma(
            first[0], second[0], 0.0)))
        assert vector3.dot(first, second) == chain
        # numpy's own dot is this chain with OpenBLAS's kernels; any BLAS is within an ulp.
        assert abs(vector3.dot(first, second) - float(first.dot(second))) <= 2 * np.spacing(
            abs(chain) + 1.0)


def test_the_dot_of_zeros_is_a_positive_zero_as_numpys():
    zero = vector3.dot(np.zeros(3), np.array([-0.5, -0.25, -0.75]))
    assert zero == 0.0 and np.copysign(1.0, zero) == 1.0
    assert np.copysign(1.0, float(np.zeros(3).dot(np.array([-0.5, -0.25, -0.75])))) == 1.0


def test_unit_and_cross_agree_with_the_numpy_versions():
    rng = np.random.default_rng(2)
    for _ in range(2000):
        vector, other = rng.normal(size=3), rng.normal(size=3)
        found, direction = vector3.unit(vector)
        assert found
        np.testing.assert_allclose(direction, vector / np.sqrt(vector.dot(vector)), rtol=0,
                                   atol=1e-15)
        np.testing.assert_array_equal(kinematics.unit(vector), direction)
        np.testing.assert_array_equal(vector3.cross(vector, other), np.cross(vector, other))
    for degenerate in (np.zeros(3), np.array([np.nan, 0.0, 0.0]), np.array([np.inf, 1, 0])):
        assert not vector3.unit(degenerate)[0]
        assert kinematics.unit(degenerate) is None


def test_all_finite_is_numpys_isfinite_all():
    for values in (np.array([1.0, 2.0, 3.0]), np.array([1.0, np.nan, 3.0]),
                   np.array([np.inf, 0.0, 0.0]), np.array([0.0, 0.0, -np.inf]),
                   np.zeros((2, 3)), np.array([[0.0, np.nan, 0.0]]), np.zeros(4)):
        assert vector3.all_finite(values) == bool(np.isfinite(values).all())


def test_norm_and_blend_are_numpys_bit_for_bit():
    rng = np.random.default_rng(3)
    for trial in range(2000):
        first, second = rng.normal(size=3), rng.normal(size=3) * 10.0 ** rng.integers(-3, 3)
        weight = float(rng.uniform()) if trial % 5 else (0.0, 1.0, 0.5, 0.8, 0.2)[trial // 5 % 5]
        assert vector3.norm(first) == float(np.linalg.norm(first))
        blended = vector3.blend(first, second, weight)
        assert blended.tobytes() == (weight * first + (1.0 - weight) * second).tobytes()
        # The products may be summed in either order (swing_table's interpolation).
        assert blended.tobytes() == ((1 - weight) * second + weight * first).tobytes()
    assert np.isnan(vector3.norm(np.array([np.nan, 0.0, 0.0])))


def test_largest_difference_is_numpys_abs_max():
    rng = np.random.default_rng(5)
    cases = [(rng.normal(size=3), rng.normal(size=3)) for _ in range(500)]
    cases += [(np.array([np.nan, 0.0, 0.0]), np.zeros(3)), (np.zeros(3), np.array([0, np.inf, 0])),
              (np.array([np.inf, 0.0, 0.0]), np.array([np.inf, 0.0, 0.0])),
              (np.array([-0.0, 1.0, 2.0]), np.array([0.0, 1.0, 2.0])),
              (np.zeros(4), np.ones(4))]
    for first, second in cases:
        with np.errstate(invalid='ignore'):
            expected = np.abs(first - second).max()
        found = vector3.largest_difference(first, second)
        assert found == expected or (np.isnan(found) and np.isnan(expected))
        assert (found <= 0.1) == (expected <= 0.1) and (found > 0.1) == (expected > 0.1)
