"""The one module that converts ROS messages to and from numpy and the core's types.

Inputs are checked before anything is allocated: a message that cannot be decoded raises
``ConversionError``, whose ``code`` is a short, stable reason for the diagnostics counter
and whose text says what was wrong. Outputs are never non-finite: a value the core could
not produce falls back to the (sanitised) input, or is not published.
"""

import dataclasses
import json
import struct
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, PointStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from kinhand_msgs.msg import CorrectionStatus, Skeleton
from kinhand_ros.azure_kinect import MarkerFrame
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, SPINE_JOINTS, Side, TrackingState
from kinhand_ros.core.types import (BodyResult, BodySkeleton, Frame, FrameResult, Intrinsics,
                                    JointEstimate, Method)

# Largest image side accepted; anything bigger is a corrupt header, not a depth camera.
MAX_IMAGE_SIDE = 16384
# Joint coordinates beyond this (metres) are corrupt, not a person in front of a camera.
MAX_JOINT_COORDINATE_M = 100.0

DEPTH_ENCODINGS = {'16UC1': (np.uint16, 0.001), 'mono16': (np.uint16, 0.001),
                   '32FC1': (np.float32, 1.0)}
BODY_INDEX_ENCODINGS = {'mono8': (np.uint8, 1.0), '8UC1': (np.uint8, 1.0)}

NANOSECONDS = 1_000_000_000

COLOURS = {'red': (0.9, 0.1, 0.1), 'green': (0.1, 0.8, 0.2), 'blue': (0.15, 0.35, 0.95),
           'yellow': (0.95, 0.85, 0.1), 'cyan': (0.1, 0.85, 0.9),
           'magenta': (0.85, 0.2, 0.85), 'orange': (1.0, 0.55, 0.0),
           'white': (1.0, 1.0, 1.0), 'gray': (0.55, 0.55, 0.55)}

# Marker ids within a body's namespace: side offset + slot. Stable across frames, so RViz
# replaces markers in place and lifetimes clear the ones no longer sent.
MARKER_SIDE_OFFSET = {Side.LEFT: 0, Side.RIGHT: 10}
RAW_HAND, RAW_WRIST, CORRECTED_HAND, CORRECTED_WRIST, ARM_SEGMENT = range(5)


class ConversionError(ValueError):
    """A message that cannot be converted.

    Attributes:
        code: short machine-readable reason, e.g. ``'bad_encoding'``.
    """

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class MarkerStyle:
    """How markers are drawn."""

    lifetime_s: float = 0.5
    scale_m: float = 0.04
    raw_colour: str = 'red'
    corrected_colour: str = 'green'
    alpha: float = 0.9


# Stamps and headers.

def stamp_to_ns(stamp: Any) -> int:
    """Return a ``builtin_interfaces/Time`` (rclpy or rosbags) as integer nanoseconds."""
    return int(stamp.sec) * NANOSECONDS + int(stamp.nanosec)


