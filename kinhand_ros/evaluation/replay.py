"""Replay a rosbag2 bag into a running corrector node over real DDS and collect its outputs.

The node runs in its own process, as a user would run it. Messages are published from the
bag's raw CDR bytes (no decoding on the way in), paced at the recorded rate times ``speed``.
Every output is stamped with its input frame's stamp, so outputs are keyed by that stamp.
"""

import importlib
import os
import signal
import subprocess
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np
import rclpy
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader

from kinhand_ros.conversions import stamp_to_ns

POINT_TOPICS = ('hand_left', 'hand_right', 'wrist_left', 'wrist_right')
SKELETON_TOPIC = 'skeleton'
REQUIRED_INPUTS = ('depth/image_raw', 'depth/camera_info', SKELETON_TOPIC)
SETTLE_S = 1.0
PARAMS_FILE = Path(__file__).resolve().parents[2] / 'params' / 'corrector.yaml'


@dataclass
class ReplayResult:
    """What came out of the node during a replay.

    Attributes:
        points: per output topic (``hand_left`` ...), stamp_ns -> (3,) position.
        skeletons: stamp_ns -> {body_id: ((25, 3) positions, (25,) states)} from
            ``skeleton_corrected``.
        latency_s: per received hand output, seconds from publishing that frame's last input
            to receiving the output.
        frame_ids: the frame_id of every received output (all should equal the input's).
        frames_published: input frames (distinct skeleton stamps) published.
        node_returncode: the node's exit code after SIGINT.
        node_stderr: the tail of what the node wrote to stderr.
        diagnostics: the key/values of the node's last ``/diagnostics`` status.
    """

    points: dict[str, dict[int, np.ndarray]] = field(default_factory=lambda: defaultdict(dict))
    skeletons: dict[int, dict[int, tuple[np.ndarray, np.ndarray]]] = field(
        default_factory=lambda: defaultdict(dict))
    latency_s: list[float] = field(default_factory=list)
    frame_ids: set[str] = field(default_factory=set)
    frames_published: int = 0
    node_returncode: Optional[int] = None
    node_stderr: str = ''
    diagnostics: dict[str, str] = field(default_factory=dict)


def message_class(msgtype: str) -> type:
    """Return the rclpy message class of a type name such as ``sensor_msgs/msg/Image``."""
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def input_publishers(node: Node, topics: dict[str, str], depth: int = 10) -> dict[str, Any]:
    """Return one reliable publisher per topic (topic -> type name such as
    ``sensor_msgs/msg/Image``): how the harnesses feed the corrector's inputs."""
    reliable = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
    return {topic: node.create_publisher(message_class(msgtype), topic, reliable)
            for topic, msgtype in topics.items()}


def start_node(ros_args: Sequence[str] = (), params_file: Optional[Path] = PARAMS_FILE,
               module: str = 'kinhand_ros.node') -> subprocess.Popen:
    """Start the corrector node in its own process.

    Args:
        ros_args: extra arguments after ``--ros-args`` (remaps, ``-p name:=value``).
        params_file: the parameters YAML to load, or None.
        module: the node's module, run with ``python -m``, or the path of a ``.py`` script.

    Returns:
        The running process (stderr piped).
    """
    program = [str(module)] if str(module).endswith('.py') else ['-m', module]
    command = [sys.executable, *program, '--ros-args']
    if params_file is not None and Path(params_file).is_file():
        command += ['--params-file', str(params_file)]
    command += list(ros_args)
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ))


