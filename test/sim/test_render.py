"""The ray caster against closed-form depths, and the z-buffer."""

import numpy as np

from kinhand_ros.core.types import Intrinsics
from kinhand_ros.sim.person import Capsule, Ellipsoid, Part
from kinhand_ros.sim.render import FLOOR, WALL, Primitive, RayGrid, render

GRID = RayGrid(Intrinsics.kinect_v2())


def _pixel(point):
    u, v = np.rint(GRID.intrinsics.project(np.asarray(point))).astype(int)
    return v, u


def test_floor_and_wall_depths():
    scene = render((), GRID, camera_height_m=0.8, wall_distance_m=5.0)
    bottom = scene.depth[-1, 250]
    ray_y = (423 - GRID.intrinsics.cy) / GRID.intrinsics.fy
    assert bottom == np.float64(0.8 / ray_y)
    assert scene.owner[-1, 250] == FLOOR and scene.owner[0, 250] == WALL
    assert scene.depth[0, 250] == 5.0


def test_capsule_front_surface_depth():
    capsule = Capsule(np.array([0.0, -0.3, 2.0]), np.array([0.0, 0.3, 2.0]), 0.05)
    scene = render((Primitive(0, Part.THIGH_LEFT, capsule),), GRID, 0.8, 5.0)
    v, u = _pixel([0.0, 0.0, 2.0])
    ray = np.array([(u - GRID.intrinsics.cx) / GRID.intrinsics.fx, 0.0])
    # The cylinder's front at the pixel's ray: x = ray * z on the circle x^2 + (z - 2)^2 = r^2.
    a, b, c = ray[0] ** 2 + 1.0, -4.0, 4.0 - 0.05 ** 2
    expected = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert abs(scene.depth[v, u] - expected) < 1e-3
    assert scene.owner[v, u] == 0
    # The cap: the top end's sphere reaches 0.05 m above the segment.
    top_v, top_u = _pixel([0.0, -0.3 - 0.04, 2.0])
    assert scene.owner[top_v, top_u] == 0
    above_v, above_u = _pixel([0.0, -0.3 - 0.07, 2.0])
    assert scene.owner[above_v, above_u] == WALL


def test_ellipsoid_front_surface_and_z_buffer():
    near = Ellipsoid(np.array([0.0, 0.0, 2.0]), np.eye(3), np.array([0.1, 0.2, 0.05]))
    far = Ellipsoid(np.array([0.0, 0.0, 3.0]), np.eye(3), np.array([0.5, 0.5, 0.1]))
    scene = render((Primitive(1, Part.TORSO, far), Primitive(0, Part.HAND_LEFT, near)), GRID,
                   0.8, 5.0)
    v, u = _pixel([0.0, 0.0, 2.0])
    assert abs(scene.depth[v, u] - 1.95) < 2e-3
    assert scene.owner[v, u] == 1  # the near one, drawn second, wins where it covers
    side_v, side_u = _pixel([0.3, 0.0, 2.9])
    assert scene.owner[side_v, side_u] == 0
    assert abs(scene.depth[side_v, side_u] - 2.9 - 0.1 * (1 - np.sqrt(1 - 0.36))) < 0.02
    # Each primitive's own hits are kept even where it is hidden.
    assert np.isfinite(scene.windows[0].crop(v, u, 1, 1)).all()


def test_primitives_behind_the_camera_are_skipped():
    behind = Capsule(np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, -0.5]), 0.1)
    scene = render((Primitive(0, Part.HEAD, behind),), GRID, 0.8, 5.0)
    assert scene.windows == (None,)
    assert (scene.owner < 0).all()
