"""Benchmark frames as serialized input messages, re-stamped without re-serializing.

Each frame is serialized once (CDR, as a driver would publish it); a run of thousands of
frames patches only the header stamp, so the publishing side costs a copy per message and
the figures measure the node, not the benchmark's own serialization.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Sequence

from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer

from kinhand_ros import conversions
from kinhand_ros.bag_types import typestore
from kinhand_ros.bench.frames import FRAME_PERIOD_NS
from kinhand_ros.core.types import Frame

FRAME_ID = 'depth_camera_optical_frame'
# CDR: a 4-byte encapsulation header, then the Header's stamp (int32 sec, uint32 nanosec),
# the first field of every input message.
_STAMP = slice(4, 12)
NANOSECONDS = 1_000_000_000

TOPIC_TYPES = {
    'depth/camera_info': 'sensor_msgs/msg/CameraInfo',
    'depth/image_raw': 'sensor_msgs/msg/Image',
    'body_index/image_raw': 'sensor_msgs/msg/Image',
    'skeleton': 'kinhand_msgs/msg/Skeleton',
}


@dataclass(frozen=True)
class SerializedFrame:
    """One frame's input messages, serialized, in publishing order (skeletons last).

    Attributes:
        messages: (topic, CDR bytes) pairs; every message carries the frame's stamp.
    """

    messages: tuple[tuple[str, bytes], ...]

    def stamped(self, stamp_ns: int) -> list[tuple[str, bytes]]:
        """The messages with their header stamp replaced by ``stamp_ns``."""
        return [(topic, with_stamp(raw, stamp_ns)) for topic, raw in self.messages]


def with_stamp(raw: bytes, stamp_ns: int) -> bytes:
    """A copy of a little-endian CDR message whose header stamp is ``stamp_ns``."""
    if raw[1] != 1:
        raise ValueError('only little-endian CDR is re-stamped')
    sec, nanosec = divmod(int(stamp_ns), NANOSECONDS)
    return b''.join((raw[:_STAMP.start], sec.to_bytes(4, 'little', signed=True),
                     nanosec.to_bytes(4, 'little'), raw[_STAMP.stop:]))


def serialize_frame(frame: Frame, frame_id: str = FRAME_ID) -> SerializedFrame:
    """Serialize a core ``Frame`` as the contract's input messages (16UC1 depth, mono8 index).

    Skeletons come last, so a frame is complete when its last skeleton arrives.
    """
    header = conversions.make_header(frame.stamp_ns, frame_id)
    messages = [
        ('depth/camera_info', conversions.intrinsics_to_camera_info(frame.intrinsics, header)),
        ('depth/image_raw', conversions.array_to_image(frame.depth, '16UC1', header))]
    if frame.body_index is not None:
        messages.append(('body_index/image_raw',
                         conversions.array_to_image(frame.body_index, 'mono8', header)))
    messages += [('skeleton', conversions.body_to_skeleton_message(body, header))
                 for body in frame.skeletons]
    return SerializedFrame(tuple((topic, bytes(serialize_message(message)))
                                 for topic, message in messages))


def stamp_sequence(count: int, start_ns: int, period_ns: int = FRAME_PERIOD_NS) -> Iterator[int]:
    """``count`` stamps, ``period_ns`` apart."""
    return (start_ns + index * period_ns for index in range(count))


def write_bag(path: Path, frames: Sequence[SerializedFrame], count: int, start_ns: int,
              period_ns: int = FRAME_PERIOD_NS) -> int:
    """Write ``count`` frames, cycling through ``frames``, as an MCAP bag on the input topics.

    Returns:
        The number of messages written.
    """
    store = typestore()
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    written = 0
    try:
        connections = {topic: writer.add_connection(f'/{topic}', msgtype, typestore=store)
                       for topic, msgtype in TOPIC_TYPES.items()}
        for index, stamp_ns in enumerate(stamp_sequence(count, start_ns, period_ns)):
            for topic, raw in frames[index % len(frames)].stamped(stamp_ns):
                writer.write(connections[topic], stamp_ns, raw)
                written += 1
    finally:
        writer.close()
    return written


def stamp_of(raw: bytes) -> int:
    """The header stamp (ns) of a serialized message whose first field is a Header."""
    order = 'little' if raw[1] == 1 else 'big'
    sec = int.from_bytes(raw[4:8], order, signed=True)
    return sec * NANOSECONDS + int.from_bytes(raw[8:12], order)
