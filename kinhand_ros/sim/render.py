"""Noise-free depth by analytic ray casting of capsules, ellipsoids, a floor and a wall.

Each pixel's ray is ``t * ((u - cx) / fx, (v - cy) / fy, 1)``, so the ray parameter ``t``
of a hit is its depth z. Each primitive is intersected only over the pixels of its
projected bounding box, and the nearest hit wins (a z-buffer), all vectorised in numpy.
"""

from dataclasses import dataclass

import numpy as np

from kinhand_ros.core.types import Intrinsics
from kinhand_ros.sim.person import Capsule, Ellipsoid, Part

WALL = -1
FLOOR = -2
NEAR_CLIP_M = 0.05


@dataclass(frozen=True)
class Primitive:
    """One solid part of one body."""

    slot: int
    part: Part
    shape: Capsule | Ellipsoid


@dataclass(frozen=True)
class Window:
    """The hits of one primitive over its bounding box: ``depth[v0:v0+h, u0:u0+w]``."""

    v0: int
    u0: int
    depth: np.ndarray

    def crop(self, v0: int, u0: int, rows: int, cols: int) -> np.ndarray:
        """Return this window's hits over another pixel box (inf where not hit)."""
        out = np.full((rows, cols), np.inf)
        own_rows, own_cols = self.depth.shape
        top, left = max(v0, self.v0), max(u0, self.u0)
        bottom = min(v0 + rows, self.v0 + own_rows)
        right = min(u0 + cols, self.u0 + own_cols)
        if top < bottom and left < right:
            out[top - v0:bottom - v0, left - u0:right - u0] = self.depth[
                top - self.v0:bottom - self.v0, left - self.u0:right - self.u0]
        return out


@dataclass(frozen=True)
class Render:
    """A rendered scene.

    Attributes:
        depth: (H, W) float64 noise-free depth in metres.
        owner: (H, W) int32 index into ``primitives`` of the visible surface, or WALL/FLOOR.
        primitives: the bodies' parts, in the order of ``owner``.
        windows: per primitive, its own hits regardless of occlusion (None when off-image).
        floor_incidence: (H, W) cosine between each pixel's ray and the floor normal.
    """

    depth: np.ndarray
    owner: np.ndarray
    primitives: tuple[Primitive, ...]
    windows: tuple[Window | None, ...]
    floor_incidence: np.ndarray


class RayGrid:
    """The per-pixel ray directions of one set of intrinsics (computed once)."""

    def __init__(self, intrinsics: Intrinsics) -> None:
        self.intrinsics = intrinsics
        u = np.arange(intrinsics.width, dtype=np.float64)
        v = np.arange(intrinsics.height, dtype=np.float64)
        self.dx = np.broadcast_to((u - intrinsics.cx) / intrinsics.fx,
                                  (intrinsics.height, intrinsics.width))
        self.dy = np.broadcast_to(((v - intrinsics.cy) / intrinsics.fy)[:, None],
                                  (intrinsics.height, intrinsics.width))
        self.norm_sq = self.dx ** 2 + self.dy ** 2 + 1.0

    @property
    def shape(self) -> tuple[int, int]:
        """Return (height, width)."""
        return self.intrinsics.height, self.intrinsics.width

    def box(self, low: np.ndarray, high: np.ndarray) -> tuple[slice, slice] | None:
        """Return the pixel window that covers an axis-aligned 3D box, or None if unseen."""
        if high[2] <= NEAR_CLIP_M:
            return None
        low = low.copy()
        low[2] = max(low[2], NEAR_CLIP_M)
        corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                            for z in (low[2], high[2])])
        uv = self.intrinsics.project(corners)
        u0 = max(int(np.floor(uv[:, 0].min())), 0)
        u1 = min(int(np.ceil(uv[:, 0].max())) + 1, self.intrinsics.width)
        v0 = max(int(np.floor(uv[:, 1].min())), 0)
        v1 = min(int(np.ceil(uv[:, 1].max())) + 1, self.intrinsics.height)
        if u0 >= u1 or v0 >= v1:
            return None
        return slice(v0, v1), slice(u0, u1)


