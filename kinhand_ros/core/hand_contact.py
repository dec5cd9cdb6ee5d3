"""Whether a hand touches another surface: the share of its rim that the body continues at
the hand's own depth.

A hand held free has the background, or a surface well behind it, around its rim. A hand
resting on the lap or held against the torso or the face has body pixels at its own depth
beside it, and then its depth segment can take part of that surface with it: the segment's
centroid is no longer the visible hand (at a desk it lies 2-3 cm deep). The forearm, which
always continues the hand at its depth, is not counted.
"""

import numba
import numpy as np

from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.hand_centroid import HandSegment
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.core.vector3 import all_finite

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
        elbow: (3,) float64, the arm's elbow.
        wrist: (3,) float64, the arm's wrist.
    """
    if segment.count == 0 or not all_finite(segment.position):
        return 0.0
    # The segment's crop lies inside the region; its offset is what its centroid adds to the
    # mean of its (integer) columns and rows.
    count = segment.count
    left = int(round(segment.centroid[0] - int(segment.cols.sum()) / count)) - region.roi.left
    top = int(round(segment.centroid[1] - int(segment.rows.sum()) / count)) - region.roi.top
    near, far = _ring(intrinsics, float(segment.position[2]))
    camera = np.array([intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy,
                       float(region.roi.top), float(region.roi.left)])
    contact, counted = _contact_kernel(
        segment.rows + top, segment.cols + left, segment.depth, region.mask, region.raw_depth,
        camera, elbow, wrist, near, far, _CONTACT_DEPTH_M, _FOREARM_RADIUS_M)
    return contact / counted if counted else 0.0


@numba.njit(cache=True, nogil=True)
def _contact_kernel(rows: np.ndarray, cols: np.ndarray, depths: np.ndarray, mask: np.ndarray,
                    raw_depth: np.ndarray, camera: np.ndarray, elbow: np.ndarray,
                    wrist: np.ndarray, near: int, far: int, contact_depth: float,
                    forearm_radius: float):
    """``contact_share`` compiled: (contact neighbours, counted neighbours)."""
    fx, fy, cx, cy, top, left = camera[0], camera[1], camera[2], camera[3], camera[4], camera[5]
    height, width = mask.shape
    # The hand's pixels flagged in their own box (a region-sized array is zeroed per call).
    low_row, low_col, high_row, high_col = height, width, -1, -1
    for index in range(rows.size):
        if 0 <= rows[index] < height and 0 <= cols[index] < width:
            low_row, high_row = min(low_row, rows[index]), max(high_row, rows[index])
            low_col, high_col = min(low_col, cols[index]), max(high_col, cols[index])
    in_hand = np.zeros((max(high_row - low_row + 1, 0), max(high_col - low_col + 1, 0)),
                       np.bool_)
    for index in range(rows.size):
        if 0 <= rows[index] < height and 0 <= cols[index] < width:
            in_hand[rows[index] - low_row, cols[index] - low_col] = True
    steps = (near, -near, far, -far)
    direction = wrist - elbow
    length_sq = direction[0] ** 2 + direction[1] ** 2 + direction[2] ** 2
    contact, on_forearm, total = 0, 0, 0
    for index in range(rows.size):
        row, col, hand_depth = rows[index], cols[index], depths[index]
        if not (0 <= row < height and 0 <= col < width):
            continue
        for axis in range(2):
            for step in steps:
                r = row + step if axis == 0 else row
                c = col + step if axis == 1 else col
                if not (0 <= r < height and 0 <= c < width) or (
                        low_row <= r <= high_row and low_col <= c <= high_col
                        and in_hand[r - low_row, c - low_col]):
                    continue
                total += 1
                z = np.float64(raw_depth[r, c])
                if not mask[r, c] or not z > 0 or abs(z - hand_depth) >= contact_depth:
                    continue
                x = (c + left - cx) * z / fx - elbow[0]
                y = (r + top - cy) * z / fy - elbow[1]
                dz = z - elbow[2]
                along = 0.0
                if length_sq > 0:
                    along = (x * direction[0] + y * direction[1] + dz * direction[2]) / length_sq
                    along = min(max(along, 0.0), 1.0)
                qx, qy = x - along * direction[0], y - along * direction[1]
                qz = dz - along * direction[2]
                if qx * qx + qy * qy + qz * qz > forearm_radius * forearm_radius:
                    contact += 1
                else:
                    on_forearm += 1
    # The forearm's own neighbours are neither contact nor free rim.
    return contact, total - on_forearm


def _ring(intrinsics: Intrinsics, depth_m: float) -> tuple[int, int]:
    """The near and far steps (pixels) of the rim's neighbours for a hand at ``depth_m``."""
    pixels_per_m = intrinsics.fx / depth_m if depth_m > 0 else 0.0
    return (max(1, int(round(_RING_M * pixels_per_m))),
            max(2, int(round(2.0 * _RING_M * pixels_per_m))))


def warm_up() -> None:
    """Compile (or load from numba's cache) the contact kernel now."""
    mask = np.ones((3, 3), dtype=np.bool_)
    depth = np.ones((3, 3), dtype=np.float32)
    _contact_kernel(np.array([1], np.int64), np.array([1], np.int64), np.ones(1), mask, depth,
                    np.array([100.0, 100.0, 1.0, 1.0, 0.0, 0.0]), np.zeros(3),
                    np.array([0.1, 0.0, 0.0]), 1, 2, 0.04, 0.05)
