"""The CDR fast path: the node's inputs read and its outputs written serialized, without
rclpy message objects."""

import math
import struct
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from kinhand_msgs.msg import Skeleton
from kinhand_ros.conversions.common import NANOSECONDS
from kinhand_ros.conversions.outputs import finite_positions
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side
from kinhand_ros.core.types import BodyResult, BodySkeleton, Method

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
    return _cdr_prefix(header.stamp.sec, header.stamp.nanosec, header.frame_id)


def cdr_header_of(stamp_ns: int, frame_id: str) -> bytes:
    """``cdr_header(make_header(stamp_ns, frame_id))`` without building the Header message
    (the node's points go out first; their Header object would only delay them)."""
    sec, nanosec = divmod(int(stamp_ns), NANOSECONDS)
    return _cdr_prefix(sec, nanosec, frame_id)


def _cdr_prefix(sec: int, nanosec: int, frame_id: str) -> bytes:
    encoded = frame_id.encode('utf-8') + b'\0'
    return b''.join((_CDR_LE_HEADER, struct.pack('<iII', sec, nanosec, len(encoded)), encoded))


_POINT = struct.Struct('<3d')
# (side, joint name) -> the topic of the point, as ``publishable_points`` names it.
_POINT_TOPICS = {(side, name): f'{name}_{side.value}' for side in Side
                 for name in ('hand', 'wrist')}


def point_payload(prefix: bytes, position: np.ndarray) -> bytes:
    """Return a serialized PointStamped at ``position``; ``prefix`` is ``cdr_header``'s."""
    # tolist: Python floats equal to float(position[i]), without three numpy scalars.
    x, y, z = position.tolist()[:3] if isinstance(position, np.ndarray) else position[:3]
    return b''.join((prefix, _cdr_padding(len(prefix), 8), _POINT.pack(x, y, z)))


def point_payloads_of(prefix: bytes, result: BodyResult) -> list[tuple[str, bytes]]:
    """``point_payload`` of each of ``publishable_points(result)``, as (topic, CDR bytes) in
    its order, in one pass: each estimate's position is read once, in Python floats (at
    30 Hz every numpy call starts on cold caches, and these come before the points).
    """
    start = prefix + _cdr_padding(len(prefix), 8)
    payloads = []
    for side, arm in result.arms.items():
        for name, estimate in (('hand', arm.hand), ('wrist', arm.wrist)):
            if estimate is None or estimate.method == Method.FAILED:
                continue
            position = estimate.position
            values = position.tolist() if isinstance(position, np.ndarray) else list(position)
            # As np.isfinite(position).all(): every value finite.
            if all(map(math.isfinite, values)):
                payloads.append((_POINT_TOPICS[side, name], start + _POINT.pack(*values[:3])))
    return payloads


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
