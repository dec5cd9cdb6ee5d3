"""Property-based fuzzing of the messages -> numpy boundary (``kinhand_ros.conversions``).

Every bad input of issue 7 that enters as a message is generated here: wrong encodings,
32FC1 NaN/inf, step and size that disagree with the data, zero and huge declared sizes,
all-zero depth, non-finite/negative joints, every joint NOT_TRACKED, CameraInfo with a zero
K, frame_ids that disagree, depth without a skeleton. The properties: nothing but the
documented ``ConversionError`` escapes, nothing non-finite comes out, a huge declared size
never allocates more than the data holds, and a good message converts the same after any
number of bad ones.
"""

import tracemalloc

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from kinhand_msgs.msg import Skeleton
from kinhand_ros import conversions
from kinhand_ros.conversions import ConversionError
from kinhand_ros.core.joints import JOINT_COUNT, TrackingState
from kinhand_ros.core.types import Intrinsics

FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
IMAGE_CODES = {'bad_encoding', 'zero_size', 'too_large', 'bad_step', 'size_mismatch'}
ENCODINGS = ('16UC1', '32FC1', 'mono16', 'mono8', '8UC1', 'rgb8', 'bgr8', '16SC1', '32FC3',
             '64FC1', '', '16uc1', 'UTF-8 \u00e9')
UINT32_MAX = 2 ** 32 - 1
FRAME_ID = 'kinect2_ir_optical_frame'

any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
# Sizes a corrupt header may declare: zero, small, plausible, absurd.
declared_side = st.one_of(st.just(0), st.integers(1, 8), st.integers(400, 600),
                          st.integers(16_000, UINT32_MAX))


@st.composite
def raw_images(draw) -> Image:
    """An Image whose header fields and data are drawn independently (mostly inconsistent)."""
    msg = Image(height=draw(declared_side), width=draw(declared_side),
                encoding=draw(st.sampled_from(ENCODINGS)),
                is_bigendian=draw(st.integers(0, 255)),
                step=draw(st.one_of(st.just(0), st.integers(0, 64),
                                    st.integers(0, UINT32_MAX))))
    msg.data = draw(st.binary(max_size=512))
    return msg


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


@st.composite
def skeletons(draw, body_id=None, frame_id=FRAME_ID) -> Skeleton:
    """A Skeleton whose joints mix sane positions with NaN, inf, negative and huge ones."""
    coordinate = st.one_of(st.floats(-3.0, 6.0), any_float, st.just(0.0),
                           st.floats(-1e300, 1e300))
    msg = Skeleton(header=Header(frame_id=frame_id),
                   body_id=body_id if body_id is not None else draw(st.integers(0, 2**64 - 1)))
    states = draw(st.one_of(
        st.just([TrackingState.NOT_TRACKED] * JOINT_COUNT),
        st.lists(st.integers(0, 255), min_size=JOINT_COUNT, max_size=JOINT_COUNT)))
    for joint, state in zip(msg.joints, states):
        joint.position.x = draw(coordinate)
        joint.position.y = draw(coordinate)
        joint.position.z = draw(coordinate)
        joint.tracking_state = int(state)
    return msg


def good_skeleton(body_id: int = 7) -> Skeleton:
    msg = Skeleton(header=Header(frame_id=FRAME_ID), body_id=body_id)
    for index, joint in enumerate(msg.joints):
        joint.position.x = -0.3 + 0.025 * index
        joint.position.y = -0.6 + 0.05 * index
        joint.position.z = 2.0 + 0.01 * index
        joint.tracking_state = TrackingState.TRACKED
    return msg


def good_depth() -> tuple[Image, np.ndarray]:
    array = (np.arange(12, dtype=np.uint16).reshape(3, 4) * 101 + 900)
    return conversions.array_to_image(array, '16UC1', Header(frame_id=FRAME_ID)), array


# Images.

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


# CameraInfo.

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


# Skeletons.

