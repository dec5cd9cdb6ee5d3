"""Depth and body index images to and from numpy arrays, and their size checks."""

import sys
from typing import Any

import numpy as np
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from kinhand_ros.conversions.common import ConversionError
from kinhand_ros.core.types import Intrinsics

# Largest image side accepted; anything bigger is a corrupt header, not a depth camera.
MAX_IMAGE_SIDE = 16384

DEPTH_ENCODINGS = {'16UC1': (np.uint16, 0.001), 'mono16': (np.uint16, 0.001),
                   '32FC1': (np.float32, 1.0)}
BODY_INDEX_ENCODINGS = {'mono8': (np.uint8, 1.0), '8UC1': (np.uint8, 1.0)}
# Every this many rows and columns, the pixels first looked at for a reading.
_ZERO_TEST_STRIDE = 16
# Every this many bytes of an integer depth image, the bytes first looked at for a reading.
_ZERO_TEST_BYTES = 4093
# Images whose byte order is the machine's: is_bigendian's value.
_NATIVE_BIGENDIAN = int(sys.byteorder == 'big')


def image_to_array(msg: Any, encodings: dict[str, tuple[type, float]]) -> tuple[np.ndarray,
                                                                                float]:
    """Decode an Image honouring ``encoding``, ``step`` and ``is_bigendian``.

    Args:
        msg: a ``sensor_msgs/Image`` (rclpy or rosbags).
        encodings: accepted encodings, each with its dtype and metres (or units) per value.

    Returns:
        A (height, width) array in native byte order, and the unit of its values.

    Raises:
        ConversionError: unknown encoding, zero or absurd size, a step shorter than a row, or
            a data length that disagrees with step x height.
    """
    encoding = str(msg.encoding)
    if encoding not in encodings:
        raise ConversionError('bad_encoding', f'encoding {encoding!r} is not one of '
                              f'{", ".join(encodings)}')
    dtype, unit = encodings[encoding]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if height <= 0 or width <= 0:
        raise ConversionError('zero_size', f'image size is {width}x{height}')
    if height > MAX_IMAGE_SIDE or width > MAX_IMAGE_SIDE:
        raise ConversionError('too_large', f'image size {width}x{height} exceeds '
                              f'{MAX_IMAGE_SIDE} per side')
    item_size = np.dtype(dtype).itemsize
    row_bytes = width * item_size
    if step < row_bytes:
        raise ConversionError('bad_step', f'step {step} is shorter than a row of {width} '
                              f'{encoding} pixels ({row_bytes} bytes)')
    # Checked before any allocation: a huge declared size over small data fails here.
    data = np.frombuffer(msg.data, dtype=np.uint8)
    if data.size != step * height:
        raise ConversionError('size_mismatch', f'data has {data.size} bytes, step x height '
                              f'is {step * height}')
    if step == row_bytes and int(msg.is_bigendian) == _NATIVE_BIGENDIAN:
        # Unpadded rows in the machine's byte order, as cameras send them: one copy of the
        # pixels as they are (the same array as below, with fewer numpy calls per frame).
        return data.view(dtype).reshape(height, width).copy(), unit
    rows = data.reshape(height, step)[:, :row_bytes]
    order = '>' if msg.is_bigendian else '<'
    image = rows.view(np.dtype(dtype).newbyteorder(order)).astype(dtype, copy=True)
    return image, unit


def depth_to_array(msg: Any) -> tuple[np.ndarray, float]:
    """Decode a depth Image (16UC1 / mono16 millimetres, or 32FC1 metres).

    Non-finite and negative 32FC1 values become 0 (no reading).

    Returns:
        The depth image and metres per unit.

    Raises:
        ConversionError: see ``image_to_array``.
    """
    depth, unit, _ = depth_with_problems(msg)
    return depth, unit


def depth_with_problems(msg: Any) -> tuple[np.ndarray, float, list[str]]:
    """``depth_to_array``, plus the repaired problems: ``depth_nonfinite`` (32FC1 NaN, inf
    or negative values, now 0) and ``depth_all_zero`` (no reading at all).

    Raises:
        ConversionError: see ``image_to_array``.
    """
    depth, unit = image_to_array(msg, DEPTH_ENCODINGS)
    problems = []
    if depth.dtype == np.float32:
        invalid = ~np.isfinite(depth) | (depth < 0)
        if invalid.any():
            problems.append('depth_nonfinite')
            depth[invalid] = 0.0
    # A reading among a sparse sample settles it for nearly every image; only when the
    # sample is all zero does the whole image decide: its largest value (a SIMD max, a
    # quarter of ``any``'s time) is 0 only when every pixel is, none being negative or NaN
    # any more. An integer image's sample is every few thousandth byte (any byte not 0 is a
    # pixel not 0), read without a numpy call; a float's (-0.0 has a byte not 0) a grid.
    if depth.dtype == np.float32:
        sampled = depth[::_ZERO_TEST_STRIDE, ::_ZERO_TEST_STRIDE].any()
    else:
        sampled = any(memoryview(depth).cast('B')[::_ZERO_TEST_BYTES])
    if not sampled and not depth.max():
        problems.append('depth_all_zero')
    return depth, unit, problems


def body_index_to_array(msg: Any) -> np.ndarray:
    """Decode a Kinect BodyIndexFrame image (mono8, 255 = no body).

    Raises:
        ConversionError: see ``image_to_array``.
    """
    return image_to_array(msg, BODY_INDEX_ENCODINGS)[0]


def check_image_size(intrinsics: Intrinsics, image: np.ndarray, what: str = 'depth') -> None:
    """Check that an image has the size the intrinsics describe.

    Raises:
        ConversionError: ``camera_info_size_mismatch`` naming both sizes.
    """
    height, width = image.shape[:2]
    if (width, height) != (intrinsics.width, intrinsics.height):
        raise ConversionError('camera_info_size_mismatch', f'{what} image is {width}x{height}, '
                              f'CameraInfo says {intrinsics.width}x{intrinsics.height}')


# numpy out as an input message (simulators, bag writers, tests).

def array_to_image(array: np.ndarray, encoding: str, header: Header) -> Image:
    """Return a little-endian Image of a (height, width) array in ``encoding``."""
    dtype = {**DEPTH_ENCODINGS, **BODY_INDEX_ENCODINGS}[encoding][0]
    data = np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder('<'))
    height, width = data.shape
    msg = Image(header=header, height=height, width=width, encoding=encoding, is_bigendian=0,
                step=width * data.itemsize)
    msg.data = data.tobytes()
    return msg
