"""The body parts a hand is not, as capsules: the points within a radius of a segment.

The hand searches never take a pixel inside one (a thigh beside a hanging hand, the other
forearm).
"""

from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class Capsule:
    """A body part the hand is not: the points within ``radius_m`` of a segment."""

    start: np.ndarray
    end: np.ndarray
    radius_m: float


def inside_capsules(points: np.ndarray, capsules: tuple[Capsule, ...]) -> np.ndarray:
    """(n,) bool: the points (n, 3) lying inside any of ``capsules``."""
    points = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    return _inside_each(points, _capsule_table(capsules))


def inside_table(points: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(n,) bool: the points (n, 3) lying inside any capsule of ``table`` (``capsule_table``)."""
    points = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    return _inside_each(points, np.ascontiguousarray(table, dtype=np.float64))


def capsule_table(capsules: tuple[Capsule, ...]) -> np.ndarray:
    """The capsules as the compiled searches take them (see ``ArmHand.exclude``)."""
    return _capsule_table(capsules)


def with_capsule(table: np.ndarray, capsule: Capsule) -> np.ndarray:
    """The capsule table ``table`` (possibly empty) with ``capsule`` appended as its last row."""
    return np.ascontiguousarray(np.vstack([table.reshape(-1, 8), _capsule_table((capsule,))]))


def _capsule_table(capsules: tuple[Capsule, ...]) -> np.ndarray:
    """(m, 8) the capsules as rows: start (3), segment (3), its squared length, squared radius."""
    rows = []
    for capsule in capsules:
        start = np.asarray(capsule.start, dtype=np.float64)
        segment = np.asarray(capsule.end, dtype=np.float64) - start
        rows.append([*start.tolist(), *segment.tolist(), max(float(segment @ segment), 1e-12),
                     capsule.radius_m ** 2])
    return np.array(rows, dtype=np.float64).reshape(len(rows), 8)


def joint_capsule_table(positions: np.ndarray, usable: np.ndarray, segments: np.ndarray,
                        radius_m: float, plausible_m: float) -> np.ndarray:
    """``capsule_table`` of the capsules from joint to joint of ``segments`` (k, 2), in
    order, for those whose two joints are usable and within ``plausible_m`` of the camera
    on every axis; none when ``radius_m`` is not positive.

    The same table as ``capsule_table`` of those ``Capsule`` s, without building them.
    """
    if not radius_m > 0:
        return np.zeros((0, 8))
    table = _joint_capsules(np.ascontiguousarray(positions, dtype=np.float64), usable,
                            segments, float(radius_m) ** 2, float(plausible_m))
    for row in table:
        # numpy's own dot, as capsule_table takes it (BLAS rounds it its own way per CPU);
        # ``dot`` is the same call as ``@`` of two vectors, at half its dispatch cost.
        segment = row[3:6]
        row[6] = max(float(segment.dot(segment)), 1e-12)
    return table


@numba.njit(cache=True, nogil=True)
def _joint_capsules(positions: np.ndarray, usable: np.ndarray, segments: np.ndarray,
                    radius_sq: float, plausible_m: float) -> np.ndarray:
    table = np.empty((segments.shape[0], 8))
    rows = 0
    for index in range(segments.shape[0]):
        start, end = segments[index, 0], segments[index, 1]
        if not (usable[start] and usable[end]):
            continue
        plausible = True
        for axis in range(3):
            plausible = (plausible and abs(positions[start, axis]) < plausible_m
                         and abs(positions[end, axis]) < plausible_m)
        if not plausible:
            continue
        segment = positions[end] - positions[start]
        table[rows, 0:3] = positions[start]
        table[rows, 3:6] = segment
        table[rows, 6] = np.nan                 # the squared length, taken by the caller
        table[rows, 7] = radius_sq
        rows += 1
    return table[:rows].copy()


def warm_up() -> None:
    """Compile the joint capsules' kernel (or load it from numba's cache)."""
    joint_capsule_table(np.ones((2, 3)), np.ones(2, np.bool_), np.array([[0, 1]]), 0.1, 50.0)
    # thigh_search asks of one point from Python: that call has its own signature.
    in_capsules(0.0, 0.0, 0.0, np.ones((1, 8)))


@numba.njit(cache=True, nogil=True)
def _inside_each(points: np.ndarray, capsules: np.ndarray) -> np.ndarray:
    """``in_capsules`` of every row of ``points`` (n, 3)."""
    inside = np.zeros(points.shape[0], np.bool_)
    for index in range(points.shape[0]):
        inside[index] = in_capsules(points[index, 0], points[index, 1], points[index, 2],
                                    capsules)
    return inside


@numba.njit(cache=True, nogil=True)
def in_capsules(x: float, y: float, z: float, capsules: np.ndarray) -> bool:
    """Whether the point (x, y, z) lies inside any row of ``_capsule_table``."""
    for capsule in range(capsules.shape[0]):
        row = capsules[capsule]
        relative_x, relative_y, relative_z = x - row[0], y - row[1], z - row[2]
        fraction = (relative_x * row[3] + relative_y * row[4] + relative_z * row[5]) / row[6]
        fraction = min(max(fraction, 0.0), 1.0)
        relative_x -= fraction * row[3]
        relative_y -= fraction * row[4]
        relative_z -= fraction * row[5]
        if relative_x * relative_x + relative_y * relative_y + relative_z * relative_z <= row[7]:
            return True
    return False
