"""A body's pixels at a bounded density: the depth image decimated for near bodies.

Every step of the core works on the pixels a body covers, and their number grows with the
inverse square of the body's distance: a person 1 m from a Kinect v2 covers about sixteen
times the pixels of one at 4 m, for no gain in accuracy (a hand 1 m away is about 60 px
long where a dozen are enough). A body nearer than the configured density needs is worked
on a decimated view of the frame instead: every ``stride``-th pixel of every
``stride``-th row of the depth and body index images (nearest neighbour, a numpy view, no
copy), with intrinsics scaled to match. Every step takes the intrinsics and returns 3D
points, so the result is in the camera's metres whatever the stride.

The stride is the largest integer that keeps at least ``pixel_density_px_per_m`` pixels per
metre at the body's depth (the median depth of its spine joints): the body is never worked
on coarser than that density, and never finer than twice it (once decimation starts). The
cost is bounded by that of a body at full resolution where decimation starts
(``min(fx, fy) / (2 * density)`` metres), not by the nearest body's.

Settings counted in pixels (``median_kernel``, ``block_size_px``, ``min_hand_pixels``) count
pixels of the grid the body is worked on, and are left as they are on purpose. A decimated
body is seen at the density of a body farther away at full resolution, the distance those
settings were tuned for: a 5 px median keeps the metric reach it has for a far body
(5 / density metres) instead of shrinking to a millimetre-sized one, and a hand segment of
fewer than ``min_hand_pixels`` samples is as unreliable on a decimated grid as on a full one
(counting each sample as ``stride ** 2`` pixels let one-sample segments through, measured
worse). Only the hand's learned size, a physical area compared across frames, counts
full-resolution pixels (each sample stands for ``pixel_area(stride)`` of them), so it still
holds when the body's stride changes.
"""

import math
import sys
from typing import Optional

import numba
import numpy as np

from kinhand_ros.core.joints import SPINE_JOINTS
from kinhand_ros.core.types import BodySkeleton, Frame, Intrinsics

# Beyond this the body is a few pixels whatever the density asked: a stride this large
# only comes from a joint at a nonsensical depth.
MAX_STRIDE = 16
_SPINE = np.array(SPINE_JOINTS, dtype=np.int64)


def body_depth_m(skeleton: BodySkeleton, usable: np.ndarray) -> Optional[float]:
    """The body's depth: the median depth of its usable spine joints, else of all usable ones.

    Args:
        skeleton: the body.
        usable: ``body_region.usable_joints(skeleton)``.

    Returns:
        Metres, or None when no joint is usable.
    """
    depth = _median_depth(np.ascontiguousarray(skeleton.positions, dtype=np.float64),
                          np.ascontiguousarray(usable, dtype=np.bool_), _SPINE)
    return None if math.isnan(depth) else depth


@numba.njit(cache=True, nogil=True)
def _median_depth(positions: np.ndarray, usable: np.ndarray, spine: np.ndarray) -> float:
    """``body_depth_m`` compiled (np.median's arithmetic); NaN when no joint is usable."""
    depths = np.empty(positions.shape[0])
    count = 0
    for joint in spine:
        if usable[joint]:
            depths[count] = positions[joint, 2]
            count += 1
    if count == 0:
        for joint in range(positions.shape[0]):
            if usable[joint]:
                depths[count] = positions[joint, 2]
                count += 1
    if count == 0:
        return np.nan
    ordered = np.sort(depths[:count])
    middle = count // 2
    if count % 2:
        return ordered[middle]
    return (ordered[middle - 1] + ordered[middle]) / 2.0


def choose_stride(intrinsics: Intrinsics, depth_m: Optional[float],
                  density_px_per_m: float) -> int:
    """The largest stride that keeps ``density_px_per_m`` pixels per metre at ``depth_m``.

    ``s = floor(min(fx, fy) / depth_m / density_px_per_m)``, at least 1 and at most
    ``MAX_STRIDE``; 1 when the density is 0 (off) or the depth unknown or not positive.
    """
    if not density_px_per_m > 0 or depth_m is None or not depth_m > 0:
        return 1
    focal = min(intrinsics.fx, intrinsics.fy)
    native = focal / depth_m
    if not math.isfinite(native):
        return 1
    return int(min(max(math.floor(native / density_px_per_m), 1), MAX_STRIDE))


