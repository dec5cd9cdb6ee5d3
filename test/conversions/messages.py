"""Messages and hypothesis strategies the conversions tests share."""

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from kinhand_msgs.msg import Skeleton
from kinhand_ros import conversions
from kinhand_ros.core.joints import JOINT_COUNT, Joint, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodyResult, BodySkeleton, JointEstimate, Method

FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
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


# Example messages.

def image(array: np.ndarray, encoding: str, big_endian: bool = False, pad: int = 0) -> Image:
    """Build an Image from an array, optionally big-endian and with row padding."""
    height, width = array.shape
    dtype = array.dtype.newbyteorder('>' if big_endian else '<')
    rows = array.astype(dtype).view(np.uint8).reshape(height, -1)
    rows = np.hstack([rows, np.full((height, pad), 0xAB, np.uint8)])
    msg = Image(height=height, width=width, encoding=encoding, is_bigendian=int(big_endian),
                step=rows.shape[1])
    msg.data = rows.tobytes()
    return msg


def depth_mm(height=6, width=5):
    return (np.arange(height * width, dtype=np.uint16).reshape(height, width) * 37 + 500)


def camera_info(k, width=512, height=424):
    return CameraInfo(width=width, height=height, k=[float(v) for v in k])


def skeleton_msg(body_id=3) -> Skeleton:
    msg = Skeleton(body_id=body_id)
    for index, joint in enumerate(msg.joints):
        joint.position.x = 0.01 * index - 0.1
        joint.position.y = -0.02 * index
        joint.position.z = 1.5 + 0.001 * index
        joint.tracking_state = TrackingState.TRACKED
    return msg


def body_result(raw: BodySkeleton, hand_left=(0.3, 0.1, 1.2), wrist_method=Method.KINEMATICS,
                hand_method=Method.DEPTH_CENTROID) -> BodyResult:
    positions = raw.positions.copy()
    methods = np.zeros(JOINT_COUNT, np.uint8)
    positions[Joint.HAND_LEFT] = hand_left
    positions[Joint.WRIST_LEFT] = (0.25, 0.05, 1.25)
    methods[Joint.HAND_LEFT], methods[Joint.WRIST_LEFT] = hand_method, wrist_method
    arms = {Side.LEFT: ArmResult(
        Side.LEFT, JointEstimate(positions[Joint.WRIST_LEFT], wrist_method, 'wrist_note'),
        JointEstimate(positions[Joint.HAND_LEFT], hand_method, ''), swing_table_size=12,
        hand_pixel_count=340)}
    return BodyResult(raw.body_id, positions, raw.states.copy(), methods, arms)
