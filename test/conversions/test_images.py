"""conversions.images: depth and body index images to arrays and back, size checks."""

import tracemalloc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from kinhand_ros import conversions
from kinhand_ros.bag_types import typestore
from kinhand_ros.conversions import ConversionError

from .messages import (FRAME_ID, FUZZ, UINT32_MAX, camera_info, depth_mm, good_depth, image,
                       raw_images)

IMAGE_CODES = {'bad_encoding', 'zero_size', 'too_large', 'bad_step', 'size_mismatch'}


@pytest.mark.parametrize('big_endian', [False, True])
@pytest.mark.parametrize('pad', [0, 6])
def test_16uc1_honours_step_and_byte_order(big_endian, pad):
    expected = depth_mm()
    depth, unit = conversions.depth_to_array(image(expected, '16UC1', big_endian, pad))
    assert unit == 0.001 and depth.dtype == np.uint16 and depth.dtype.isnative
    np.testing.assert_array_equal(depth, expected)


@pytest.mark.parametrize('big_endian', [False, True])
def test_32fc1_non_finite_and_negative_become_no_reading(big_endian):
    expected = depth_mm().astype(np.float32) / 1000.0
    given = expected.copy()
    given[0, 0], given[1, 1], given[2, 2], given[3, 3] = np.nan, np.inf, -np.inf, -1.0
    depth, unit = conversions.depth_to_array(image(given, '32FC1', big_endian, pad=4))
    assert unit == 1.0 and depth.dtype == np.float32
    assert np.all(np.isfinite(depth))
    expected[0, 0] = expected[1, 1] = expected[2, 2] = expected[3, 3] = 0.0
    np.testing.assert_array_equal(depth, expected)


def test_rosbags_decoded_images_convert_like_rclpy_ones():
    store = typestore()
    msg = image(depth_mm(), '16UC1', pad=2)
    decoded = store.deserialize_cdr(bytes(serialize_message(msg)), 'sensor_msgs/msg/Image')
    assert isinstance(decoded.data, np.ndarray)
    np.testing.assert_array_equal(conversions.depth_to_array(decoded)[0], depth_mm())


def test_body_index_mono8():
    index = np.full((4, 3), 255, np.uint8)
    index[1:3, 1] = 2
    np.testing.assert_array_equal(conversions.body_index_to_array(image(index, 'mono8', pad=1)),
                                  index)


@pytest.mark.parametrize('mutate, code', [
    (lambda m: setattr(m, 'encoding', 'rgb8'), 'bad_encoding'),
    (lambda m: setattr(m, 'encoding', '8UC1'), 'bad_encoding'),
    (lambda m: setattr(m, 'width', 0), 'zero_size'),
    (lambda m: setattr(m, 'height', 0), 'zero_size'),
    (lambda m: setattr(m, 'step', 4), 'bad_step'),
    (lambda m: setattr(m, 'step', m.step + 2), 'size_mismatch'),
    (lambda m: setattr(m, 'data', bytes(7)), 'size_mismatch'),
    (lambda m: (setattr(m, 'height', 16000), setattr(m, 'width', 16000),
                setattr(m, 'step', 32000)), 'size_mismatch'),
    (lambda m: (setattr(m, 'height', 2**31), setattr(m, 'step', 10)), 'too_large'),
])
def test_malformed_images_are_refused_with_a_reason_code(mutate, code):
    msg = image(depth_mm(), '16UC1')
    mutate(msg)
    with pytest.raises(ConversionError) as error:
        conversions.depth_to_array(msg)
    assert error.value.code == code
    assert str(error.value)


def test_check_image_size_reports_both_sizes():
    intrinsics = conversions.camera_info_to_intrinsics(
        camera_info([366.0, 0, 250.5, 0, 367.0, 204.25, 0, 0, 1]))
    conversions.check_image_size(intrinsics, np.zeros((424, 512)))
    with pytest.raises(ConversionError, match='640x576.*512x424') as error:
        conversions.check_image_size(intrinsics, np.zeros((576, 640)))
    assert error.value.code == 'camera_info_size_mismatch'