def _capsule_hits(dx: np.ndarray, dy: np.ndarray, norm_sq: np.ndarray,
                  capsule: Capsule) -> np.ndarray:
    """Return the front hit depth of each ray with a capsule (inf on a miss)."""
    a, b, radius = capsule.start, capsule.end, capsule.radius
    axis = b - a
    axis_sq = axis @ axis
    ray_axis = dx * axis[0] + dy * axis[1] + axis[2]
    origin = -a
    origin_axis = origin @ axis
    ray_origin = dx * origin[0] + dy * origin[1] + origin[2]
    qa = axis_sq * norm_sq - ray_axis ** 2
    qb = axis_sq * ray_origin - origin_axis * ray_axis
    qc = axis_sq * (origin @ origin) - origin_axis ** 2 - radius ** 2 * axis_sq
    disc = qb ** 2 - qa * qc
    hit = disc >= 0.0
    with np.errstate(invalid='ignore', divide='ignore'):
        t_side = (-qb - np.sqrt(np.where(hit, disc, 0.0))) / qa
    along = origin_axis + t_side * ray_axis
    side = hit & (along > 0.0) & (along < axis_sq)
    # Rays that enter beyond either end of the cylinder hit that end's sphere cap.
    cap_x = np.where(along <= 0.0, a[0], b[0])
    cap_y = np.where(along <= 0.0, a[1], b[1])
    cap_z = np.where(along <= 0.0, a[2], b[2])
    cap_b = -(dx * cap_x + dy * cap_y + cap_z)
    cap_c = cap_x ** 2 + cap_y ** 2 + cap_z ** 2 - radius ** 2
    cap_disc = cap_b ** 2 - norm_sq * cap_c
    cap = hit & ~side & (cap_disc >= 0.0)
    t_cap = (-cap_b - np.sqrt(np.where(cap, cap_disc, 0.0))) / norm_sq
    depth = np.where(side, t_side, np.where(cap, t_cap, np.inf))
    return np.where(depth > NEAR_CLIP_M, depth, np.inf)


def _ellipsoid_hits(dx: np.ndarray, dy: np.ndarray, ellipsoid: Ellipsoid) -> np.ndarray:
    """Return the front hit depth of each ray with an ellipsoid (inf on a miss)."""
    to_unit = ellipsoid.axes / ellipsoid.semi[:, None]  # maps a point into the unit sphere
    origin = to_unit @ -ellipsoid.centre
    dir_x = dx[..., None] * to_unit[:, 0] + dy[..., None] * to_unit[:, 1] + to_unit[:, 2]
    qa = np.einsum('...i,...i->...', dir_x, dir_x)
    qb = dir_x @ origin
    qc = origin @ origin - 1.0
    disc = qb ** 2 - qa * qc
    hit = disc >= 0.0
    depth = np.where(hit, (-qb - np.sqrt(np.where(hit, disc, 0.0))) / qa, np.inf)
    return np.where(depth > NEAR_CLIP_M, depth, np.inf)


def _bounds(shape: Capsule | Ellipsoid) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(shape, Capsule):
        low = np.minimum(shape.start, shape.end) - shape.radius
        high = np.maximum(shape.start, shape.end) + shape.radius
        return low, high
    extent = np.sqrt(((shape.axes * shape.semi[:, None]) ** 2).sum(axis=0))
    return shape.centre - extent, shape.centre + extent


def render(primitives: tuple[Primitive, ...], grid: RayGrid, camera_height_m: float,
           wall_distance_m: float) -> Render:
    """Ray-cast the primitives in front of a floor and a back wall.

    Args:
        primitives: every body's parts.
        grid: the camera's rays.
        camera_height_m: height of the camera over the floor (the floor is y = this).
        wall_distance_m: depth of the back wall (the plane z = this).

    Returns:
        The noise-free depth, the owner of each pixel and each primitive's own hits.
    """
    with np.errstate(divide='ignore'):
        floor_t = np.where(grid.dy > 0.0, camera_height_m / grid.dy, np.inf)
    on_floor = floor_t < wall_distance_m
    depth = np.where(on_floor, floor_t, wall_distance_m)
    owner = np.where(on_floor, FLOOR, WALL).astype(np.int32)
    floor_incidence = np.where(on_floor, grid.dy / np.sqrt(grid.norm_sq), 1.0)
    windows: list[Window | None] = []
    for index, primitive in enumerate(primitives):
        box = grid.box(*_bounds(primitive.shape))
        if box is None:
            windows.append(None)
            continue
        rows, cols = box
        dx, dy = grid.dx[rows, cols], grid.dy[rows, cols]
        if isinstance(primitive.shape, Capsule):
            hits = _capsule_hits(dx, dy, grid.norm_sq[rows, cols], primitive.shape)
        else:
            hits = _ellipsoid_hits(dx, dy, primitive.shape)
        windows.append(Window(rows.start, cols.start, hits))
        nearer = hits < depth[rows, cols]
        depth[rows, cols] = np.where(nearer, hits, depth[rows, cols])
        owner[rows, cols] = np.where(nearer, index, owner[rows, cols])
    return Render(depth, owner, tuple(primitives), tuple(windows), floor_incidence)
