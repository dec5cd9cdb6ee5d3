"""The soak's two sides: its clip, the corrector in its own process, and the driver that
publishes the clip and records what the node sends back (``kinhand_ros.bench.soak``)."""

import collections
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from kinhand_ros.bench.messages import TOPIC_TYPES, SerializedFrame, serialize_frame, stamp_of
from kinhand_ros.evaluation.replay import input_publishers, message_class
from kinhand_ros.sim import SceneConfig
from kinhand_ros.sim.bag import cached_scene, read_frames

REPO = Path(__file__).resolve().parents[2]
# People side by side, standing 2.4-2.8 m from the camera (so they stay in view for ever).
LATERAL_OFFSETS_M = (-0.55, 0.6, 0.0, -1.2)
# The clip is two swing periods long (the default period is 1.2 s), so it loops seamlessly.
CLIP_FRAMES = 72


def soak_scene(bodies: int, seed: int = 21) -> SceneConfig:
    """A scene of ``bodies`` people standing side by side, swinging both arms."""
    if not 1 <= bodies <= len(LATERAL_OFFSETS_M):
        raise ValueError(f'bodies must be 1-{len(LATERAL_OFFSETS_M)}, got {bodies}')
    return SceneConfig(seed=seed, n_frames=CLIP_FRAMES, lateral_offsets_m=LATERAL_OFFSETS_M[
        :bodies], start_distance_m=2.4, min_distance_m=2.4, walking_speed_mps=0.0,
        warmup_s=0.0, height_m=1.75)


def render_clip(bodies: int) -> list[SerializedFrame]:
    """The clip every soak plays, serialized once; every frame holds ``bodies`` skeletons.

    It is rendered once into the simulator's fixture cache (``.cache/kinhand``) and read
    back from there afterwards.
    """
    path = cached_scene(soak_scene(bodies), f'soak{bodies}')
    clip = [serialize_frame(frame) for frame in read_frames(path)]
    counts = {sum(topic == 'skeleton' for topic, _ in frame.messages) for frame in clip}
    if counts != {bodies}:
        raise RuntimeError(f'the soak clip does not show {bodies} bodies in every frame: '
                           f'{sorted(counts)}')
    return clip


def start_node(log_path: Path, env: dict[str, str], namespace: str,
               ros_args: Sequence[str] = ()) -> subprocess.Popen:
    """Start the corrector in ``namespace`` in its own process, its output into ``log_path``.

    The node runs with its declared defaults (those of ``params/corrector.yaml``); a
    namespace of its own keeps it apart from any other corrector on the DDS domain.
    """
    command = [sys.executable, '-m', 'kinhand_ros.node', '--ros-args', '-r',
               f'__ns:={namespace}', *ros_args]
    log = open(log_path, 'w')
    try:
        return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, cwd=REPO,
                                env=dict(env, PYTHONUNBUFFERED='1'))
    finally:
        log.close()


def stop_node(process: subprocess.Popen, timeout_s: float = 20.0) -> int:
    """SIGINT, then SIGKILL when it hangs; return the exit code."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        return process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait(timeout=10)


class SoakDriver:
    """Publishes the clip on the input topics and records what the node sends back."""

    def __init__(self, bodies: int, namespace: str, connect_timeout_s: float = 40.0) -> None:
        self.bodies = bodies
        self.connect_timeout_s = connect_timeout_s
        self.status_name = f'{namespace}/corrector: hand correction'
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('kinhand_soak', namespace=namespace,
                                      context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.publishers = input_publishers(self.node, TOPIC_TYPES)
        self.outputs = self.node.create_subscription(
            message_class('kinhand_msgs/msg/Skeleton'), 'skeleton_corrected', self._on_output,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.publish_time: dict[int, float] = {}
        self.received: collections.Counter = collections.Counter()
        self.latency_s: list[float] = []
        self.diagnostics: dict[str, str] = {}
        self.diagnostics_count = 0
        self.table_sizes_max: dict[str, int] = {}
        self.core_ms_max = {'p50': float('nan'), 'p99': float('nan')}
        self.last_output = time.monotonic()

    def _on_output(self, raw: bytes) -> None:
        stamp = stamp_of(raw)
        self.received[stamp] += 1
        now = time.monotonic()
        self.last_output = now
        if self.received[stamp] == self.bodies and stamp in self.publish_time:
            self.latency_s.append(now - self.publish_time[stamp])

    def _on_diagnostics(self, message) -> None:
        for status in message.status:
            if status.name != self.status_name:
                continue  # another corrector on this domain
            values = {item.key: item.value for item in status.values}
            self.diagnostics = values
            self.diagnostics_count += 1
            for key, value in values.items():
                if key.startswith('swing table') and value.isdigit():
                    self.table_sizes_max[key] = max(self.table_sizes_max.get(key, 0),
                                                    int(value))
            for name in self.core_ms_max:
                try:
                    value = float(values.get(f'core time {name} (ms)', 'nan'))
                except ValueError:
                    continue
                if np.isfinite(value):
                    self.core_ms_max[name] = np.nanmax([self.core_ms_max[name], value])

    def spin_until(self, deadline: float, condition=lambda: False) -> bool:
        """Handle callbacks until ``condition()`` holds or the monotonic ``deadline``."""
        while not condition():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(remaining, 0.005))
        return True

    def connect(self, process: subprocess.Popen) -> None:
        """Wait until every input has a subscriber and the outputs a publisher."""
        def connected() -> bool:
            if process.poll() is not None:
                raise RuntimeError(f'the corrector exited with {process.returncode}')
            return (all(p.get_subscription_count() > 0 for p in self.publishers.values())
                    and self.outputs.get_publisher_count() > 0)
        if not self.spin_until(time.monotonic() + self.connect_timeout_s, connected):
            raise RuntimeError('the corrector did not connect within '
                               f'{self.connect_timeout_s:.0f} s')
        # The node checks every 20 ms whether the body index has a publisher.
        self.spin_until(time.monotonic() + 0.5)

    def publish(self, frame: SerializedFrame, stamp_ns: int) -> None:
        """Publish one frame's messages with ``stamp_ns`` (skeletons last)."""
        messages = frame.stamped(stamp_ns)
        self.publish_time[stamp_ns] = time.monotonic()
        for topic, raw in messages:
            self.publishers[topic].publish(raw)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