def test_repaired_depth_problems_are_reported():
    metres = depth_mm().astype(np.float32) / 1000.0
    metres[0, 0] = np.nan
    assert conversions.depth_with_problems(image(metres, '32FC1'))[2] == ['depth_nonfinite']
    zeros = np.zeros((6, 5), np.uint16)
    assert conversions.depth_with_problems(image(zeros, '16UC1'))[2] == ['depth_all_zero']
    assert conversions.depth_with_problems(image(depth_mm(), '16UC1'))[2] == []


@pytest.mark.parametrize('encoding, dtype', [('16UC1', np.uint16), ('32FC1', np.float32)])
def test_one_reading_off_the_first_looked_at_pixels_is_not_all_zero(encoding, dtype):
    for row, column in ((1, 1), (423, 511), (16, 17), (17, 16)):
        depth = np.zeros((424, 512), dtype)
        depth[row, column] = 1
        assert conversions.depth_with_problems(image(depth, encoding))[2] == []
    assert conversions.depth_with_problems(image(np.zeros((424, 512), dtype),
                                                 encoding))[2] == ['depth_all_zero']


def test_an_unpadded_native_image_decodes_to_a_writable_copy_of_its_own():
    # Cameras' usual layout takes the shortest path: its array must be what the core gets
    # from any other (aligned, C order, writable, not a view of the message's bytes).
    expected = depth_mm()
    msg = image(expected, '16UC1')
    depth, _ = conversions.depth_to_array(msg)
    assert depth.flags.writeable and depth.flags.c_contiguous and depth.flags.aligned
    assert not np.shares_memory(depth, np.frombuffer(msg.data, np.uint8))
    np.testing.assert_array_equal(depth, expected)


def test_negative_zero_32fc1_depth_is_all_zero():
    # -0.0 has a byte that is not 0: a float image is not sampled by its bytes.
    depth = np.full((424, 512), -0.0, np.float32)
    assert conversions.depth_with_problems(image(depth, '32FC1'))[2] == ['depth_all_zero']


# Property-based: any header, any data.

@st.composite
def consistent_images(draw, encodings=('16UC1', 'mono16', '32FC1')) -> tuple[Image, np.ndarray]:
    """A well-formed depth Image (any byte order, any row padding) and the array it holds."""
    encoding = draw(st.sampled_from(encodings))
    height, width = draw(st.integers(1, 7)), draw(st.integers(1, 7))
    if encoding == '32FC1':
        values = draw(st.lists(st.floats(width=32, allow_nan=True, allow_infinity=True),
                               min_size=height * width, max_size=height * width))
        array = np.array(values, dtype=np.float32).reshape(height, width)
    else:
        values = draw(st.lists(st.integers(0, 65535), min_size=height * width,
                               max_size=height * width))
        array = np.array(values, dtype=np.uint16).reshape(height, width)
    big_endian = draw(st.booleans())
    pad = draw(st.integers(0, 5))
    rows = array.astype(array.dtype.newbyteorder('>' if big_endian else '<')).view(
        np.uint8).reshape(height, -1)
    rows = np.hstack([rows, np.full((height, pad), 0xEE, np.uint8)])
    msg = Image(header=Header(frame_id=FRAME_ID), height=height, width=width,
                encoding=encoding, is_bigendian=int(big_endian), step=rows.shape[1])
    msg.data = rows.tobytes()
    return msg, array


def expected_depth(array: np.ndarray) -> np.ndarray:
    if array.dtype == np.float32:
        array = array.copy()
        array[~np.isfinite(array) | (array < 0)] = 0.0
    return array