@FUZZ
@given(skeletons())
def test_a_skeleton_is_sanitised_to_finite_positions_and_known_states(msg):
    body, problems = conversions.skeleton_to_body(msg)
    assert body.positions.shape == (JOINT_COUNT, 3) and body.states.shape == (JOINT_COUNT,)
    assert np.all(np.isfinite(body.positions))
    assert set(np.unique(body.states)) <= {0, 1, 2}
    seen = body.states != TrackingState.NOT_TRACKED
    assert np.all(body.positions[seen, 2] > 0)
    assert np.all(np.abs(body.positions) <= conversions.MAX_JOINT_COORDINATE_M)
    assert len(problems) == len(set(problems))
    if not seen.any():
        assert 'no_tracked_joint' in problems


def test_every_joint_not_tracked_is_reported():
    msg = good_skeleton()
    for joint in msg.joints:
        joint.tracking_state = TrackingState.NOT_TRACKED
    _, problems = conversions.skeleton_to_body(msg)
    assert problems == ['no_tracked_joint']


# Whole frames.

@FUZZ
@given(st.lists(skeletons(), max_size=3), st.sampled_from((FRAME_ID, '', 'camera_link')),
       st.booleans())
def test_a_frame_is_decoded_finite_or_refused_with_a_known_code(bodies, depth_frame_id, check):
    depth_msg, _ = good_depth()
    depth_msg.header.frame_id = depth_frame_id
    intrinsics = Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3)
    try:
        decoded = conversions.frame_from_messages(5, depth_msg, bodies, None, intrinsics,
                                                  check)
    except ConversionError as error:
        assert error.code in {'no_skeleton', 'frame_id_mismatch'}
        if error.code == 'no_skeleton':
            assert not bodies
        else:
            assert check and depth_frame_id
        return
    assert len(decoded.frame.skeletons) == len(bodies) >= 1
    for body in decoded.frame.skeletons:
        assert np.all(np.isfinite(body.positions))
    assert decoded.frame_id == (depth_frame_id or FRAME_ID)


def test_depth_without_a_skeleton_is_refused():
    depth_msg, _ = good_depth()
    try:
        conversions.frame_from_messages(5, depth_msg, [], None, Intrinsics(300.0, 300.0, 2.0,
                                                                           1.5, 4, 3))
        raise AssertionError('a frame without skeleton was accepted')
    except ConversionError as error:
        assert error.code == 'no_skeleton'


def test_a_frame_id_disagreeing_between_skeleton_and_depth_names_both():
    depth_msg, _ = good_depth()
    skeleton = good_skeleton()
    skeleton.header.frame_id = 'camera_link'
    try:
        conversions.frame_from_messages(5, depth_msg, [skeleton], None,
                                        Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3))
        raise AssertionError('disagreeing frame_ids were accepted')
    except ConversionError as error:
        assert error.code == 'frame_id_mismatch'
        assert 'camera_link' in str(error) and FRAME_ID in str(error)


@FUZZ
@given(raw_images(), st.lists(skeletons(), max_size=2))
def test_a_bad_body_index_is_left_out_and_the_frame_still_decodes(index_msg, bodies):
    good, _ = good_depth()
    intrinsics = Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3)
    try:
        decoded = conversions.frame_from_messages(5, good, bodies or [good_skeleton()],
                                                  index_msg, intrinsics, False)
    except ConversionError as error:
        raise AssertionError(f'a bad body index refused the whole frame: {error}')
    if decoded.frame.body_index is None:
        assert any(p.startswith('body_index_') for p in decoded.problems)
    else:
        assert decoded.frame.body_index.shape == (3, 4)


@FUZZ
@given(st.lists(st.one_of(raw_images(), st.builds(lambda: good_depth()[0])), max_size=6),
       st.lists(skeletons(), max_size=4))
def test_a_good_frame_converts_the_same_after_any_bad_messages(images, bodies):
    intrinsics = Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3)
    depth_msg, array = good_depth()
    before = conversions.frame_from_messages(9, depth_msg, [good_skeleton()], None, intrinsics)
    for msg in images:
        try:
            conversions.frame_from_messages(8, msg, bodies, msg, intrinsics)
        except ConversionError:
            pass
    after = conversions.frame_from_messages(9, depth_msg, [good_skeleton()], None, intrinsics)
    np.testing.assert_array_equal(after.frame.depth, array)
    np.testing.assert_array_equal(after.frame.depth, before.frame.depth)
    np.testing.assert_array_equal(after.frame.skeletons[0].positions,
                                  before.frame.skeletons[0].positions)
    assert after.problems == before.problems == ()