def ns_to_stamp(stamp_ns: int) -> Time:
    """Return integer nanoseconds as a ``builtin_interfaces/Time``."""
    return Time(sec=int(stamp_ns // NANOSECONDS), nanosec=int(stamp_ns % NANOSECONDS))


def make_header(stamp_ns: int, frame_id: str) -> Header:
    """Return a Header with the input frame's stamp and frame_id."""
    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame_id)


# Images.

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
    if not depth.any():
        problems.append('depth_all_zero')
    return depth, unit, problems


def body_index_to_array(msg: Any) -> np.ndarray:
    """Decode a Kinect BodyIndexFrame image (mono8, 255 = no body).

    Raises:
        ConversionError: see ``image_to_array``.
    """
    return image_to_array(msg, BODY_INDEX_ENCODINGS)[0]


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


def check_image_size(intrinsics: Intrinsics, image: np.ndarray, what: str = 'depth') -> None:
    """Check that an image has the size the intrinsics describe.

    Raises:
        ConversionError: ``camera_info_size_mismatch`` naming both sizes.
    """
    height, width = image.shape[:2]
    if (width, height) != (intrinsics.width, intrinsics.height):
        raise ConversionError('camera_info_size_mismatch', f'{what} image is {width}x{height}, '
                              f'CameraInfo says {intrinsics.width}x{intrinsics.height}')


# Serialized (CDR) messages in.
#
# The node takes its image and skeleton inputs raw and decodes them here: rclpy's own
# conversion builds a Python object per joint and copies each image twice, which costs more
# than the rest of the decoding. Plain CDR (XCDR1, what rmw_fastrtps writes) is read
# directly; anything else falls back to rclpy's deserializer, so the result is the same.

# Encapsulation identifiers of plain CDR: big and little endian.
_PLAIN_CDR = {0: '>', 1: '<'}
# A Joint: geometry_msgs/Point (3 float64) then uint8, each joint aligned to 8 bytes.
_JOINT_STRIDE = 32


@dataclass(frozen=True)
class CdrStamp:
    """A header stamp read from CDR (``builtin_interfaces/Time`` fields)."""

    sec: int
    nanosec: int


@dataclass(frozen=True)
class CdrHeader:
    """A ``std_msgs/Header`` read from CDR."""

    stamp: CdrStamp
    frame_id: str


@dataclass(frozen=True)
class CdrImage:
    """The fields of a ``sensor_msgs/Image`` read from CDR; ``data`` is a view of the bytes."""

    header: CdrHeader
    height: int
    width: int
    encoding: str
    is_bigendian: int
    step: int
    data: memoryview


@dataclass(frozen=True)
class CdrSkeleton:
    """A ``kinhand_msgs/Skeleton`` read from CDR, its joints as arrays.

    Attributes:
        header: the message header.
        body_id: the tracker's body id.
        positions: (25, 3) float64 joint positions.
        states: (25,) uint8 tracking states.
    """

    header: CdrHeader
    body_id: int
    positions: np.ndarray
    states: np.ndarray


class _CdrReader:
    """Reads plain CDR fields in order; alignment is relative to the body (after 4 bytes)."""

    def __init__(self, raw: bytes) -> None:
        if len(raw) < 4 or raw[0] != 0 or raw[1] not in _PLAIN_CDR:
            raise ValueError('not plain CDR')
        self.raw = raw
        self.order = _PLAIN_CDR[raw[1]]
        self.offset = 4

    def align(self, size: int) -> None:
        self.offset += -(self.offset - 4) % size

    def scalar(self, code: str, size: int) -> Any:
        self.align(size)
        (value,) = struct.unpack_from(self.order + code, self.raw, self.offset)
        self.offset += size
        return value

    def octets(self) -> memoryview:
        count = self.scalar('I', 4)
        end = self.offset + count
        if end > len(self.raw):
            raise ValueError('sequence beyond the message')
        view = memoryview(self.raw)[self.offset:end]
        self.offset = end
        return view

    def string(self) -> str:
        # The length counts the terminating NUL.
        text = bytes(self.octets())
        return text[:-1].decode('utf-8') if text.endswith(b'\0') else text.decode('utf-8')

    def header(self) -> CdrHeader:
        stamp = CdrStamp(self.scalar('i', 4), self.scalar('I', 4))
        return CdrHeader(stamp, self.string())


@dataclass(frozen=True)
class CdrCameraInfo:
    """The fields of a ``sensor_msgs/CameraInfo`` that ``camera_info_to_intrinsics`` reads."""

    header: CdrHeader
    height: int
    width: int
    k: tuple[float, ...]


def cdr_without_stamp(raw: bytes) -> Optional[bytes]:
    """Return a serialized message less its header stamp (the first field), to tell whether
    a message repeats the previous one but for the stamp; None when it is not plain CDR."""
    if len(raw) < 12 or raw[0] != 0 or raw[1] not in _PLAIN_CDR:
        return None
    return raw[:4] + raw[12:]


def _from_cdr(raw: bytes, message_type: Any, decode: Callable[['_CdrReader'], Any]) -> Any:
    """``decode`` a plain-CDR message; any other encapsulation, or bytes the plain reader
    cannot take, go to rclpy's deserializer (which raises on what it cannot read)."""
    try:
        return decode(_CdrReader(raw))
    except (ValueError, TypeError, struct.error):
        return deserialize_message(raw, message_type)


def camera_info_from_cdr(raw: bytes) -> Any:
    """Decode the header, size and K of a serialized ``sensor_msgs/CameraInfo``.

    Returns:
        A ``CdrCameraInfo`` (or, for an encapsulation other than plain CDR, the rclpy
        CameraInfo); either converts with ``camera_info_to_intrinsics``.
    """
    def decode(reader: _CdrReader) -> CdrCameraInfo:
        header = reader.header()
        height, width = reader.scalar('I', 4), reader.scalar('I', 4)
        reader.string()  # distortion_model
        for _ in range(reader.scalar('I', 4)):  # d
            reader.scalar('d', 8)
        k = tuple(reader.scalar('d', 8) for _ in range(9))
        return CdrCameraInfo(header, height, width, k)
    return _from_cdr(raw, CameraInfo, decode)


def image_from_cdr(raw: bytes) -> Any:
    """Decode a serialized ``sensor_msgs/Image`` without copying its pixels.

    Returns:
        A ``CdrImage`` (or, for an encapsulation other than plain CDR, the rclpy Image);
        either converts with ``image_to_array``.
    """
    def decode(reader: _CdrReader) -> CdrImage:
        header = reader.header()
        height, width = reader.scalar('I', 4), reader.scalar('I', 4)
        encoding = reader.string()
        is_bigendian = reader.scalar('B', 1)
        step = reader.scalar('I', 4)
        return CdrImage(header, height, width, encoding, is_bigendian, step, reader.octets())
    return _from_cdr(raw, Image, decode)


def skeleton_from_cdr(raw: bytes) -> Any:
    """Decode a serialized ``kinhand_msgs/Skeleton`` into arrays.

    Returns:
        A ``CdrSkeleton`` (or, for an encapsulation other than plain CDR, the rclpy
        Skeleton); either converts with ``skeleton_to_body``.
    """
    def decode(reader: _CdrReader) -> CdrSkeleton:
        header = reader.header()
        body_id = reader.scalar('Q', 8)
        reader.align(8)
        start = reader.offset
        dtype = np.dtype(reader.order + 'f8')
        positions = np.ndarray((JOINT_COUNT, 3), dtype, buffer=raw, offset=start,
                               strides=(_JOINT_STRIDE, dtype.itemsize))
        states = np.ndarray((JOINT_COUNT,), np.uint8, buffer=raw, offset=start + 3 * 8,
                            strides=(_JOINT_STRIDE,))
        positions, states = positions.astype(np.float64), states.copy()
        # Shared by every frame the synchronizer hands it to: never changed in place.
        positions.flags.writeable = states.flags.writeable = False
        return CdrSkeleton(header, body_id, positions, states)
    return _from_cdr(raw, Skeleton, decode)


# Skeletons in.

def skeleton_to_body(msg: Any) -> tuple[BodySkeleton, list[str]]:
    """Convert a ``kinhand_msgs/Skeleton`` into a ``BodySkeleton``, sanitised.

    A joint with a non-finite or absurd position becomes (0, 0, 0) NOT_TRACKED; a tracked
    joint at or behind the camera (z <= 0) and an unknown tracking state become
    NOT_TRACKED. Each kind of problem found is reported once.

    Returns:
        The body, and the problem codes found (empty for a clean message).

    Raises:
        ConversionError: ``bad_joint_count`` when the message does not hold 25 joints.
    """
    if isinstance(msg, CdrSkeleton):
        positions = msg.positions.copy()
        states = msg.states.astype(np.int64)
    else:
        joints = list(msg.joints)
        if len(joints) != JOINT_COUNT:
            raise ConversionError('bad_joint_count', f'{len(joints)} joints, expected '
                                  f'{JOINT_COUNT}')
        positions = np.array([(j.position.x, j.position.y, j.position.z) for j in joints],
                             dtype=np.float64)
        states = np.array([j.tracking_state for j in joints], dtype=np.int64)
    problems = []
    # NaN compares False and inf True: with the non-finite rows, the absurd ones.
    corrupt = ~np.all(np.isfinite(positions), axis=1)
    corrupt |= np.any(np.abs(positions) > MAX_JOINT_COORDINATE_M, axis=1)
    if corrupt.any():
        problems.append('nonfinite_joint')
        positions[corrupt] = 0.0
        states[corrupt] = TrackingState.NOT_TRACKED
    unknown = (states < TrackingState.NOT_TRACKED) | (states > TrackingState.TRACKED)
    if unknown.any():
        problems.append('bad_tracking_state')
        states[unknown] = TrackingState.NOT_TRACKED
    behind = (states != TrackingState.NOT_TRACKED) & (positions[:, 2] <= 0.0)
    if behind.any():
        problems.append('joint_behind_camera')
        states[behind] = TrackingState.NOT_TRACKED
    if not np.any(states != TrackingState.NOT_TRACKED):
        problems.append('no_tracked_joint')
    return BodySkeleton(int(msg.body_id), positions, states.astype(np.uint8)), problems


# Results out.

def estimate_is_publishable(estimate: Optional[JointEstimate]) -> bool:
    """Return True when an estimate exists, did not fail and is finite."""
    return (estimate is not None and estimate.method != Method.FAILED
            and bool(np.all(np.isfinite(estimate.position))))


def point_message(header: Header, position: np.ndarray) -> PointStamped:
    """Return a PointStamped at ``position`` (metres)."""
    return PointStamped(header=header, point=Point(x=float(position[0]), y=float(position[1]),
                                                   z=float(position[2])))


def finite_positions(result: BodyResult, raw: BodySkeleton) -> np.ndarray:
    """Return the corrected positions, with the raw one wherever a row is not finite."""
    positions = np.asarray(result.positions, dtype=np.float64)
    if positions.shape != (JOINT_COUNT, 3):
        return raw.positions.copy()
    good = np.all(np.isfinite(positions), axis=1)
    return np.where(good[:, None], positions, raw.positions)


def skeleton_message(header: Header, result: BodyResult, raw: BodySkeleton) -> Skeleton:
    """Return the corrected ``kinhand_msgs/Skeleton`` of one body.

    Corrected joints replace the raw ones; every other joint and every tracking state is
    the (sanitised) input's.
    """
    msg = Skeleton(header=header, body_id=int(result.body_id))
    positions = finite_positions(result, raw)
    for index, joint in enumerate(msg.joints):
        joint.position = Point(x=float(positions[index, 0]), y=float(positions[index, 1]),
                               z=float(positions[index, 2]))
        joint.tracking_state = int(raw.states[index])
    return msg


def status_message(header: Header, result: BodyResult) -> CorrectionStatus:
    """Return the ``kinhand_msgs/CorrectionStatus`` (method and reason per joint) of one body."""
    msg = CorrectionStatus(header=header, body_id=int(result.body_id))
    methods = np.asarray(result.methods, dtype=np.uint8)
    if methods.shape == (JOINT_COUNT,):
        msg.methods = methods
    reasons = [''] * JOINT_COUNT
    for side, arm in result.arms.items():
        chain = ARMS[side]
        reasons[chain.wrist] = arm.wrist.reason
        reasons[chain.hand] = arm.hand.reason
    msg.reasons = reasons
    for side, arm in result.arms.items():
        setattr(msg, f'swing_table_size_{side.value}', int(arm.swing_table_size))
        setattr(msg, f'hand_pixels_{side.value}', int(arm.hand_pixel_count))
    return msg


def spine_depth(body: BodySkeleton) -> float:
    """Return the mean depth of a body's tracked spine joints (inf when none)."""
    spine = list(SPINE_JOINTS)
    tracked = body.states[spine] != TrackingState.NOT_TRACKED
    if not tracked.any():
        return float('inf')
    return float(np.mean(body.positions[spine][tracked, 2]))


def select_primary_body(bodies: Sequence[BodySkeleton], policy: str) -> Optional[int]:
    """Return the index of the primary body among ``bodies`` by ``policy``, or None.

    Policies: ``closest`` (smallest spine depth), ``first``, ``largest_id``, ``smallest_id``,
    ``most_tracked`` (most TRACKED joints). Ties go to the earlier body.
    """
    if not bodies:
        return None
    if policy == 'first':
        return 0
    keys = {'closest': lambda body: spine_depth(body),
            'largest_id': lambda body: -body.body_id,
            'smallest_id': lambda body: body.body_id,
            'most_tracked': lambda body: -int(np.sum(body.states == TrackingState.TRACKED))}
    key = keys.get(policy, keys['closest'])
    return min(range(len(bodies)), key=lambda index: (key(bodies[index]), index))


def publishable_points(result: BodyResult) -> dict[str, np.ndarray]:
    """Return the ``hand_<side>`` and ``wrist_<side>`` positions of one body that can be
    published, in publishing order."""
    points = {}
    for side, arm in result.arms.items():
        for joint_name, estimate in (('hand', arm.hand), ('wrist', arm.wrist)):
            if estimate_is_publishable(estimate):
                points[f'{joint_name}_{side.value}'] = estimate.position
    return points


def point_messages(header: Header, result: BodyResult) -> dict[str, PointStamped]:
    """Return the ``hand_<side>`` and ``wrist_<side>`` points of one body that can be published."""
    return {topic: point_message(header, position)
            for topic, position in publishable_points(result).items()}


# Serialized (CDR) messages out. The node publishes its per-frame outputs as bytes built
# here: the same messages rclpy would serialize (the tests compare them field by field),
# without building a Python message object per point and joint first.

# Little-endian plain CDR, no options.
_CDR_LE_HEADER = b'\x00\x01\x00\x00'
# kinhand_msgs/Joint in CDR: the Point's 3 float64, the tracking state, padding to 8.
_JOINT_CDR = np.dtype({'names': ['position', 'tracking_state'], 'formats': [('<f8', (3,)), 'u1'],
                       'offsets': [0, 24], 'itemsize': _JOINT_STRIDE})


def _cdr_padding(length: int, size: int) -> bytes:
    return bytes(-(length - 4) % size)


def cdr_header(header: Header) -> bytes:
    """Return the start of every serialized output of a frame: encapsulation and Header."""
    frame_id = header.frame_id.encode('utf-8') + b'\0'
    return b''.join((_CDR_LE_HEADER, struct.pack('<iII', header.stamp.sec,
                                                  header.stamp.nanosec, len(frame_id)),
                     frame_id))


def point_payload(prefix: bytes, position: np.ndarray) -> bytes:
    """Return a serialized PointStamped at ``position``; ``prefix`` is ``cdr_header``'s."""
    return b''.join((prefix, _cdr_padding(len(prefix), 8),
                     struct.pack('<3d', float(position[0]), float(position[1]),
                                 float(position[2]))))


def skeleton_payload(prefix: bytes, result: BodyResult, raw: BodySkeleton) -> bytes:
    """Return ``skeleton_message``'s message serialized; ``prefix`` is ``cdr_header``'s."""
    joints = np.zeros(JOINT_COUNT, _JOINT_CDR)
    joints['position'] = finite_positions(result, raw)
    joints['tracking_state'] = raw.states
    # The last joint ends at its tracking state: no padding after it.
    body = joints.tobytes()[:_JOINT_STRIDE * (JOINT_COUNT - 1) + 3 * 8 + 1]
    return b''.join((prefix, _cdr_padding(len(prefix), 8),
                     struct.pack('<Q', int(result.body_id)), body))


_STATUS_COUNT_FIELDS = ('swing_table_size_left', 'swing_table_size_right', 'hand_pixels_left',
                        'hand_pixels_right')


def _cdr_string(length: int, text: str) -> bytes:
    """A CDR string (alignment, length with its NUL, the UTF-8 bytes) after ``length`` bytes."""
    encoded = text.encode('utf-8') + b'\0'
    return b''.join((_cdr_padding(length, 4), struct.pack('<I', len(encoded)), encoded))


def status_payload(prefix: bytes, result: BodyResult) -> bytes:
    """Return ``status_message``'s message serialized; ``prefix`` is ``cdr_header``'s."""
    methods = np.asarray(result.methods, dtype=np.uint8)
    if methods.shape != (JOINT_COUNT,):
        methods = np.zeros(JOINT_COUNT, np.uint8)
    reasons = [''] * JOINT_COUNT
    counts = dict.fromkeys(_STATUS_COUNT_FIELDS, 0)
    for side, arm in result.arms.items():
        chain = ARMS[side]
        reasons[chain.wrist] = arm.wrist.reason
        reasons[chain.hand] = arm.hand.reason
        counts[f'swing_table_size_{side.value}'] = int(arm.swing_table_size)
        counts[f'hand_pixels_{side.value}'] = int(arm.hand_pixel_count)
    pieces = [prefix, _cdr_padding(len(prefix), 8), struct.pack('<Q', int(result.body_id)),
              methods.tobytes()]
    length = len(prefix) + len(pieces[1]) + 8 + JOINT_COUNT
    for reason in reasons:
        pieces.append(_cdr_string(length, reason))
        length += len(pieces[-1])
    pieces.append(_cdr_padding(length, 4))
    pieces.append(struct.pack('<4I', *(counts[name] for name in _STATUS_COUNT_FIELDS)))
    return b''.join(pieces)


def _colour(name: str, alpha: float) -> ColorRGBA:
    red, green, blue = COLOURS.get(name, COLOURS['white'])
    return ColorRGBA(r=red, g=green, b=blue, a=float(alpha))


def _duration(seconds: float) -> Duration:
    nanoseconds = int(round(seconds * NANOSECONDS))
    return Duration(sec=nanoseconds // NANOSECONDS, nanosec=nanoseconds % NANOSECONDS)


def _marker(header: Header, namespace: str, marker_id: int, kind: int, style: MarkerStyle,
            colour: str, points: Sequence[np.ndarray]) -> Marker:
    marker = Marker(header=header, ns=namespace, id=marker_id, type=kind, action=Marker.ADD)
    marker.lifetime = _duration(style.lifetime_s)
    marker.color = _colour(colour, style.alpha)
    marker.pose.orientation.w = 1.0
    if kind == Marker.SPHERE:
        marker.pose.position = Point(x=float(points[0][0]), y=float(points[0][1]),
                                     z=float(points[0][2]))
        marker.scale.x = marker.scale.y = marker.scale.z = float(style.scale_m)
    else:
        marker.scale.x = float(style.scale_m) / 4.0
        marker.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
    return marker


def _raw_is_drawable(raw: BodySkeleton, joint: int) -> bool:
    return bool(raw.states[joint] != TrackingState.NOT_TRACKED and raw.positions[joint, 2] > 0)


def marker_array(header: Header, result: FrameResult, raws: dict[int, BodySkeleton],
                 style: MarkerStyle) -> MarkerArray:
    """Return the RViz markers of a frame: raw and corrected hand and wrist, arm segment.

    One namespace per body (``body_<id>``), stable ids per side and slot, and the style's
    lifetime, so markers of a body that left vanish by themselves.
    """
    array = MarkerArray()
    for body in result.bodies:
        raw = raws.get(int(body.body_id))
        if raw is None:
            continue
        namespace = f'body_{int(body.body_id)}'
        for side, arm in body.arms.items():
            chain = ARMS[side]
            offset = MARKER_SIDE_OFFSET[side]
            for slot, joint in ((RAW_HAND, chain.hand), (RAW_WRIST, chain.wrist)):
                if _raw_is_drawable(raw, joint):
                    array.markers.append(_marker(header, namespace, offset + slot,
                                                 Marker.SPHERE, style, style.raw_colour,
                                                 [raw.positions[joint]]))
            segment = [raw.positions[chain.elbow]] if _raw_is_drawable(raw, chain.elbow) else []
            for slot, estimate in ((CORRECTED_WRIST, arm.wrist), (CORRECTED_HAND, arm.hand)):
                if estimate_is_publishable(estimate):
                    array.markers.append(_marker(header, namespace, offset + slot,
                                                 Marker.SPHERE, style, style.corrected_colour,
                                                 [estimate.position]))
                    segment.append(estimate.position)
            if len(segment) >= 2:
                array.markers.append(_marker(header, namespace, offset + ARM_SEGMENT,
                                             Marker.LINE_STRIP, style, style.corrected_colour,
                                             segment))
    return array


# A whole frame in.

@dataclass(frozen=True)
class FrameInput:
    """A frame decoded from its messages, ready for the core.

    Attributes:
        frame: the core's input.
        raws: the sanitised input skeleton per body_id (for markers and fallbacks).
        frame_id: the input frame_id (the depth image's, else the skeletons').
        problems: codes of problems that were repaired or tolerated (one per kind and body).
    """

    frame: Frame
    raws: dict[int, BodySkeleton]
    frame_id: str
    problems: tuple[str, ...]


def frame_from_messages(stamp_ns: int, depth_msg: Any, skeleton_msgs: Sequence[Any],
                        body_index_msg: Optional[Any], intrinsics: Intrinsics,
                        check_frame_id: bool = True) -> FrameInput:
    """Decode one synchronised frame's messages into the core's ``Frame``.

    A bad body index image is left out (reported in ``problems``); the core then finds the
    body from the depth band around the skeleton.

    Args:
        stamp_ns: the frame's stamp.
        depth_msg: the depth Image.
        skeleton_msgs: the frame's Skeleton messages, one per body.
        body_index_msg: the body index Image, or None.
        intrinsics: the depth image's intrinsics (from CameraInfo or the defaults).
        check_frame_id: refuse skeletons whose frame_id differs from the depth's.

    Returns:
        The frame and what was found on the way.

    Raises:
        ConversionError: the depth image cannot be decoded, its size disagrees with the
            intrinsics, a frame_id disagrees, or no skeleton is usable.
    """
    depth, unit, problems = depth_with_problems(depth_msg)
    check_image_size(intrinsics, depth)
    depth_frame_id = str(depth_msg.header.frame_id)
    bodies = []
    for msg in skeleton_msgs:
        skeleton_frame_id = str(msg.header.frame_id)
        if (check_frame_id and depth_frame_id and skeleton_frame_id
                and skeleton_frame_id != depth_frame_id):
            raise ConversionError('frame_id_mismatch', f'skeleton frame_id '
                                  f'{skeleton_frame_id!r} is not the depth image\'s '
                                  f'{depth_frame_id!r}')
        body, body_problems = skeleton_to_body(msg)
        bodies.append(body)
        problems.extend(body_problems)
    if not bodies:
        raise ConversionError('no_skeleton', 'the frame has no skeleton')
    body_index = None
    if body_index_msg is not None:
        try:
            body_index = body_index_to_array(body_index_msg)
            check_image_size(intrinsics, body_index, 'body index')
        except ConversionError as error:
            problems.append(f'body_index_{error.code}')
            body_index = None
    frame_id = depth_frame_id or str(skeleton_msgs[0].header.frame_id)
    frame = Frame(stamp_ns=stamp_ns, depth=depth, depth_unit_m=unit, intrinsics=intrinsics,
                  skeletons=tuple(bodies), body_index=body_index)
    return FrameInput(frame, {body.body_id: body for body in bodies}, frame_id,
                      tuple(problems))


# numpy and core types out as input messages (simulators, bag writers, tests).

def array_to_image(array: np.ndarray, encoding: str, header: Header) -> Image:
    """Return a little-endian Image of a (height, width) array in ``encoding``."""
    dtype = {**DEPTH_ENCODINGS, **BODY_INDEX_ENCODINGS}[encoding][0]
    data = np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder('<'))
    height, width = data.shape
    msg = Image(header=header, height=height, width=width, encoding=encoding, is_bigendian=0,
                step=width * data.itemsize)
    msg.data = data.tobytes()
    return msg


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


def body_to_skeleton_message(body: BodySkeleton, header: Header) -> Skeleton:
    """Return the ``kinhand_msgs/Skeleton`` of a ``BodySkeleton``."""
    msg = Skeleton(header=header, body_id=int(body.body_id))
    for index, joint in enumerate(msg.joints):
        joint.position = Point(x=float(body.positions[index, 0]),
                               y=float(body.positions[index, 1]),
                               z=float(body.positions[index, 2]))
        joint.tracking_state = int(body.states[index])
    return msg


# Settings <-> ROS parameters.

_INT64_MIN, _INT64_MAX = -2**63, 2**63 - 1


def parameter_descriptor(item: dataclasses.Field, read_only: bool = False) -> ParameterDescriptor:
    """Return the ParameterDescriptor of a field declared with ``setting()``.

    The description and range come from the field's metadata; strings list their choices
    in ``additional_constraints``.
    """
    meta = item.metadata
    descriptor = ParameterDescriptor(name=item.name, description=meta.get('description', ''),
                                     read_only=read_only)
    low, high = meta.get('low'), meta.get('high')
    constraints = []
    if isinstance(item.default, bool):
        pass
    elif isinstance(item.default, int):
        descriptor.integer_range = [IntegerRange(
            from_value=int(low) if low is not None else _INT64_MIN,
            to_value=int(high) if high is not None else _INT64_MAX, step=0)]
        if meta.get('odd'):
            constraints.append('odd')
    elif isinstance(item.default, float):
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(low) if low is not None else float('-inf'),
            to_value=float(high) if high is not None else float('inf'), step=0.0)]
    if meta.get('choices'):
        constraints.append('one of: ' + ', '.join(meta['choices']))
    descriptor.additional_constraints = '; '.join(constraints)
    return descriptor