@FUZZ
@given(raw_images())
def test_a_corrupt_image_is_refused_or_decoded_to_finite_native_values(msg):
    try:
        depth, unit = conversions.depth_to_array(msg)
    except ConversionError as error:
        assert error.code in IMAGE_CODES and str(error)
        return
    assert depth.shape == (msg.height, msg.width)
    assert depth.dtype.isnative and np.all(np.isfinite(depth)) and unit > 0
    assert len(msg.data) == msg.step * msg.height


@FUZZ
@given(raw_images())
def test_a_body_index_image_is_refused_or_decoded(msg):
    try:
        index = conversions.body_index_to_array(msg)
    except ConversionError as error:
        assert error.code in IMAGE_CODES
        return
    assert index.dtype == np.uint8 and index.shape == (msg.height, msg.width)


@FUZZ
@given(height=st.integers(16_385, UINT32_MAX), width=st.integers(1, UINT32_MAX),
       encoding=st.sampled_from(('16UC1', '32FC1')), data=st.binary(max_size=64),
       swap=st.booleans())
def test_a_huge_declared_size_over_small_data_allocates_nothing_big(height, width, encoding,
                                                                     data, swap):
    if swap:
        height, width = width, height
    msg = Image(height=height, width=width, encoding=encoding, step=width * 4)
    msg.data = data
    tracemalloc.start()
    try:
        conversions.depth_to_array(msg)
        raise AssertionError('a huge declared size was accepted')
    except ConversionError as error:
        assert error.code in {'too_large', 'size_mismatch', 'bad_step'}
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert peak < 1_000_000, f'{peak} bytes allocated for {len(data)} bytes of data'


@FUZZ
@given(consistent_images())
def test_a_well_formed_depth_image_decodes_exactly_in_any_byte_order_and_padding(case):
    msg, array = case
    depth, unit = conversions.depth_to_array(msg)
    assert depth.dtype.isnative and np.all(np.isfinite(depth))
    assert unit == (1.0 if msg.encoding == '32FC1' else 0.001)
    np.testing.assert_array_equal(depth, expected_depth(array))


@FUZZ
@given(consistent_images(), st.integers(-3, 3).filter(lambda n: n != 0))
def test_data_one_row_short_or_long_is_a_size_mismatch(case, rows):
    msg, _ = case
    data = bytes(msg.data)
    msg.data = data[:max(0, len(data) + rows * msg.step)] if rows < 0 else (
        data + bytes(rows * msg.step))
    try:
        conversions.depth_to_array(msg)
        raise AssertionError('a data length that disagrees with step x height was accepted')
    except ConversionError as error:
        assert error.code == 'size_mismatch'


@FUZZ
@given(consistent_images(), st.integers(1, 8))
def test_a_step_shorter_than_a_row_is_refused(case, short_by):
    msg, _ = case
    row_bytes = msg.width * (4 if msg.encoding == '32FC1' else 2)
    msg.step = max(0, row_bytes - short_by)
    try:
        conversions.depth_to_array(msg)
        raise AssertionError('a short step was accepted')
    except ConversionError as error:
        assert error.code in {'bad_step', 'size_mismatch'}


@FUZZ
@given(st.sampled_from(('rgb8', 'bgr8', '8UC1', 'mono8', '32FC3', '16SC1', '')))
def test_a_wrong_depth_encoding_is_named_in_the_error(encoding):
    msg, _ = good_depth()
    msg.encoding = encoding
    try:
        conversions.depth_to_array(msg)
        raise AssertionError(f'depth encoding {encoding!r} was accepted')
    except ConversionError as error:
        assert error.code == 'bad_encoding' and repr(encoding) in str(error)


def test_all_zero_depth_decodes_to_no_reading():
    header = Header(frame_id=FRAME_ID)
    for encoding, dtype in (('16UC1', np.uint16), ('32FC1', np.float32)):
        zeros = np.zeros((424, 512), dtype)
        depth, _ = conversions.depth_to_array(conversions.array_to_image(zeros, encoding,
                                                                         header))
        assert depth.shape == (424, 512) and not depth.any()
