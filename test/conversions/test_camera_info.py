"""conversions.camera_info: CameraInfo to and from the core's Intrinsics."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header

from kinhand_ros import conversions
from kinhand_ros.conversions import ConversionError
from kinhand_ros.core.types import Intrinsics

from .messages import FUZZ, UINT32_MAX, any_float, camera_info


def test_camera_info_to_intrinsics_reads_k():
    intrinsics = conversions.camera_info_to_intrinsics(
        camera_info([366.0, 0, 250.5, 0, 367.0, 204.25, 0, 0, 1]))
    assert (intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy) == (
        366.0, 367.0, 250.5, 204.25)
    assert (intrinsics.width, intrinsics.height) == (512, 424)


@pytest.mark.parametrize('k, width', [([0.0] * 9, 512), ([366, 0, 250, 0, np.nan, 204, 0, 0, 1],
                                                        512), ([366, 0, 250, 0, 366, 204, 0, 0, 1],
                                                               0)])
def test_bad_camera_info_is_refused(k, width):
    with pytest.raises(ConversionError) as error:
        conversions.camera_info_to_intrinsics(camera_info(k, width=width))
    assert error.value.code == 'bad_camera_info'


# Property-based.

@FUZZ
@given(k=st.lists(st.one_of(any_float, st.just(0.0), st.floats(-1e4, 1e4)), min_size=9,
                  max_size=9),
       width=st.integers(0, UINT32_MAX), height=st.integers(0, UINT32_MAX))
def test_camera_info_gives_valid_intrinsics_or_a_bad_camera_info_error(k, width, height):
    msg = CameraInfo(width=width, height=height)
    msg.k = k
    try:
        intrinsics = conversions.camera_info_to_intrinsics(msg)
    except ConversionError as error:
        assert error.code == 'bad_camera_info'
        return
    assert intrinsics.is_valid()
    assert all(np.isfinite(v) for v in (intrinsics.fx, intrinsics.fy, intrinsics.cx,
                                        intrinsics.cy))


def test_camera_info_with_a_zero_k_is_refused():
    msg = conversions.intrinsics_to_camera_info(Intrinsics.kinect_v2(), Header())
    msg.k = [0.0] * 9
    try:
        conversions.camera_info_to_intrinsics(msg)
        raise AssertionError('a zero K was accepted')
    except ConversionError as error:
        assert error.code == 'bad_camera_info' and 'fx=0.0' in str(error)
