"""Step 1 of the paper: the body's region in the depth image, median filtered.

Everything here works on a crop around the body (its region of interest, from the
skeleton's projection), never on the whole image. The body is taken from the Kinect body
index map when there is one; otherwise from a depth band around the spine joints, kept to
the connected component that holds the torso, so trackers without a body index work too.
A depth median filter then removes isolated noise while keeping the body's edges.
"""

import math
from dataclasses import dataclass, field
from typing import Optional

import cv2
import numba
import numpy as np

from kinhand_ros.core import body_pixels
from kinhand_ros.core.body_pixels import RegionBuffers, index_mask, masked_box, to_metres
from kinhand_ros.core.joints import ARMS, SPINE_JOINTS, Joint, TrackingState
from kinhand_ros.core.types import BodySkeleton, Intrinsics

NO_BODY = 255
_ELBOWS = np.array([chain.elbow for chain in ARMS.values()], dtype=np.int64)
# Joints whose pixels should lie on the body's own surface (seeds for matching and labels).
_SEED_JOINTS = SPINE_JOINTS + (Joint.SHOULDER_LEFT, Joint.SHOULDER_RIGHT,
                               Joint.HIP_LEFT, Joint.HIP_RIGHT)
_SEED_JOINT_ARRAY = np.array(_SEED_JOINTS, dtype=np.int64)
_INFERRED = int(TrackingState.INFERRED)


