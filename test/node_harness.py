"""Shared by the ``test_node_*`` files: the node in its own process, a client node, bags.

The corrector runs as ``python -m kinhand_ros.node`` in a subprocess (real DDS between
processes); the test process holds one rclpy client node that publishes inputs, records
every output and calls the parameter services. Every wait is bounded and returns whether
it succeeded, so a test that never got its data fails.
"""

import collections
import itertools
import os
import pathlib
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader, Writer
from sensor_msgs.msg import CameraInfo, Image
from visualization_msgs.msg import MarkerArray

from kinhand_msgs.msg import CorrectionStatus, Skeleton
from kinhand_ros import conversions
from kinhand_ros.bag_types import typestore
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.types import Intrinsics

REPO = pathlib.Path(__file__).resolve().parent.parent
PARAMS_FILE = REPO / 'params' / 'corrector.yaml'
FRAME_ID = 'kinect2_ir_optical_frame'
POINT_TOPICS = ('hand_left', 'hand_right', 'wrist_left', 'wrist_right')
INPUT_TYPES = {'depth/image_raw': Image, 'depth/camera_info': CameraInfo,
               'skeleton': Skeleton, 'body_index/image_raw': Image}
OUTPUT_TYPES = {**{topic: PointStamped for topic in POINT_TOPICS},
                'skeleton_corrected': Skeleton, 'skeleton_corrected/status': CorrectionStatus,
                'markers': MarkerArray, '/diagnostics': DiagnosticArray}
MSGTYPES = {'depth/image_raw': 'sensor_msgs/msg/Image',
            'depth/camera_info': 'sensor_msgs/msg/CameraInfo',
            'skeleton': 'kinhand_msgs/msg/Skeleton',
            'body_index/image_raw': 'sensor_msgs/msg/Image'}


# The node process.

_NAMESPACES = itertools.count()


