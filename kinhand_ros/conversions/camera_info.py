"""CameraInfo to and from the core's ``Intrinsics``."""

from typing import Any

import numpy as np
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header

from kinhand_ros.conversions.common import ConversionError
from kinhand_ros.core.types import Intrinsics


def camera_info_to_intrinsics(msg: Any) -> Intrinsics:
    """Return the intrinsics in a CameraInfo's K.

    Raises:
        ConversionError: ``bad_camera_info`` for a zero, negative or non-finite K or size.
    """
    k = np.asarray(msg.k, dtype=np.float64)
    if k.shape != (9,) or not np.all(np.isfinite(k)):
        raise ConversionError('bad_camera_info', 'K is not 9 finite numbers')
    intrinsics = Intrinsics(fx=float(k[0]), fy=float(k[4]), cx=float(k[2]), cy=float(k[5]),
                            width=int(msg.width), height=int(msg.height))
    if not intrinsics.is_valid():
        raise ConversionError('bad_camera_info', f'K gives fx={intrinsics.fx}, '
                              f'fy={intrinsics.fy} for {intrinsics.width}x{intrinsics.height}')
    return intrinsics


def intrinsics_to_camera_info(intrinsics: Intrinsics, header: Header) -> CameraInfo:
    """Return a CameraInfo (no distortion) describing ``intrinsics``."""
    msg = CameraInfo(header=header, width=intrinsics.width, height=intrinsics.height,
                     distortion_model='plumb_bob', d=[0.0] * 5)
    msg.k = [intrinsics.fx, 0.0, intrinsics.cx, 0.0, intrinsics.fy, intrinsics.cy, 0.0, 0.0,
             1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [intrinsics.fx, 0.0, intrinsics.cx, 0.0, 0.0, intrinsics.fy, intrinsics.cy, 0.0,
             0.0, 0.0, 1.0, 0.0]
    return msg
