"""Whether a hand touches another surface: the share of its rim that the body continues at
the hand's own depth.

A hand held free has the background, or a surface well behind it, around its rim. A hand
resting on the lap or held against the torso or the face has body pixels at its own depth
beside it, and then its depth segment can take part of that surface with it: the segment's
centroid is no longer the visible hand (at a desk it lies 2-3 cm deep). The forearm, which
always continues the hand at its depth, is not counted.
"""

import numpy as np

from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.hand_centroid import HandSegment
from kinhand_ros.core.types import Intrinsics

# The rim's neighbours: about this far (and twice this far) from the hand's pixels along the
# rows and the columns, at least one (two) pixels: a ring of the same width in metres at any
# resolution or decimation.
_RING_M = 0.008
# A neighbour this close in depth to the hand pixel beside it continues the hand's surface.
_CONTACT_DEPTH_M = 0.04
# Neighbours this close to the forearm (elbow to wrist) are the arm the hand is on.
_FOREARM_RADIUS_M = 0.05


def contact_share(segment: HandSegment, region: BodyRegion, intrinsics: Intrinsics,
                  elbow: np.ndarray, wrist: np.ndarray) -> float:
    """The share of the hand segment's neighbours that are another surface at its depth.

    Every neighbour pixel (``_RING_M`` and twice that away, not in the segment) counts once
    per hand pixel beside it: background or missing depth, a body pixel at another depth, or
    a body pixel within ``_CONTACT_DEPTH_M`` of that hand pixel's depth and off the forearm
    (the contact). Such pixels on the forearm are not counted. 0.0 for an empty segment.

    Args:
        segment: the hand's pixels (``find_arm_hand``'s segment: crop coordinates whose
            crop lies inside ``region``).
        region: the body's region the segment was found in.
        intrinsics: the intrinsics of the grid the region is worked on.
        elbow: (3,) the arm's elbow.
        wrist: (3,) the arm's wrist.
    """
    if segment.count == 0 or not np.isfinite(segment.centroid).all():
        return 0.0
    # The segment's crop lies inside the region; its offset is what its centroid adds to the
    # mean of its (integer) columns and rows.
    left = int(round(segment.centroid[0] - float(segment.cols.mean()))) - region.roi.left
    top = int(round(segment.centroid[1] - float(segment.rows.mean()))) - region.roi.top
    height, width = region.mask.shape
    rows, cols = segment.rows + top, segment.cols + left
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    rows, cols, depths = rows[inside], cols[inside], segment.depth[inside]
    in_hand = np.zeros((height, width), dtype=bool)
    in_hand[rows, cols] = True
    row_offsets, col_offsets = _ring(intrinsics, float(np.median(depths)) if depths.size else 0.0)
    near_rows, near_cols = (rows + row_offsets).ravel(), (cols + col_offsets).ravel()
    hand_depth = np.broadcast_to(depths, (row_offsets.size, depths.size)).ravel()
    keep = (near_rows >= 0) & (near_rows < height) & (near_cols >= 0) & (near_cols < width)
    near_rows, near_cols, hand_depth = near_rows[keep], near_cols[keep], hand_depth[keep]
    outside = ~in_hand[near_rows, near_cols]
    near_rows, near_cols, hand_depth = near_rows[outside], near_cols[outside], hand_depth[outside]
    if near_rows.size == 0:
        return 0.0
    depth = region.raw_depth[near_rows, near_cols].astype(np.float64)
    close = (region.mask[near_rows, near_cols] & (depth > 0)
             & (np.abs(depth - hand_depth) < _CONTACT_DEPTH_M))
    if not close.any():
        return 0.0
    u = near_cols[close] + region.roi.left
    v = near_rows[close] + region.roi.top
    z = depth[close]
    points = np.stack([(u - intrinsics.cx) * z / intrinsics.fx,
                       (v - intrinsics.cy) * z / intrinsics.fy, z], axis=1)
    off_arm = int((_distance_to_segment(points, elbow, wrist) > _FOREARM_RADIUS_M).sum())
    # The forearm's own neighbours are neither contact nor free rim.
    counted = near_rows.size - (z.size - off_arm)
    return off_arm / counted if counted else 0.0


def _ring(intrinsics: Intrinsics, depth_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(8, 1) row and column offsets of the rim's neighbours for a hand at ``depth_m``."""
    pixels_per_m = intrinsics.fx / depth_m if depth_m > 0 else 0.0
    near = max(1, int(round(_RING_M * pixels_per_m)))
    far = max(2, int(round(2.0 * _RING_M * pixels_per_m)))
    steps = np.array([near, -near, far, -far])
    zeros = np.zeros(4, dtype=np.int64)
    return (np.concatenate([steps, zeros])[:, None], np.concatenate([zeros, steps])[:, None])


def _distance_to_segment(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """(n,) distance of each point from the segment ``start``-``end``."""
    start = np.asarray(start, dtype=np.float64)
    direction = np.asarray(end, dtype=np.float64) - start
    length_sq = float(direction @ direction)
    if length_sq <= 0.0:
        return np.linalg.norm(points - start, axis=1)
    along = np.clip((points - start) @ direction / length_sq, 0.0, 1.0)
    return np.linalg.norm(points - (start + along[:, None] * direction), axis=1)