class NodeProcess:
    """``python -m kinhand_ros.node`` in its own process, its output in a log file."""

    def __init__(self, log_path: pathlib.Path, *ros_args: str,
                 params_file: Optional[pathlib.Path] = PARAMS_FILE) -> None:
        # A namespace of its own keeps this node apart from any other run on the domain.
        self.namespace = f'/kh_test_{os.getpid()}_{next(_NAMESPACES)}'
        self.log_path = log_path
        self._log = open(log_path, 'w')
        env = dict(os.environ, PYTHONUNBUFFERED='1',
                   PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
        arguments = [sys.executable, '-m', 'kinhand_ros.node', '--ros-args']
        if params_file is not None:
            arguments += ['--params-file', str(self._namespaced(params_file))]
        arguments += ['-r', f'__ns:={self.namespace}']
        self.process = subprocess.Popen(arguments + list(ros_args), stdout=self._log,
                                        stderr=subprocess.STDOUT, cwd=REPO, env=env)

    def _namespaced(self, params_file: pathlib.Path) -> pathlib.Path:
        """The params file with its ``corrector:`` key naming this node's namespace."""
        document = yaml.safe_load(params_file.read_text())
        target = self.log_path.with_name(f'{self.log_path.stem}_params.yaml')
        target.write_text(yaml.safe_dump({f'{self.namespace}/corrector': document['corrector']}))
        return target

    def output(self) -> str:
        """Everything the node printed so far."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def alive(self) -> bool:
        return self.process.poll() is None

    def interrupt(self, timeout_s: float = 30.0) -> int:
        """Send SIGINT (Ctrl-C) and return the exit code."""
        if self.alive():
            self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(timeout=timeout_s)
        finally:
            self.kill()

    def kill(self) -> None:
        """Make sure the process is gone (used by fixtures on failure)."""
        if self.alive():
            self.process.kill()
            self.process.wait(timeout=10)
        self._log.close()


# The client node.

class Client:
    """A node in the test process: publishes the inputs and records every output."""

    def __init__(self, name: str, process: 'NodeProcess',
                 outputs: tuple[str, ...] = tuple(OUTPUT_TYPES)) -> None:
        self.node = rclpy.create_node(name, namespace=process.namespace)
        self.process = process
        self.status_name = f'{process.namespace}/corrector: hand correction'
        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.publishers = {topic: self.node.create_publisher(kind, topic, reliable)
                           for topic, kind in INPUT_TYPES.items()}
        self.received: dict[str, list] = collections.defaultdict(list)
        self.subscriptions = {
            topic: self.node.create_subscription(
                OUTPUT_TYPES[topic], topic, lambda msg, topic=topic: self._record(topic, msg),
                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
            for topic in outputs}

    def _record(self, topic: str, msg: Any) -> None:
        if topic == '/diagnostics' and msg.status[0].name != self.status_name:
            return  # another corrector on this domain
        self.received[topic].append(msg)

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Spin until ``predicate()`` holds; return False when ``timeout_s`` passed first."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return False
            rclpy.spin_once(self.node, timeout_sec=0.02)
        return True

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            rclpy.spin_once(self.node, timeout_sec=0.01)

    def wait_for_discovery(self, timeout_s: float = 40.0, body_index: bool = True) -> bool:
        """Wait until every publisher and subscription is matched with the node's."""
        publishers = [p for topic, p in self.publishers.items()
                      if body_index or topic != 'body_index/image_raw']

        process = self.process

        def matched() -> bool:
            assert process.alive(), f'the node exited early:\n{process.output()}'
            return (all(p.get_subscription_count() > 0 for p in publishers)
                    and all(s.get_publisher_count() > 0 for s in self.subscriptions.values()))
        return self.spin_until(matched, timeout_s)

    def diagnostics(self) -> dict[str, str]:
        """The key/values of the latest /diagnostics message ({} when none)."""
        if not self.received['/diagnostics']:
            return {}
        status = self.received['/diagnostics'][-1].status[0]
        return {kv.key: kv.value for kv in status.values}

    def wait_for_diagnostics(self, predicate: Callable[[dict[str, str]], bool],
                             timeout_s: float = 10.0) -> bool:
        return self.spin_until(lambda: bool(self.diagnostics()) and predicate(
            self.diagnostics()), timeout_s)

    def publish(self, topic: str, msg: Any) -> None:
        self.publishers[topic].publish(msg)

    def publish_until(self, topic: str, msg: Any, predicate: Callable[[], bool],
                      timeout_s: float = 15.0, period_s: float = 0.2) -> bool:
        """Publish ``msg`` every ``period_s`` until ``predicate()`` holds (best effort may
        lose the first ones while the node's side of discovery completes)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.publish(topic, msg)
            if self.spin_until(predicate, period_s):
                return True
        return False

    def call(self, service_type: type, service: str, request: Any, timeout_s: float = 20.0):
        """Call a service of the node and return its response (None on timeout)."""
        client = self.node.create_client(service_type, f'{self.process.namespace}/{service}')
        try:
            if not self.spin_until(client.service_is_ready, timeout_s):
                return None
            future = client.call_async(request)
            if not self.spin_until(future.done, timeout_s):
                return None
            return future.result()
        finally:
            self.node.destroy_client(client)

    def destroy(self) -> None:
        self.node.destroy_node()


# Bags.

# Messages above this size are spaced out when replayed (see ``replay``).
LARGE_MESSAGE_BYTES = 100_000

@dataclass(frozen=True)
class BagMessage:
    topic: str
    stamp_ns: int
    raw: bytes


def sim_messages(n_frames: int, lateral_offsets_m: tuple[float, ...] = (0.0,), seed: int = 0,
                 start_stamp_ns: int = 1_700_000_000_000_000_000,
                 body_ids: Optional[dict[int, int]] = None) -> list[BagMessage]:
    """Simulated Kinect frames as serialized messages, in publishing order per frame.

    Per frame: camera_info, body_index, depth, then one skeleton per body.
    """
    from kinhand_ros.sim.config import SceneConfig
    from kinhand_ros.sim.scene import generate
    config = SceneConfig(seed=seed, n_frames=n_frames, lateral_offsets_m=lateral_offsets_m,
                         start_stamp_ns=start_stamp_ns)
    messages = []
    for sim_frame in generate(config):
        frame = sim_frame.frame
        header = conversions.make_header(frame.stamp_ns, FRAME_ID)
        messages.append(BagMessage('depth/camera_info', frame.stamp_ns, bytes(serialize_message(
            conversions.intrinsics_to_camera_info(frame.intrinsics, header)))))
        messages.append(BagMessage('body_index/image_raw', frame.stamp_ns, bytes(
            serialize_message(conversions.array_to_image(frame.body_index, 'mono8', header)))))
        messages.append(BagMessage('depth/image_raw', frame.stamp_ns, bytes(serialize_message(
            conversions.array_to_image(frame.depth, '16UC1', header)))))
        for body in frame.skeletons:
            msg = conversions.body_to_skeleton_message(body, header)
            if body_ids:
                msg.body_id = body_ids.get(body.body_id, body.body_id)
            messages.append(BagMessage('skeleton', frame.stamp_ns,
                                       bytes(serialize_message(msg))))
    return messages


def write_bag(path: pathlib.Path, messages: list[BagMessage]) -> None:
    """Write messages into a rosbag2 bag with rosbags (receive time = stamp)."""
    store = typestore()
    with Writer(path, version=9) as writer:
        connections = {topic: writer.add_connection('/' + topic, msgtype, typestore=store)
                       for topic, msgtype in MSGTYPES.items()}
        for message in messages:
            writer.write(connections[message.topic], message.stamp_ns, message.raw)


def read_bag(path: pathlib.Path) -> list[BagMessage]:
    """Read a bag written by ``write_bag`` back, in recorded order."""
    with Reader(path) as reader:
        return [BagMessage(connection.topic.lstrip('/'), timestamp, bytes(raw))
                for connection, timestamp, raw in reader.messages()]


def frames_of(messages: list[BagMessage]) -> list[list[BagMessage]]:
    """Group messages into frames (runs of one stamp), in order."""
    frames: list[list[BagMessage]] = []
    for message in messages:
        if not frames or frames[-1][0].stamp_ns != message.stamp_ns:
            frames.append([])
        frames[-1].append(message)
    return frames


def replay(client: Client, messages: list[BagMessage], retry_s: float = 0.4,
           frame_timeout_s: float = 20.0, large_gap_s: float = 0.01) -> int:
    """Publish a bag frame by frame, at most one frame ahead of the node's outputs.

    The inputs are best effort, so a sample can be lost: Fast DDS's shared-memory segment
    (512 KB by default) holds about one depth image, so images are spaced by
    ``large_gap_s``, and a busy machine can still lose one. After frame k is sent, frame
    k-1's corrected skeletons (one per body, by stamp) are awaited; when they are late,
    frames k-1 and k are sent again (the node counts and ignores what it already had).
    The first frame needs the second's skeletons to be known complete, hence one ahead.

    Returns:
        How many frames had to be sent again.
    """
    frames = frames_of(messages)
    bodies = [sum(message.topic == 'skeleton' for message in frame) for frame in frames]
    resent = 0

    def send(index: int) -> None:
        for message in frames[index]:
            client.publish(message.topic, message.raw)
            if len(message.raw) > LARGE_MESSAGE_BYTES:
                client.spin_for(large_gap_s)

    def complete(index: int) -> bool:
        stamp = frames[index][0].stamp_ns
        return sum(stamp_ns(msg) == stamp
                   for msg in client.received['skeleton_corrected']) >= bodies[index]

    def settle(index: int, resend: tuple[int, ...]) -> None:
        nonlocal resent
        deadline = time.monotonic() + frame_timeout_s
        while not client.spin_until(lambda: complete(index), retry_s):
            if time.monotonic() > deadline:
                return
            resent += 1
            for again in resend:
                send(again)

    for index in range(len(frames)):
        send(index)
        if index > 0:
            settle(index - 1, (index - 1, index))
    settle(len(frames) - 1, (len(frames) - 1,))
    return resent


@dataclass
class Expected:
    """What the node must publish for a bag, computed in-process with the same core."""

    points: dict[str, list[tuple[int, np.ndarray]]]
    skeletons: list[tuple[int, int, np.ndarray]]
    methods: list[tuple[int, int, np.ndarray]]
    frames: int


def expected_outputs(messages: list[BagMessage], config: CorrectorConfig = CorrectorConfig(),
                     policy: str = 'closest',
                     changes: Optional[dict[int, CorrectorConfig]] = None) -> Expected:
    """Run the bag's frames through conversions and a fresh HandCorrector, like the node.

    ``changes`` maps a frame index to the config used from that frame on.
    """
    corrector = HandCorrector(config)
    intrinsics = Intrinsics.kinect_v2()
    expected = Expected({topic: [] for topic in POINT_TOPICS}, [], [], 0)
    for index, frame in enumerate(frames_of(messages)):
        if changes and index in changes:
            corrector.set_config(changes[index])
        by_topic = collections.defaultdict(list)
        for message in frame:
            by_topic[message.topic].append(deserialize_message(message.raw,
                                                               INPUT_TYPES[message.topic]))
        stamp = frame[0].stamp_ns
        for info in by_topic['depth/camera_info']:
            intrinsics = conversions.camera_info_to_intrinsics(info)
        body_index = by_topic['body_index/image_raw'][0] if by_topic[
            'body_index/image_raw'] else None
        decoded = conversions.frame_from_messages(stamp, by_topic['depth/image_raw'][0],
                                                  by_topic['skeleton'], body_index, intrinsics)
        result = corrector.process(decoded.frame)
        expected.frames += 1
        header = conversions.make_header(stamp, decoded.frame_id)
        bodies = [decoded.raws[body.body_id] for body in result.bodies]
        primary = conversions.select_primary_body(bodies, policy)
        for topic, point in conversions.point_messages(header, result.bodies[primary]).items():
            expected.points[topic].append((stamp, np.array(
                [point.point.x, point.point.y, point.point.z])))
        for body in result.bodies:
            message = conversions.skeleton_message(header, body, decoded.raws[body.body_id])
            expected.skeletons.append((stamp, body.body_id, skeleton_positions(message)))
            expected.methods.append((stamp, body.body_id, np.asarray(body.methods)))
    return expected


def skeleton_positions(msg: Skeleton) -> np.ndarray:
    return np.array([(j.position.x, j.position.y, j.position.z) for j in msg.joints])


def stamp_ns(msg: Any) -> int:
    return conversions.stamp_to_ns(msg.header.stamp)


def assert_points_match(client: Client, expected: Expected, stamps: Optional[set[int]] = None,
                        tolerance_m: float = 1e-9) -> None:
    """Exactly the expected points, one per frame and side, with stamps and frame_id."""
    for topic in POINT_TOPICS:
        got = [(stamp_ns(msg), msg) for msg in client.received[topic]
               if stamps is None or stamp_ns(msg) in stamps]
        want = expected.points[topic]
        assert [stamp for stamp, _ in got] == [stamp for stamp, _ in want], topic
        for (_, msg), (_, position) in zip(got, want):
            assert msg.header.frame_id == FRAME_ID
            point = np.array([msg.point.x, msg.point.y, msg.point.z])
            np.testing.assert_allclose(point, position, atol=tolerance_m, err_msg=topic)


def benchmark(n_frames: int = 90, bodies: int = 2, rate_hz: float = 30.0,
              gap_s: float = 0.0) -> None:
    """Print the node's end-to-end latency at ``rate_hz`` (run: python test/node_harness.py).

    ``gap_s`` spaces the large images of a frame (see ``replay``); 0 sends them back to
    back, as a driver would.

    Latency is from publishing a frame's last skeleton to receiving its last corrected
    skeleton, over DDS between two processes, as a gesture node downstream would see it.
    """
    import tempfile
    offsets = (0.0, 0.9, -0.9)[:bodies]
    messages = sim_messages(n_frames, lateral_offsets_m=offsets, seed=21)
    frames = frames_of(messages)
    rclpy.init()
    with tempfile.TemporaryDirectory() as folder:
        node = NodeProcess(pathlib.Path(folder) / 'node.log', '-p', 'diagnostics_window_s:=600.0')
        client = Client('benchmark_client', node, outputs=('skeleton_corrected', '/diagnostics'))
        try:
            assert client.wait_for_discovery(), node.output()
            sent_at: dict[int, float] = {}
            done_at: dict[int, float] = {}
            client.node.create_subscription(
                Skeleton, 'skeleton_corrected', lambda msg: done_at.__setitem__(
                    stamp_ns(msg), time.monotonic()),
                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
            client.spin_for(1.0)  # let the node see the body index publisher
            start = time.monotonic()
            for index, frame in enumerate(frames):
                client.spin_until(lambda: time.monotonic() >= start + index / rate_hz, 1.0)
                for message in frame:
                    client.publish(message.topic, message.raw)
                    if gap_s and len(message.raw) > LARGE_MESSAGE_BYTES:
                        client.spin_for(gap_s)
                sent_at[frame[0].stamp_ns] = time.monotonic()
            client.spin_until(lambda: len(done_at) >= len(frames), 5.0)
            client.spin_for(1.2)
            latencies = np.array([done_at[s] - sent_at[s] for s in sent_at if s in done_at])
            values = client.diagnostics()
            print(f'{len(frames)} frames x {bodies} bodies at {rate_hz:.0f} Hz: '
                  f'{len(latencies)} frames out, {len(frames) - len(latencies)} missing')
            if latencies.size:
                p50, p99 = np.percentile(latencies[1:] if latencies.size > 1 else latencies,
                                         [50, 99]) * 1e3
                print(f'end-to-end latency (after the first frame) p50 {p50:.1f} ms, '
                      f'p99 {p99:.1f} ms')
            print(f'node: frames processed {values.get("frames processed")}, core time p50 '
                  f'{values.get("core time p50 (ms)")} ms, p99 {values.get("core time p99 (ms)")}'
                  f' ms; dropped: ' + ', '.join(f'{key[8:]} {value}' for key, value
                                               in values.items() if key.startswith('dropped ')))
        finally:
            client.destroy()
            node.interrupt()
            rclpy.try_shutdown()


if __name__ == '__main__':
    benchmark(bodies=int(sys.argv[1]) if len(sys.argv) > 1 else 2,
              gap_s=float(sys.argv[2]) if len(sys.argv) > 2 else 0.0)