def decimate_intrinsics(intrinsics: Intrinsics, stride: int) -> Intrinsics:
    """The intrinsics of ``image[::stride, ::stride]``.

    Pixel (u', v') of the decimated image is pixel (stride u', stride v') of the full one,
    so u' = u / stride: the focal lengths and the principal point are divided by the
    stride; the size is that of the numpy slice (rounded up).
    """
    if stride == 1:
        return intrinsics
    return Intrinsics(intrinsics.fx / stride, intrinsics.fy / stride, intrinsics.cx / stride,
                      intrinsics.cy / stride, -(-intrinsics.width // stride),
                      -(-intrinsics.height // stride))


def decimate_frame(frame: Frame, stride: int) -> Frame:
    """``frame`` with its depth and body index decimated by ``stride`` (views, no copy).

    The stamp, depth unit, skeletons and body index ids are those of ``frame``; a stride of
    1 returns ``frame`` itself.
    """
    if stride == 1:
        return frame
    body_index = frame.body_index
    if body_index is not None:
        body_index = body_index[::stride, ::stride]
    return _with_images(frame, frame.depth[::stride, ::stride], body_index,
                        decimate_intrinsics(frame.intrinsics, stride))


def pixel_area(stride: int) -> int:
    """The full-resolution pixels one pixel of a grid decimated by ``stride`` stands for."""
    return stride * stride


def body_frame(frame: Frame, skeleton: BodySkeleton, usable: np.ndarray,
               density_px_per_m: float,
               by_stride: Optional[dict[int, Frame]] = None) -> tuple[Frame, int]:
    """The frame one body is worked on, and its stride.

    Args:
        frame: the full-resolution frame (already checked: 2D depth matching its intrinsics).
        skeleton: the body.
        usable: ``body_region.usable_joints(skeleton)``.
        density_px_per_m: the ``pixel_density_px_per_m`` setting (0 = full resolution).
        by_stride: the frame's decimations made so far (stride -> frame), shared by its
            bodies; a decimation is made once a frame and added to it, as contiguous
            copies (``shared_decimation``). None: a view of ``frame`` per call.

    Returns:
        (``decimate_frame(frame, stride)``, or the same pixels copied, and stride).
    """
    if not density_px_per_m > 0:
        return frame, 1
    stride = choose_stride(frame.intrinsics, body_depth_m(skeleton, usable), density_px_per_m)
    if by_stride is None or stride == 1:
        return decimate_frame(frame, stride), stride
    decimated = by_stride.get(stride)
    if decimated is None:
        decimated = by_stride[stride] = shared_decimation(frame, stride)
    return decimated, stride


def shared_decimation(frame: Frame, stride: int) -> Frame:
    """``decimate_frame(frame, stride)`` with its images copied into contiguous arrays.

    A decimated view's rows and pixels are strided, and the compiled passes over a body's
    crop only vectorize on contiguous rows: the copy (once a frame, shared by every body
    at that stride) costs less than the strided passes of the bodies that read it.
    """
    body_index = frame.body_index
    if body_index is not None:
        body_index = decimated_copy(body_index, stride)
    return _with_images(frame, decimated_copy(frame.depth, stride), body_index,
                        decimate_intrinsics(frame.intrinsics, stride))


def _with_images(frame: Frame, depth: np.ndarray, body_index: Optional[np.ndarray],
                 intrinsics: Intrinsics) -> Frame:
    """``dataclasses.replace(frame, depth=..., body_index=..., intrinsics=...)``, built
    directly (replace looks the fields up on every call, a few microseconds)."""
    return Frame(frame.stamp_ns, depth, frame.depth_unit_m, intrinsics, frame.skeletons,
                 body_index, frame.body_index_ids)


def decimated_copy(image: np.ndarray, stride: int) -> np.ndarray:
    """``np.ascontiguousarray(image[::stride, ::stride])``, the same pixels.

    Unsigned pixels of 1 or 2 bytes at a stride of 2, 4 or 8 are read a group at a time: each
    row taken as integers ``stride`` pixels wide whose low bytes (on a little-endian host)
    are the group's first pixel, cast down to it. That reads whole rows and vectorizes, about
    three times faster than numpy's gather of every ``stride``-th pixel (512x424 at a stride
    of 2: 17 against 41 us for the depth, 12 against 45 us for the body index). Other images
    are gathered as before.
    """
    rows = image[::stride]
    wider = _WIDER_UNSIGNED.get(image.itemsize * stride)
    if (wider is None or image.dtype.kind != 'u' or not image.dtype.isnative
            or sys.byteorder != 'little' or image.ndim != 2 or image.shape[1] % stride
            or rows.strides[1] != image.itemsize):
        return np.ascontiguousarray(image[::stride, ::stride])
    return rows.view(wider).astype(image.dtype)


# Unsigned integers by width in bytes, for ``decimated_copy``.
_WIDER_UNSIGNED = {2: np.uint16, 4: np.uint32, 8: np.uint64}


def warm_up() -> None:
    """Compile the body depth's kernel (or load it from numba's cache)."""
    _median_depth(np.ones((25, 3)), np.ones(25, np.bool_), _SPINE)
