"""Kinect v2 sensor effects on a noise-free depth image: noise, flying pixels, holes.

- Axial noise: sigma about 1.5 mm at 1 m, growing with distance to about 5 mm at 4 m,
  and up to half again toward the image corners (REFERENCE.md).
- Flying pixels: along depth edges, a share of pixels take a depth between the two sides
  (``classic``); or (``mixed``, the matrix model) pixels up to ``flying_width_px`` from an
  edge, on the near side, the far side or both, mix their own depth with the other side's
  at a uniform 0-1 ratio.
- Holes: some edge pixels, dark hair, a few dropout blobs on the background, the floor at
  grazing incidence, and anything beyond the 8 m range read 0.
"""

import cv2
import numpy as np

from kinhand_ros.sim.config import SceneConfig

MAX_RANGE_M = 8.0
EDGE_JUMP_M = 0.05
FLYING_SHARE = 0.35
EDGE_HOLE_SHARE = 0.12
HAIR_HOLE_SHARE = 0.3
DROPOUT_SHARE = 0.004


def axial_sigma(depth_m: np.ndarray, radial: np.ndarray) -> np.ndarray:
    """Return the Kinect v2 axial noise sigma (metres) at each depth.

    Args:
        depth_m: depths in metres.
        radial: distance from the principal point over the half diagonal (0 centre, 1 corner).
    """
    base = 0.0009 + 0.00045 * depth_m + 0.0001 * depth_m ** 2
    return base * (1.0 + 0.5 * radial ** 2)


def depth_edges(depth_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the edge mask and the 3x3 nearest and farthest depths of each pixel."""
    kernel = np.ones((3, 3), np.uint8)
    as_float = depth_m.astype(np.float32)
    nearest = cv2.erode(as_float, kernel).astype(np.float64)
    farthest = cv2.dilate(as_float, kernel).astype(np.float64)
    return (farthest - nearest) > EDGE_JUMP_M, nearest, farthest


def _edge_sides(depth_m: np.ndarray, width_px: int) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """Return the edge mask within ``width_px``, the near-side mask and the other side's depth."""
    kernel = np.ones((2 * width_px + 1, 2 * width_px + 1), np.uint8)
    as_float = depth_m.astype(np.float32)
    nearest = cv2.erode(as_float, kernel).astype(np.float64)
    farthest = cv2.dilate(as_float, kernel).astype(np.float64)
    edges = (farthest - nearest) > EDGE_JUMP_M
    near_side = (depth_m - nearest) < (farthest - depth_m)
    return edges, near_side, np.where(near_side, farthest, nearest)


def mixed_flying(depth_m: np.ndarray, pick: np.ndarray, mix: np.ndarray,
                 cfg: SceneConfig) -> tuple[np.ndarray, np.ndarray]:
    """Return the pixels the ``mixed`` flying-pixel model changes, and their new depths.

    A changed pixel's depth is ``own + mix * (other side - own)``: ``mix`` is uniform 0-1.
    """
    edges, near_side, other = _edge_sides(depth_m, cfg.flying_width_px)
    side = {'both': np.ones_like(near_side), 'near': near_side, 'far': ~near_side}
    flying = edges & side[cfg.flying_side] & (pick < cfg.flying_share)
    return flying, depth_m + mix * (other - depth_m)


def _blobs(rng: np.random.Generator, shape: tuple[int, int], share: float) -> np.ndarray:
    """Return a mask of smooth random blobs covering about ``share`` of the image."""
    coarse = rng.standard_normal((shape[0] // 24 + 1, shape[1] // 24 + 1)).astype(np.float32)
    smooth = cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)
    return smooth > np.quantile(smooth, 1.0 - share)


def apply_sensor(depth_m: np.ndarray, radial: np.ndarray, body_mask: np.ndarray,
                 hair_mask: np.ndarray, floor_incidence: np.ndarray, cfg: SceneConfig,
                 rng: np.random.Generator) -> np.ndarray:
    """Turn a noise-free depth image into a Kinect v2 16UC1 frame.

    Args:
        depth_m: (H, W) noise-free depth in metres.
        radial: (H, W) normalised distance of each pixel from the principal point.
        body_mask: (H, W) bool, pixels of any body.
        hair_mask: (H, W) bool, pixels of the top and back of heads (dark hair).
        floor_incidence: (H, W) cosine of each ray with the floor normal (1 off the floor).
        cfg: which effects are on.
        rng: the scene's random generator (always drawn from, so switches do not shift it).

    Returns:
        (H, W) uint16 millimetres, 0 = no reading.
    """
    shape = depth_m.shape
    noise = rng.standard_normal(shape)
    mix = rng.random(shape)
    pick = rng.random(shape)
    dropout = _blobs(rng, shape, DROPOUT_SHARE)
    out = depth_m.copy()
    if cfg.depth_noise:
        out = out + noise * axial_sigma(depth_m, radial)
    edges, nearest, farthest = depth_edges(depth_m)
    if cfg.flying_pixels and cfg.flying_model == 'classic':
        flying = edges & (pick < FLYING_SHARE)
        out = np.where(flying, nearest + mix * (farthest - nearest), out)
    elif cfg.flying_pixels:
        flying, mixed = mixed_flying(depth_m, pick, mix, cfg)
        out = np.where(flying, mixed, out)
    valid = np.isfinite(out) & (out > 0.0) & (out < MAX_RANGE_M)
    if cfg.holes:
        edge_holes = edges & (pick > 1.0 - EDGE_HOLE_SHARE)
        hair_holes = hair_mask & (mix < HAIR_HOLE_SHARE)
        background_holes = dropout & ~body_mask
        grazing = floor_incidence < 0.12
        grazing_holes = grazing & (mix < (0.12 - floor_incidence) / 0.12)
        valid &= ~(edge_holes | hair_holes | background_holes | grazing_holes)
    millimetres = np.where(valid, np.rint(out * 1000.0), 0.0)
    return np.clip(millimetres, 0, 65535).astype(np.uint16)
