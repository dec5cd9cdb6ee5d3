"""The offline path: correct a recorded bag without DDS.

Reads a rosbag2 bag with rosbags, pairs skeletons with their depth images the way the node
does (``kinhand_ros.sync``), runs the core, and writes a new bag holding every input message
plus the corrected topics the node would have published: ``hand_*``, ``wrist_*`` (primary
body), ``skeleton_corrected`` and ``skeleton_corrected/status`` (every body).

    python -m kinhand_ros.evaluation.offline IN_BAG OUT_BAG [--params params/corrector.yaml]
"""

import argparse
import collections
import dataclasses
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Optional

import numpy as np
import yaml
from rosbags.rosbag2 import Reader
from rosbags.typesys.store import Typestore

from kinhand_ros import conversions
from kinhand_ros.bag_io import BagWriter, read_messages
from kinhand_ros.bag_types import typestore
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.node_config import NodeConfig
from kinhand_ros.sync import StampSynchronizer

END_OF_TIME_NS = 2 ** 63 - 1


@dataclass(frozen=True)
class Topics:
    """Input topic names in the bag, and the namespace of the outputs."""

    depth: str = '/depth/image_raw'
    camera_info: str = '/depth/camera_info'
    skeleton: str = '/skeleton'
    body_index: str = '/body_index/image_raw'
    output_namespace: str = ''

    def output(self, name: str) -> str:
        """Return the full name of output topic ``name``."""
        return f'{self.output_namespace.rstrip("/")}/{name}'


@dataclass
class OfflineResult:
    """What the offline correction did.

    Attributes:
        frames: frames corrected.
        problems: skipped frames and repaired inputs, counted by reason.
        points: per output topic (``hand_left`` ...), stamp_ns -> (3,) position.
        skeletons: stamp_ns -> {body_id: (25, 3) corrected positions}.
        elapsed_s: wall time of the whole run (reading, correcting, writing).
        core_time_s: time spent in the core.
    """

    frames: int = 0
    problems: collections.Counter = field(default_factory=collections.Counter)
    points: dict[str, dict[int, np.ndarray]] = field(
        default_factory=lambda: collections.defaultdict(dict))
    skeletons: dict[int, dict[int, np.ndarray]] = field(
        default_factory=lambda: collections.defaultdict(dict))
    elapsed_s: float = 0.0
    core_time_s: float = 0.0


def load_params(path: Optional[Path]) -> tuple[CorrectorConfig, NodeConfig]:
    """Read the core and node settings from a ROS parameters YAML (``corrector:`` section).

    Keys that are not settings are ignored; a value outside its range raises ValueError.
    """
    corrector_config, node_config = CorrectorConfig(), NodeConfig()
    if path is None:
        return corrector_config, node_config
    document = yaml.safe_load(Path(path).read_text()) or {}
    values = {}
    for section in document.values():
        if isinstance(section, dict):
            values.update(section.get('ros__parameters', {}) or {})
    core_names = {item.name for item in dataclasses.fields(CorrectorConfig)}
    node_names = {item.name for item in dataclasses.fields(NodeConfig)}
    corrector_config = corrector_config.replace(
        **{name: value for name, value in values.items() if name in core_names})
    node_config = node_config.replace(
        **{name: value for name, value in values.items() if name in node_names})
    for config in (corrector_config, node_config):
        reason = config.validate()
        if reason:
            raise ValueError(f'{path}: {reason}')
    return corrector_config, node_config