# Swing-table state files.

STATE_FORMAT = 'kinhand_ros.swing_tables'


def state_to_json(state: dict) -> str:
    """Return the corrector's saved state wrapped and tagged as JSON text."""
    return json.dumps({'format': STATE_FORMAT, 'state': state}, indent=1)


def state_from_json(text: str, expected_version: Any) -> dict:
    """Return the corrector state in JSON text written by ``state_to_json``.

    Raises:
        ConversionError: ``bad_state_file`` for text that is not JSON, not ours, or of
            another state version.
    """
    try:
        document = json.loads(text)
    except ValueError as error:
        raise ConversionError('bad_state_file', f'not JSON ({error})') from None
    if not isinstance(document, dict) or document.get('format') != STATE_FORMAT:
        raise ConversionError('bad_state_file', f'not a {STATE_FORMAT} file')
    state = document.get('state')
    if not isinstance(state, dict) or state.get('version') != expected_version:
        version = state.get('version') if isinstance(state, dict) else None
        raise ConversionError('bad_state_file', f'state version {version!r}, expected '
                              f'{expected_version!r}')
    return state


# Azure Kinect body tracking markers in (duck-typed: rclpy or rosbags MarkerArray).

def marker_frame_from_msg(msg: Any) -> MarkerFrame:
    """Read a ``visualization_msgs/MarkerArray`` (rclpy or rosbags object) into arrays.

    Args:
        msg: an object with ``markers``, each with ``id``, ``action``, ``type``,
            ``header.stamp.sec/nanosec``, ``header.frame_id``, ``pose.position`` and
            ``color``.

    Returns:
        The markers as a :class:`MarkerFrame`.
    """
    markers = list(msg.markers)
    if not markers:
        return MarkerFrame.empty()
    return MarkerFrame(
        ids=np.array([m.id for m in markers], np.int64),
        positions=np.array([(m.pose.position.x, m.pose.position.y, m.pose.position.z)
                            for m in markers], np.float64),
        colours=np.array([(m.color.r, m.color.g, m.color.b, m.color.a) for m in markers],
                         np.float64),
        stamps_ns=np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                            for m in markers], np.int64),
        frame_ids=tuple(m.header.frame_id for m in markers),
        actions=np.array([m.action for m in markers], np.int64),
        types=np.array([m.type for m in markers], np.int64))