@dataclass(frozen=True)
class Roi:
    """A rectangle of the image: rows [top, bottom), columns [left, right)."""

    top: int
    left: int
    bottom: int
    right: int

    @property
    def slices(self) -> tuple[slice, slice]:
        """The (rows, columns) slices of this rectangle."""
        return slice(self.top, self.bottom), slice(self.left, self.right)

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width)."""
        return self.bottom - self.top, self.right - self.left

    def is_empty(self) -> bool:
        """True when the rectangle has no pixel."""
        return self.bottom <= self.top or self.right <= self.left


@dataclass(frozen=True)
class BodyRegion:
    """The body's pixels inside its region of interest.

    Attributes:
        roi: where the crop lies in the image.
        mask: (h, w) bool, True on the body.
        depth: (h, w) float32 median-filtered depth in metres, 0 off the body.
        source: 'body_index' or 'depth_band'.
        raw_depth: (h, w) float32 unfiltered depth in metres, 0 off the body. The hand is
            measured on it: at a distance a hand is only a few pixels wide, and the median
            filter would replace it by the leg or torso beside it.
        box: a box in crop coordinates holding every pixel of ``mask`` (empty for an empty
            mask); None when not computed.
        gathered: the arm points gathered on the region so far (``hand_cut``'s, by what was
            asked): an arm asks for the same points up to three times.
    """

    roi: Roi
    mask: np.ndarray
    depth: np.ndarray
    source: str
    raw_depth: np.ndarray
    box: Optional[Roi] = None
    gathered: dict = field(default_factory=dict, compare=False, repr=False)


# No depth camera sees a joint this far away (metres, along any camera axis).
MAX_JOINT_M = 50.0


def usable_joints(skeleton: BodySkeleton) -> np.ndarray:
    """(25,) bool: joints that are tracked or inferred, finite, in front of the camera and
    within ``MAX_JOINT_M`` of it (farther is no depth camera's joint but garbage, whose squares
    would overflow)."""
    positions = np.ascontiguousarray(skeleton.positions, dtype=np.float64)
    usable = np.empty(positions.shape[0], np.bool_)
    _usable_into(positions, np.ascontiguousarray(skeleton.states), _INFERRED, usable)
    return usable


@numba.njit(cache=True, nogil=True)
def _usable_into(positions: np.ndarray, states: np.ndarray, inferred: int,
                 usable: np.ndarray) -> None:
    """``usable_joints`` into ``usable`` (a returned array costs its boxing, more than this)."""
    for joint in range(positions.shape[0]):
        x, y, z = positions[joint, 0], positions[joint, 1], positions[joint, 2]
        usable[joint] = (np.isfinite(x) and np.isfinite(y) and np.isfinite(z) and z > 0.1
                         and z < MAX_JOINT_M and abs(x) < MAX_JOINT_M and abs(y) < MAX_JOINT_M
                         and states[joint] >= inferred)


def body_roi(skeleton: BodySkeleton, intrinsics: Intrinsics, margin_m: float,
             reach_m: float, usable: Optional[np.ndarray] = None) -> Optional[Roi]:
    """The body's region of interest: its joints' projection plus margins.

    Args:
        skeleton: the body.
        intrinsics: the depth image's intrinsics.
        margin_m: margin around every joint (metres at the joint's depth).
        reach_m: extra reach around each elbow, so a hand the tracker lost stays inside.
        usable: ``usable_joints(skeleton)`` when already known.

    Returns:
        The rectangle clipped to the image, or None when no joint can be projected.
    """
    if usable is None:
        usable = usable_joints(skeleton)
    top, left, bottom, right = _roi_of(
        np.ascontiguousarray(skeleton.positions, dtype=np.float64), usable, _ELBOWS,
        intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy, intrinsics.width,
        intrinsics.height, float(margin_m), float(reach_m))
    roi = Roi(top, left, bottom, right)
    return None if roi.is_empty() else roi


@numba.njit(cache=True, nogil=True)
def _roi_of(positions: np.ndarray, usable: np.ndarray, elbows: np.ndarray, fx: float,
            fy: float, cx: float, cy: float, width: int, height: int, margin_m: float,
            reach_m: float) -> tuple[int, int, int, int]:
    """``body_roi`` compiled: (top, left, bottom, right), empty when no joint is usable."""
    low_u, high_u, low_v, high_v = np.inf, -np.inf, np.inf, -np.inf
    count = 0
    for pass_index in range(2):
        # The usable joints with the margin, then the usable elbows again with the reach.
        joints = np.arange(positions.shape[0]) if pass_index == 0 else elbows
        radius_m = margin_m if pass_index == 0 else reach_m
        for joint in joints:
            if not usable[joint]:
                continue
            count += 1
            z = positions[joint, 2]
            u = fx * positions[joint, 0] / z + cx
            v = fy * positions[joint, 1] / z + cy
            radius = radius_m * fx / z
            low_u, high_u = min(low_u, u - radius), max(high_u, u + radius)
            low_v, high_v = min(low_v, v - radius), max(high_v, v + radius)
    if count == 0:
        return 0, 0, 0, 0
    # Far outside the image is as good as just outside (and keeps infinities out).
    left = int(math.floor(min(max(low_u, -2.0), width + 2.0)))
    right = int(math.ceil(min(max(high_u, -2.0), width + 2.0))) + 1
    top = int(math.floor(min(max(low_v, -2.0), height + 2.0)))
    bottom = int(math.ceil(min(max(high_v, -2.0), height + 2.0))) + 1
    return (min(max(top, 0), height), min(max(left, 0), width), min(max(bottom, 0), height),
            min(max(right, 0), width))


def joint_pixels(skeleton: BodySkeleton, joints: tuple[int, ...], intrinsics: Intrinsics,
                 roi: Roi, usable: Optional[np.ndarray] = None) -> np.ndarray:
    """(n, 2) int (row, column) crop coordinates of the usable ``joints`` inside ``roi``.

    ``usable`` is ``usable_joints(skeleton)`` when already known.
    """
    if usable is None:
        usable = usable_joints(skeleton)
    chosen = [j for j in joints if usable[j]]
    if not chosen:
        return np.zeros((0, 2), dtype=np.int64)
    # Usable joints lie in front of the camera: the projection needs no guard.
    points = skeleton.positions[chosen]
    rows = np.rint(intrinsics.fy * points[:, 1] / points[:, 2] + intrinsics.cy).astype(
        np.int64) - roi.top
    cols = np.rint(intrinsics.fx * points[:, 0] / points[:, 2] + intrinsics.cx).astype(
        np.int64) - roi.left
    height, width = roi.shape
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    return np.stack([rows[inside], cols[inside]], axis=1)


def match_body_index(body_index_crop: np.ndarray, skeleton: BodySkeleton,
                     intrinsics: Intrinsics, roi: Roi,
                     usable: Optional[np.ndarray] = None) -> Optional[int]:
    """The body index value under most of the skeleton's seed joints (spine, shoulders,
    hips) in the crop ``roi``; None when all of them show background.

    ``usable`` is ``usable_joints(skeleton)`` when already known.
    """
    if usable is None:
        usable = usable_joints(skeleton)
    matched = _matched_index(body_index_crop, np.ascontiguousarray(
        skeleton.positions, dtype=np.float64), usable, _SEED_JOINT_ARRAY, intrinsics.fx,
        intrinsics.fy, intrinsics.cx, intrinsics.cy, roi.top, roi.left)
    return matched if matched >= 0 else None


@numba.njit(cache=True, nogil=True)
def _matched_index(index_crop: np.ndarray, positions: np.ndarray, usable: np.ndarray,
                   joints: np.ndarray, fx: float, fy: float, cx: float, cy: float, top: int,
                   left: int) -> int:
    """The most frequent body index value under the ``joint_pixels`` of ``joints`` (the
    lowest value of a tie); -1 when all show background."""
    height, width = index_crop.shape
    counts = np.zeros(256, np.int64)
    for joint in joints:
        if not usable[joint]:
            continue
        z = positions[joint, 2]
        row = np.int64(np.rint(fy * positions[joint, 1] / z + cy)) - top
        col = np.int64(np.rint(fx * positions[joint, 0] / z + cx)) - left
        if 0 <= row < height and 0 <= col < width and index_crop[row, col] != NO_BODY:
            counts[index_crop[row, col]] += 1
    best = -1
    for value in range(256):
        if counts[value] > 0 and (best < 0 or counts[value] > counts[best]):
            best = value
    return best


def _median(depth: np.ndarray, kernel: int) -> np.ndarray:
    """Median filter of a crop (uint16 or float32); exact for every odd kernel size."""
    if kernel <= 1:
        return depth
    if kernel <= 5:
        return cv2.medianBlur(np.ascontiguousarray(depth), kernel)
    # OpenCV only filters 8-bit images with kernels above 5.
    pad = kernel // 2
    padded = np.pad(depth, pad, mode='constant')
    windows = np.lib.stride_tricks.sliding_window_view(padded, (kernel, kernel))
    return np.median(windows, axis=(2, 3)).astype(depth.dtype)


def _depth_band_mask(raw: np.ndarray, skeleton: BodySkeleton, intrinsics: Intrinsics,
                     roi: Roi, band_m: float, unit_m: float) -> np.ndarray:
    """The body without a body index: a depth band around the spine, its torso component."""
    seeds = joint_pixels(skeleton, _SEED_JOINTS, intrinsics, roi)
    usable = usable_joints(skeleton)
    spine = [j for j in SPINE_JOINTS if usable[j]]
    spine_z = float(np.median(skeleton.positions[spine, 2])) if spine else None
    if len(seeds):
        samples = raw[seeds[:, 0], seeds[:, 1]].astype(np.float64) * unit_m
        samples = samples[np.isfinite(samples) & (samples > 0)]
        if samples.size:
            spine_z = float(np.median(samples))
    if spine_z is None:
        return np.zeros(raw.shape, dtype=bool)
    joints_z = skeleton.positions[usable, 2]
    near = min(spine_z - band_m, float(joints_z.min()) - 0.25)
    far = spine_z + band_m
    metres = raw.astype(np.float32) * np.float32(unit_m)
    band = (metres > near) & (metres < far)
    if len(seeds) == 0:
        return band
    count, labels = cv2.connectedComponents(band.view(np.uint8), connectivity=8)
    keep = np.zeros(count, dtype=bool)
    keep[labels[seeds[:, 0], seeds[:, 1]]] = True
    keep[0] = False
    return keep[labels] & band


def _crop_readings(depth: np.ndarray, roi: Roi) -> tuple[np.ndarray, np.ndarray,
                                                          tuple[int, int]]:
    """The crop's readings (uint16 units, or float32 with no reading as 0), and where the
    masking reads them: the image itself at the crop's origin when they need no conversion
    (a whole image's rows are contiguous, a crop's are not, and only contiguous rows let
    the compiled loop vectorize), else the converted crop at (0, 0)."""
    raw = depth[roi.slices]
    if raw.dtype.kind == 'f':
        raw = np.nan_to_num(raw.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0)
        raw[raw < 0] = 0
    elif raw.dtype != np.uint16:
        raw = np.clip(raw, 0, 65535).astype(np.uint16)
    else:
        return raw, depth, (roi.top, roi.left)
    return raw, raw, (0, 0)


def extract_body_region(depth: np.ndarray, depth_unit_m: float, skeleton: BodySkeleton,
                        intrinsics: Intrinsics, roi: Roi, median_kernel: int, band_m: float,
                        body_index: Optional[np.ndarray] = None,
                        index_value: Optional[int] = None,
                        usable: Optional[np.ndarray] = None,
                        buffers: Optional[RegionBuffers] = None) -> BodyRegion:
    """Step 1: the body's median-filtered depth inside ``roi``.

    Args:
        depth: (H, W) full depth image (uint16 units or float metres; 0 or NaN = no reading).
        depth_unit_m: metres per depth unit.
        skeleton: the body.
        intrinsics: the depth image's intrinsics.
        roi: the body's region of interest.
        median_kernel: odd kernel size of the depth median filter.
        band_m: half-width of the depth band used without a body index.
        body_index: optional (H, W) uint8 body index map.
        index_value: this body's value in ``body_index``; matched from the skeleton's
            projection when None.
        usable: ``usable_joints(skeleton)`` when already known.
        buffers: reused arrays to write the region into (valid until the next region is
            made from them); new arrays when None.

    Returns:
        The body region (its mask may be empty when nothing matched).
    """
    rows, cols = roi.slices
    raw, readings, origin = _crop_readings(depth, roi)
    source = 'depth_band'
    mask = None
    bounds = None
    if body_index is not None and body_index.shape == depth.shape:
        index_crop = body_index[rows, cols]
        if index_value is None:
            index_value = match_body_index(index_crop, skeleton, intrinsics, roi, usable)
        if index_value is not None:
            mask, *bounds = index_mask(index_crop, int(index_value), None if buffers is None
                                       else buffers.take('mask', roi.shape, np.bool_))
            source = 'body_index'
    if mask is None:
        mask = _depth_band_mask(raw, skeleton, intrinsics, roi, band_m, depth_unit_m)
    # Only a box around the body (and the filter's reach around it) is worked on: the crop
    # is wider than the body (it reaches around the elbows) and is zero elsewhere.
    left, top, width, height = bounds or cv2.boundingRect(mask.view(np.uint8))
    if width == 0 or height == 0:
        empty = np.zeros(mask.shape, dtype=np.float32)
        return BodyRegion(roi, mask, empty, source, empty.copy(), Roi(0, 0, 0, 0))
    bottom, right = top + height, left + width
    reach = max(median_kernel // 2, 0)
    box = (max(top - reach, 0), max(left - reach, 0), bottom + reach, right + reach)
    masked = masked_box(readings, origin[0], origin[1], mask, *box)
    filtered = _median(masked, median_kernel)
    # Keep the edges: the filter reads the background as zeros, so along the silhouette it
    # would erase the body's outer pixels (a hand at 4 m is only a few pixels wide); those
    # keep their own reading. The filter may also fill background pixels next to the body:
    # the body's own silhouette is kept.
    metres, raw_metres = to_metres(filtered, masked, mask, box[0], box[1],
                                   np.float32(depth_unit_m), *_depth_buffers(buffers, mask.shape))
    return BodyRegion(roi, mask, metres, source, raw_metres, Roi(top, left, bottom, right))


def _depth_buffers(buffers: Optional[RegionBuffers], shape: tuple[int, int]
                   ) -> tuple[Optional[np.ndarray], Optional[np.ndarray]]:
    """The (metres, raw_metres) arrays a region is written into; None: new ones."""
    if buffers is None:
        return None, None
    return (buffers.take('metres', shape, np.float32),
            buffers.take('raw_metres', shape, np.float32))


def warm_up() -> None:
    """Compile this step's kernels (or load them from numba's cache) for every layout.

    The crops of the image are strided views, or contiguous when a crop spans whole rows:
    numba compiles each layout apart, and both are compiled here, not during a frame.
    """
    skeleton = BodySkeleton(1, np.ones((25, 3)), np.full(25, 2, dtype=np.uint8))
    body_roi(skeleton, Intrinsics(100.0, 100.0, 2.0, 2.0, 4, 4), 0.1, 0.3)
    usable = usable_joints(skeleton)
    image_index = np.zeros((6, 6), dtype=np.uint8)
    for index in (image_index, image_index[1:5, 1:5]):
        _matched_index(index, skeleton.positions, usable, _SEED_JOINT_ARRAY, 100.0, 100.0,
                       2.0, 2.0, 0, 0)
    body_pixels.warm_up()
