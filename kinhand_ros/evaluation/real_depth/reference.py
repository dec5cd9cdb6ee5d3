"""The reference hand on real depth: the paper's hand, made from the person's pixels.

The data has no hand ground truth. The reference is the paper's hand (Guo et al. 2020,
eq. 11-12: the centroid of the depth pixels beyond the wrist), made from the SDK's own
wrist W and hand H of the paired frame and the person's pixels (non-zero in the
background-free depth), each back-projected to a 3D point P. With d = (H - W) / |H - W|
and along = (P - W) . d, a pixel belongs to the hand when all of:

1. it lies beyond the wrist: 0 < along <= ``HAND_LENGTH_M`` (0.20 m, a hand's length);
2. it lies near the wrist-to-hand axis: |P - W - along d| <= ``HAND_RADIUS_M`` (0.08 m:
   an open hand's span, fingers spread, is 16-20 cm; the SDK's axis is itself a couple of
   centimetres off). Known limit, measured on subject 2 (actions 1, 3, 9, 16): for a hand
   hanging edge on beside the thigh (3-5 cm wide) the corridor also takes the thigh beside
   it at the same depth. Narrowing it to 0.05 m drops the hanging left hand's pixels from
   138 to 76 and moves the reference's median x against the SDK hand from -3.2 to -1.4 cm,
   but leaves a quarter of all hand samples (the moving, open hands) without a reference,
   against an eighth at 0.08 m (see the report's ``excl``); 0.08 m is kept;
3. it lies at the depth of the hand, which leaves out a torso (or thigh) behind it:
   the hand's depth z_hand is the median depth of the pixels passing 1-2 whose depth lies
   within [z_H - ``SEED_NEAR_M``, z_H + ``SEED_FAR_M``] (0.15 m in front of, 0.05 m behind
   the SDK hand joint; z_H itself when there are none), and a pixel is kept when its depth
   lies within ``BAND_M`` (0.05 m) of z_hand.

The reference hand is the 3D mean of the kept points. With fewer than ``MIN_PIXELS`` (20)
kept pixels (or a wrist-to-hand distance under ``MIN_AXIS_M``, 0.01 m) there is no
reference for that hand in that frame: the frame is left out of the hand scores for the
raw tracker and the corrector alike, and counted. The reference wrist is the SDK wrist.
"""

from dataclasses import dataclass

import numpy as np

from kinhand_ros.core.types import Intrinsics

HAND_LENGTH_M = 0.20
HAND_RADIUS_M = 0.08
SEED_NEAR_M = 0.15
SEED_FAR_M = 0.05
BAND_M = 0.05
MIN_PIXELS = 20
MIN_AXIS_M = 0.01


@dataclass(frozen=True)
class ReferenceHand:
    """One reference hand.

    Attributes:
        centre: (3,) the mean of the hand's points, NaN when there is no reference.
        pixels: how many pixels were kept.
        depth_m: z_hand, the depth the band was centred on (NaN when none).
    """

    centre: np.ndarray
    pixels: int
    depth_m: float


NO_REFERENCE = ReferenceHand(np.full(3, np.nan), 0, float('nan'))


def hand_mask(depth_mm: np.ndarray, wrist: np.ndarray, hand: np.ndarray,
              camera: Intrinsics) -> tuple[np.ndarray, float]:
    """Return the (H, W) bool mask of the reference hand's pixels and z_hand (see module)."""
    mask = np.zeros(depth_mm.shape, bool)
    axis = hand - wrist
    length = float(np.linalg.norm(axis))
    if not (np.isfinite(length) and length >= MIN_AXIS_M and wrist[2] > 0):
        return mask, float('nan')
    direction = axis / length
    reach = HAND_LENGTH_M + HAND_RADIUS_M
    u, v = camera.project(wrist)
    radius_px = int(np.ceil(reach * camera.fx / max(wrist[2] - reach, 0.3)))
    u0, v0 = max(int(u) - radius_px, 0), max(int(v) - radius_px, 0)
    u1 = min(int(u) + radius_px + 1, depth_mm.shape[1])
    v1 = min(int(v) + radius_px + 1, depth_mm.shape[0])
    if u0 >= u1 or v0 >= v1:
        return mask, float('nan')
    rows, cols = np.nonzero(depth_mm[v0:v1, u0:u1])
    rows, cols = rows + v0, cols + u0
    z = depth_mm[rows, cols] * 0.001
    offset = camera.back_project(cols, rows, z) - wrist
    along = offset @ direction
    lateral = np.linalg.norm(offset - along[:, None] * direction, axis=1)
    near_axis = (along > 0.0) & (along <= HAND_LENGTH_M) & (lateral <= HAND_RADIUS_M)
    seeds = z[near_axis & (z >= hand[2] - SEED_NEAR_M) & (z <= hand[2] + SEED_FAR_M)]
    hand_depth = float(np.median(seeds)) if len(seeds) else float(hand[2])
    kept = near_axis & (np.abs(z - hand_depth) <= BAND_M)
    mask[rows[kept], cols[kept]] = True
    return mask, hand_depth


def reference_hand(depth_mm: np.ndarray, wrist: np.ndarray, hand: np.ndarray,
                   camera: Intrinsics) -> ReferenceHand:
    """Return the reference hand of one arm in one frame (see the module docstring).

    Args:
        depth_mm: (H, W) the person's depth in millimetres, 0 elsewhere (no background).
        wrist: (3,) the SDK wrist, optical frame.
        hand: (3,) the SDK hand.
        camera: the depth image's intrinsics.
    """
    mask, hand_depth = hand_mask(depth_mm, np.asarray(wrist, np.float64),
                                 np.asarray(hand, np.float64), camera)
    rows, cols = np.nonzero(mask)
    if len(rows) < MIN_PIXELS:
        return ReferenceHand(np.full(3, np.nan), int(len(rows)), hand_depth)
    points = camera.back_project(cols, rows, depth_mm[rows, cols] * 0.001)
    return ReferenceHand(points.mean(axis=0), int(len(rows)), hand_depth)
