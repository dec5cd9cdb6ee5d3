"""Synthetic depth crops of flat shapes facing the camera, for the arm and hand tests.

Every shape lies in a plane of constant depth (a torso at 2.0 m, a forearm bar and a hand
in front of it): its pixels back-project exactly onto that plane, so the expected points,
centroids and counts follow from the geometry alone.
"""

from dataclasses import dataclass
from typing import Callable

import numpy as np

from kinhand_ros.core.types import Intrinsics

KINECT = Intrinsics.kinect_v2()

# (x, y) in metres on the shape's plane -> bool, for arrays of x and y.
Outline = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Shape:
    """A flat shape at ``depth_m``, facing the camera."""

    depth_m: float
    outline: Outline


def plane(depth_m: float) -> Shape:
    """A wall (the torso) filling the view."""
    return Shape(depth_m, lambda x, y: np.ones(np.shape(x), dtype=bool))


def disc(centre: np.ndarray, radius_m: float) -> Shape:
    """A round hand at the depth of ``centre``."""
    centre = np.asarray(centre, dtype=np.float64)
    return Shape(float(centre[2]),
                 lambda x, y: (x - centre[0]) ** 2 + (y - centre[1]) ** 2 <= radius_m ** 2)


def bar(start: np.ndarray, end: np.ndarray, half_width_m: float) -> Shape:
    """A rectangle from ``start`` to ``end`` (same depth), ``2 * half_width_m`` wide."""
    start = np.asarray(start, dtype=np.float64)
    end = np.asarray(end, dtype=np.float64)
    return box(start, end - start, 0.0, float(np.linalg.norm(end - start)), half_width_m)


def box(origin: np.ndarray, direction: np.ndarray, along_from_m: float, along_to_m: float,
        half_width_m: float) -> Shape:
    """A rectangle along the in-plane ``direction`` from ``origin`` (same depth)."""
    origin = np.asarray(origin, dtype=np.float64)
    axis = np.asarray(direction, dtype=np.float64)[:2]
    axis = axis / np.linalg.norm(axis)
    normal = np.array([-axis[1], axis[0]])

    def outline(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        along = (x - origin[0]) * axis[0] + (y - origin[1]) * axis[1]
        across = (x - origin[0]) * normal[0] + (y - origin[1]) * normal[1]
        return ((along >= along_from_m) & (along <= along_to_m)
                & (np.abs(across) <= half_width_m))

    return Shape(float(origin[2]), outline)


def render(shapes: tuple[Shape, ...], intrinsics: Intrinsics = KINECT) -> np.ndarray:
    """(height, width) float32 depth of the nearest shape at every pixel (0: none)."""
    rows, cols = np.mgrid[0:intrinsics.height, 0:intrinsics.width].astype(np.float64)
    depth = np.zeros((intrinsics.height, intrinsics.width))
    for shape in shapes:
        x = (cols - intrinsics.cx) * shape.depth_m / intrinsics.fx
        y = (rows - intrinsics.cy) * shape.depth_m / intrinsics.fy
        hit = shape.outline(x, y) & ((depth == 0) | (depth > shape.depth_m))
        depth[hit] = shape.depth_m
    return depth.astype(np.float32)


def shape_points(shape: Shape, intrinsics: Intrinsics = KINECT) -> np.ndarray:
    """(n, 3) the points of the pixels ``shape`` covers, seen alone."""
    depth = render((shape,), intrinsics)
    rows, cols = np.nonzero(depth > 0)
    return intrinsics.back_project(cols, rows, depth[rows, cols])


def pixel_area_m2(depth_m: float, intrinsics: Intrinsics = KINECT) -> float:
    """The area one pixel covers on a plane facing the camera at ``depth_m``."""
    return (depth_m / intrinsics.fx) * (depth_m / intrinsics.fy)
