"""3-vector arithmetic for the compiled steps, rounded as numpy rounds it on most hosts.

numpy's dot of two 3-vectors (OpenBLAS's ddot) is, with the kernel OpenBLAS picks on Intel
hosts (Haswell), a chain of fused multiply-adds from zero, fma(x2, y2, fma(x1, y1, fma(x0,
y0, 0))), not the plain sum of products (which also differs in the sign of a zero); ``dot``
is that chain, so a compiled step gives the numpy code's results bit for bit there. The
kernel is chosen per CPU at run time: on an AMD EPYC host (2026-12-22) numpy's dot is the
plain sum, and ``dot`` differs from it in the last bit on about a third of random inputs.
The core is deterministic on one host either way; figures may differ in the last bit
between hosts (the tests hold ``dot`` to numpy's within one ulp).
"""

import math
from typing import Optional

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.extending import intrinsic

_EPS = 1e-9
_isfinite = math.isfinite      # a global, not an attribute looked up per call


def all_finite(values: np.ndarray) -> bool:
    """``np.isfinite(values).all()``; for a 3-vector, its three elements without a ufunc and
    a reduction (which cost more than the per-arm arithmetic around them)."""
    if values.shape == (3,):
        x, y, z = values.tolist()
        return _isfinite(x) and _isfinite(y) and _isfinite(z)
    return bool(np.isfinite(values).all())


def norm(vector: np.ndarray) -> float:
    """``np.linalg.norm`` of a float64 vector (the same arithmetic, the square root of numpy's
    dot, without its overhead)."""
    return math.sqrt(float(vector.dot(vector)))


def largest_difference(first: np.ndarray, second: np.ndarray) -> float:
    """``np.abs(first - second).max()`` of two float64 vectors; for 3-vectors in Python floats
    (the same differences; NaN where any is NaN, as numpy's maximum gives it)."""
    if first.shape == (3,) and second.shape == (3,):
        x, y, z = first.tolist()
        other_x, other_y, other_z = second.tolist()
        dx, dy, dz = abs(x - other_x), abs(y - other_y), abs(z - other_z)
        if dx != dx or dy != dy or dz != dz:
            return math.nan
        return max(dx, dy, dz)
    return float(np.abs(first - second).max())


def segment_gap(point: np.ndarray, start: np.ndarray, segment: np.ndarray,
                length_sq: Optional[float] = None) -> tuple[float, float]:
    """How far ``point`` lies from the segment running ``segment`` from ``start`` (3-vectors),
    and where its foot lies along it, unclamped: 0 at ``start``, 1 at its end (0 for a segment
    of no length, whose distance is from ``start``). ``length_sq``: the segment's squared
    length where it is already known (a capsule table's row), else ``segment @ segment``."""
    if length_sq is None:
        length_sq = float(segment @ segment)
    along = 0.0 if length_sq <= 0.0 else float((point - start) @ segment) / length_sq
    return norm(point - (start + min(max(along, 0.0), 1.0) * segment)), along


def blend(first: np.ndarray, second: np.ndarray, weight: float) -> np.ndarray:
    """``weight * first + (1.0 - weight) * second`` of two 3-vectors, in Python floats
    (numpy's elementwise products and sum, rounded alike, without three ufunc calls)."""
    rest = 1.0 - weight
    x, y, z = first.tolist()
    other_x, other_y, other_z = second.tolist()
    return np.array((weight * x + rest * other_x, weight * y + rest * other_y,
                     weight * z + rest * other_z))


@intrinsic
def fma(typing_context, first, second, third):
    """first * second + third rounded once (LLVM's fma: the hardware's, or libm's)."""
    signature = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, arguments):
        double = ir.DoubleType()
        function = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(double, [double] * 3), 'llvm.fma.f64')
        return builder.call(function, arguments)
    return signature, codegen


@numba.njit(cache=True, nogil=True)
def dot(first: np.ndarray, second: np.ndarray) -> float:
    """``first.dot(second)`` of two 3-vectors, with numpy's rounding."""
    return fma(first[2], second[2], fma(first[1], second[1], fma(first[0], second[0], 0.0)))


@numba.njit(cache=True, nogil=True)
def unit(vector: np.ndarray) -> tuple[bool, np.ndarray]:
    """``kinematics.unit`` compiled: (True, vector / |vector|), or (False, vector) when it is
    degenerate or not finite."""
    norm = math.sqrt(dot(vector, vector))
    if not math.isfinite(norm) or norm < _EPS:
        return False, vector
    return True, vector / norm


@numba.njit(cache=True, nogil=True)
def unit_into(vector: np.ndarray, direction: np.ndarray) -> bool:
    """``unit`` of a 3-vector written into ``direction``; False (``direction`` untouched)
    when it is degenerate or not finite. Returns no array: numba's boxing of a returned
    array costs about a microsecond, twice the call."""
    norm = math.sqrt(dot(vector, vector))
    if not math.isfinite(norm) or norm < _EPS:
        return False
    for index in range(3):
        direction[index] = vector[index] / norm
    return True


@numba.njit(cache=True, nogil=True)
def cross(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """The cross product of two 3-vectors (products then differences, no fused rounding)."""
    result = np.empty(3)
    result[0] = first[1] * second[2] - first[2] * second[1]
    result[1] = first[2] * second[0] - first[0] * second[2]
    result[2] = first[0] * second[1] - first[1] * second[0]
    return result