def stop_node(process: subprocess.Popen, timeout_s: float = 15.0) -> tuple[int, str]:
    """Send SIGINT, wait, and return the exit code and stderr (killed if it hangs)."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        _, stderr = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        _, stderr = process.communicate()
    return process.returncode, stderr or ''


class _Collector:
    """Publishes the bag's topics and records the node's outputs."""

    def __init__(self, node: Node, topics: dict[str, str], result: ReplayResult) -> None:
        self.node = node
        self.result = result
        self.publish_time: dict[int, float] = {}
        self.last_output = time.monotonic()
        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.publishers = input_publishers(node, topics, depth=100)
        point_class = message_class('geometry_msgs/msg/PointStamped')
        skeleton_class = message_class('kinhand_msgs/msg/Skeleton')
        self.subscriptions = [
            node.create_subscription(point_class, topic, self._point_callback(topic), reliable)
            for topic in POINT_TOPICS]
        self.subscriptions.append(node.create_subscription(
            skeleton_class, 'skeleton_corrected', self._on_skeleton, reliable))
        # Not required for connection: diagnostics may be switched off.
        node.create_subscription(message_class('diagnostic_msgs/msg/DiagnosticArray'),
                                 '/diagnostics', self._on_diagnostics, reliable)

    def _point_callback(self, topic: str):
        def on_point(message) -> None:
            received = time.monotonic()
            stamp = stamp_to_ns(message.header.stamp)
            self.result.points[topic][stamp] = np.array(
                [message.point.x, message.point.y, message.point.z])
            self.result.frame_ids.add(message.header.frame_id)
            if topic.startswith('hand') and stamp in self.publish_time:
                self.result.latency_s.append(received - self.publish_time[stamp])
            self.last_output = received
        return on_point

    def _on_skeleton(self, message) -> None:
        positions = np.array([[j.position.x, j.position.y, j.position.z] for j in message.joints])
        states = np.array([j.tracking_state for j in message.joints], dtype=np.uint8)
        self.result.skeletons[stamp_to_ns(message.header.stamp)][int(message.body_id)] = (
            positions, states)
        self.result.frame_ids.add(message.header.frame_id)
        self.last_output = time.monotonic()

    def _on_diagnostics(self, message) -> None:
        for status in message.status:
            if 'corrector' in status.name:
                self.result.diagnostics = {item.key: item.value for item in status.values}

    def connected(self) -> bool:
        inputs = all(self.publishers[topic].get_subscription_count() > 0
                     for topic in REQUIRED_INPUTS if topic in self.publishers)
        outputs = all(sub.get_publisher_count() > 0 for sub in self.subscriptions)
        return inputs and outputs


def spin_until(executor: Executor, deadline: float, condition=lambda: False) -> bool:
    """Spin ``executor`` until ``condition()`` holds or the monotonic ``deadline`` passes."""
    while not condition():
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        executor.spin_once(timeout_sec=min(remaining, 0.05))
    return True


def replay_bag(bag_path: Path, speed: float = 1.0, ros_args: Sequence[str] = (),
               params_file: Optional[Path] = PARAMS_FILE, connect_timeout_s: float = 30.0,
               drain_timeout_s: float = 3.0, progress=None,
               node_module: str = 'kinhand_ros.node') -> ReplayResult:
    """Replay a bag into a freshly started corrector node and collect what it publishes.

    Args:
        bag_path: a rosbag2 bag (MCAP or sqlite3) on the contract's topics.
        speed: pace factor; 1.0 is the recorded rate, 2.0 twice as fast.
        ros_args: extra node arguments after ``--ros-args``.
        params_file: parameters YAML for the node.
        connect_timeout_s: how long to wait for DDS discovery before giving up.
        drain_timeout_s: after the last input, how long to wait for more output.
        progress: optional callable(done_frames, total_frames) for progress display.
        node_module: the node to start (see ``start_node``).

    Returns:
        The collected outputs.

    Raises:
        RuntimeError: the node did not connect, or died.
    """
    result = ReplayResult()
    with Reader(bag_path) as reader:
        topics = {conn.topic.lstrip('/'): conn.msgtype for conn in reader.connections}
        messages = [(conn.topic.lstrip('/'), stamp, raw)
                    for conn, stamp, raw in reader.messages()]
    skeleton_stamps = sorted({stamp for topic, stamp, _ in messages if topic == SKELETON_TOPIC})
    process = start_node(ros_args, params_file, node_module)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('kinhand_replay', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        collector = _Collector(node, topics, result)
        if not spin_until(executor, time.monotonic() + connect_timeout_s, collector.connected):
            raise RuntimeError('the corrector node did not connect within '
                               f'{connect_timeout_s:.0f} s (exit code {process.poll()})')
        # Matched on this side does not mean matched on the node's side yet: the first
        # best-effort samples sent right now could still be lost. Let discovery settle.
        spin_until(executor, time.monotonic() + SETTLE_S)
        result.frames_published = _publish_paced(
            executor, collector, messages, speed, process,
            lambda done: progress(done, len(skeleton_stamps)) if progress else None)
        collector.last_output = time.monotonic()
        spin_until(executor, time.monotonic() + 60.0,
                   lambda: time.monotonic() - collector.last_output > drain_timeout_s)
        # One more diagnostics period, so the last status counts every frame.
        seen = dict(result.diagnostics)
        spin_until(executor, time.monotonic() + 2.5, lambda: result.diagnostics != seen)
        executor.remove_node(node)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        result.node_returncode, stderr = stop_node(process)
        result.node_stderr = stderr[-4000:]
    return result


def _publish_paced(executor: SingleThreadedExecutor, collector: '_Collector',
                   messages: list[tuple[str, int, bytes]], speed: float,
                   process: subprocess.Popen,
                   progress: Callable[[int], Any]) -> int:
    """Publish the bag's messages at their recorded pace; return the frames published.

    A frame is its skeleton message (the last of several with one stamp); its publish time
    is kept for the latency.

    Raises:
        RuntimeError: the node died.
    """
    start_wall = time.monotonic()
    first_stamp = messages[0][1] if messages else 0
    done_frames = 0
    for index, (topic, stamp, raw) in enumerate(messages):
        due = start_wall + (stamp - first_stamp) / 1e9 / speed
        spin_until(executor, due)
        collector.publishers[topic].publish(raw)
        if topic == SKELETON_TOPIC:
            header_stamp = _skeleton_stamp(raw)
            next_is_same = (index + 1 < len(messages) and messages[index + 1][0] == topic
                            and messages[index + 1][1] == stamp)
            if not next_is_same:
                collector.publish_time[header_stamp] = time.monotonic()
                done_frames += 1
                progress(done_frames)
        if process.poll() is not None:
            raise RuntimeError(f'the corrector node exited with {process.returncode}')
    return done_frames


def _skeleton_stamp(raw: bytes) -> int:
    """Read the header stamp from a CDR-serialized message (the header comes first)."""
    # CDR: a 4-byte encapsulation header (byte 1 is 1 for little endian), then the stamp's
    # int32 sec and uint32 nanosec.
    order = 'little' if raw[1] == 1 else 'big'
    sec = int.from_bytes(raw[4:8], order, signed=True)
    nanosec = int.from_bytes(raw[8:12], order)
    return sec * 1_000_000_000 + nanosec