class OfflineCorrector:
    """Turns a time-ordered stream of decoded input messages into serialized outputs."""

    def __init__(self, corrector_config: CorrectorConfig, node_config: NodeConfig,
                 topics: Topics, result: OfflineResult, serialize_outputs: bool = True) -> None:
        """Create the corrector.

        Args:
            corrector_config: the core's settings.
            node_config: the node's settings that apply offline.
            topics: the input topic names and the output namespace.
            result: filled as frames are corrected.
            serialize_outputs: return the output messages; False only fills ``result``.
        """
        self.corrector = HandCorrector(corrector_config)
        self.node_config = node_config
        self.topics = topics
        self.result = result
        self.serialize_outputs = serialize_outputs
        self.intrinsics = node_config.default_intrinsics()
        self.sync = StampSynchronizer(
            tolerance_ns=int(node_config.sync_tolerance_s * 1e9),
            max_wait_ns=int(node_config.sync_max_wait_s * 1e9),
            max_pending=node_config.sync_buffer_frames, expect_body_index=False)

    def add(self, topic: str, message: Any, now_ns: int) -> list[tuple[str, bytes]]:
        """Add one input message; return the (topic, CDR) outputs of the frames it completes.

        The list is empty when ``serialize_outputs`` is False (``result`` is filled either way).
        """
        frames = []
        stamp = conversions.stamp_to_ns(message.header.stamp) if hasattr(
            message, 'header') else 0
        if topic == self.topics.camera_info:
            try:
                self.intrinsics = conversions.camera_info_to_intrinsics(message)
            except conversions.ConversionError as error:
                self.result.problems[error.code] += 1
        elif topic == self.topics.depth:
            frames = self.sync.add_depth(stamp, message, now_ns)
        elif topic == self.topics.body_index:
            frames = self.sync.add_body_index(stamp, message, now_ns)
        elif topic == self.topics.skeleton:
            frames = self.sync.add_skeleton(stamp, int(message.body_id), message, now_ns)
        frames += self.sync.poll(now_ns)
        return [output for frame in frames for output in self._correct(frame)]

    def finish(self) -> list[tuple[str, bytes]]:
        """Settle every frame still waiting; return its outputs."""
        outputs = [output for frame in self.sync.poll(END_OF_TIME_NS)
                   for output in self._correct(frame)]
        self.result.problems.update(self.sync.drops)
        return outputs

    def _correct(self, synced) -> Iterator[tuple[str, bytes]]:
        try:
            decoded = conversions.frame_from_messages(
                synced.stamp_ns, synced.depth, synced.skeletons, synced.body_index,
                self.intrinsics, check_frame_id=self.node_config.check_frame_id)
        except conversions.ConversionError as error:
            self.result.problems[error.code] += 1
            return
        self.result.problems.update(decoded.problems)
        started = time.perf_counter()
        frame_result = self.corrector.process(decoded.frame)
        self.result.core_time_s += time.perf_counter() - started
        self.result.frames += 1
        header = None
        if self.serialize_outputs:
            # Serialized directly (conversions' payloads): building the rclpy messages and
            # serializing them cost 0.3 ms per frame, a fifth of everything but the core.
            header = conversions.cdr_header_of(
                synced.stamp_ns, self.node_config.output_frame_id or decoded.frame_id)
        bodies = list(decoded.frame.skeletons)
        primary = conversions.select_primary_body(bodies, self.node_config.primary_body)
        skeletons = self.result.skeletons[synced.stamp_ns]
        for body_result in frame_result.bodies:
            body_id = int(body_result.body_id)
            raw = decoded.raws[body_id]
            skeletons[body_id] = conversions.finite_positions(body_result, raw)
            if header is not None:
                yield self.topics.output('skeleton_corrected'), conversions.skeleton_payload(
                    header, body_result, raw)
                yield (self.topics.output('skeleton_corrected/status'),
                       conversions.status_payload(header, body_result))
            if primary is None or body_id != bodies[primary].body_id:
                continue
            for name, position in conversions.publishable_points(body_result).items():
                self.result.points[name][synced.stamp_ns] = np.array(
                    [float(position[0]), float(position[1]), float(position[2])])
                if header is not None:
                    yield self.topics.output(name), conversions.point_payload(header, position)


OUTPUT_TYPES = {
    'hand_left': 'geometry_msgs/msg/PointStamped',
    'hand_right': 'geometry_msgs/msg/PointStamped',
    'wrist_left': 'geometry_msgs/msg/PointStamped',
    'wrist_right': 'geometry_msgs/msg/PointStamped',
    'skeleton_corrected': 'kinhand_msgs/msg/Skeleton',
    'skeleton_corrected/status': 'kinhand_msgs/msg/CorrectionStatus',
}


def correct_bag(in_path: Path, out_path: Optional[Path] = None,
                corrector_config: Optional[CorrectorConfig] = None,
                node_config: Optional[NodeConfig] = None, topics: Topics = Topics(),
                progress: Optional[Callable[[int], None]] = None,
                copy_inputs: bool = True) -> OfflineResult:
    """Correct every frame of a bag, and write the inputs plus the outputs to a new bag.

    Args:
        in_path: the recorded rosbag2 bag (MCAP or sqlite3).
        out_path: where to write the corrected bag (MCAP); None to only compute.
        corrector_config: the core's settings (defaults when None).
        node_config: the node's settings that apply offline (sync, primary body, frame id).
        topics: the input topic names and the output namespace.
        progress: optional callable(frames_done).
        copy_inputs: also copy every input message into the output bag (False writes only
            the corrected topics, a much smaller and faster bag).

    Returns:
        The outputs and counts.
    """
    started = time.perf_counter()
    result = OfflineResult()
    offline = OfflineCorrector(corrector_config or CorrectorConfig(),
                               node_config or NodeConfig(), topics, result,
                               serialize_outputs=out_path is not None)
    inputs = {topics.depth, topics.camera_info, topics.skeleton, topics.body_index}
    store = typestore()
    with Reader(in_path) as reader:
        writer = None
        if out_path is not None:
            writer = BagWriter(out_path, version=9)
            writer.open()
        try:
            copies, outputs = ({}, {}) if writer is None else _output_connections(
                reader, writer, topics, store, copy_inputs)
            # rosbags decodes images into numpy views of the bag's chunks (much faster than
            # rclpy; conversions reads both and makes the core's own copy).
            wanted = {conn.id for conn in reader.connections if conn.topic in inputs}
            last_time = 0
            for connection, log_time, raw in read_messages(reader):
                last_time = log_time
                if connection.id in copies:
                    writer.write(copies[connection.id], log_time, raw)
                if connection.id not in wanted:
                    continue
                message = store.deserialize_cdr(raw, connection.msgtype)
                before = result.frames
                for topic, output in offline.add(connection.topic, message, log_time):
                    if writer is not None:
                        writer.write(outputs[topic], log_time, output)
                if progress is not None and result.frames != before:
                    progress(result.frames)
            for topic, output in offline.finish():
                if writer is not None:
                    writer.write(outputs[topic], last_time, output)
        finally:
            if writer is not None:
                writer.close()
    result.elapsed_s = time.perf_counter() - started
    return result


def _output_connections(reader: Reader, writer: BagWriter, topics: Topics, store: Typestore,
                        copy_inputs: bool) -> tuple[dict, dict]:
    """The output bag's connections: (input connection id -> its copy, output topic -> one)."""
    copies, outputs = {}, {}
    for connection in reader.connections if copy_inputs else ():
        copies[connection.id] = writer.add_connection(
            connection.topic, connection.msgtype, msgdef=connection.msgdef.data,
            rihs01=connection.digest)
    for name, msgtype in OUTPUT_TYPES.items():
        outputs[topics.output(name)] = writer.add_connection(
            topics.output(name), msgtype, typestore=store)
    return copies, outputs


def main(argv: Optional[list[str]] = None) -> int:
    """Command line: correct IN_BAG into OUT_BAG and print a summary."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('in_bag', type=Path)
    parser.add_argument('out_bag', type=Path)
    parser.add_argument('--params', type=Path, default=None,
                        help='ROS parameters YAML (e.g. params/corrector.yaml)')
    for name in ('depth', 'camera_info', 'skeleton', 'body_index'):
        parser.add_argument(f'--{name.replace("_", "-")}-topic', default=getattr(Topics, name))
    parser.add_argument('--output-namespace', default='')
    parser.add_argument('--outputs-only', action='store_true',
                        help='write only the corrected topics, not a copy of the inputs')
    args = parser.parse_args(argv)
    if args.out_bag.exists():
        print(f'offline: {args.out_bag} exists; choose another output path', file=sys.stderr)
        return 2
    corrector_config, node_config = load_params(args.params)
    topics = Topics(args.depth_topic, args.camera_info_topic, args.skeleton_topic,
                    args.body_index_topic, args.output_namespace)
    result = correct_bag(args.in_bag, args.out_bag, corrector_config, node_config, topics,
                         copy_inputs=not args.outputs_only)
    rate = result.frames / result.elapsed_s if result.elapsed_s > 0 else 0.0
    print(f'offline: {result.frames} frames corrected in {result.elapsed_s:.2f} s '
          f'({rate:.0f} frames/s, core {1e3 * result.core_time_s / max(result.frames, 1):.2f} '
          f'ms/frame) -> {args.out_bag}')
    if result.problems:
        print('offline: ' + ', '.join(f'{k}: {v}' for k, v in sorted(result.problems.items())))
    return 0


if __name__ == '__main__':
    sys.exit(main())
