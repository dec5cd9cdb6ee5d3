"""A node under test in its own process, fed pre-serialized frames over real DDS.

The node (the corrector, or the benchmark's pass-through) runs in its own process
(``kinhand_ros.evaluation.replay.start_node``), as a user runs it. This process publishes
pre-serialized frames (``bench.messages``) on the contract's input topics, re-stamped for
every frame, and subscribes to the outputs raw (only the header stamp is read), so both
sides of the measurement stay cheap. Latency is from just before a frame's last skeleton is
published to the receipt of each of its PointStamped outputs (``latency``, taken in this
process's callback; ``latency_dds`` is the same to the moment this process's DDS layer
received the output, before its executor dispatched it). This process's receiving side stays
lean (no parameter services, one wait for outputs that arrived together) so that its own
executor adds as little as it can to the figure. A frame is lost when no
``skeleton_corrected`` with its stamp comes back.
"""

import time
from collections import defaultdict
from typing import Callable, Optional, Sequence

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from kinhand_ros.bench.frames import FRAME_PERIOD_NS
from kinhand_ros.bench.messages import TOPIC_TYPES, SerializedFrame, stamp_of
from kinhand_ros.bench.stats import cpu_seconds, summarize
from kinhand_ros.evaluation.replay import (PARAMS_FILE, input_publishers, message_class,
                                           start_node, stop_node)

POINT_TOPICS = ('hand_left', 'hand_right', 'wrist_left', 'wrist_right')
FRAME_TOPIC = 'skeleton_corrected'
# A new stamp base per run keeps every run's stamps ahead of the previous one's.
START_STAMP_NS = 1_800_000_000_000_000_000
CORRECTOR_MODULE = 'kinhand_ros.node'
PASSTHROUGH_MODULE = 'kinhand_ros.bench.passthrough'


class NodeHarness:
    """A node under test in its own process, with publishers and raw output subscriptions.

    Use as a context manager; ``publish`` sends one frame, ``outputs`` and ``latency_s``
    collect what came back.
    """

    def __init__(self, ros_args: Sequence[str] = (), params_file=PARAMS_FILE,
                 connect_timeout_s: float = 30.0, module: str = CORRECTOR_MODULE) -> None:
        """Prepare (not start) a node.

        Args:
            ros_args: extra node arguments after ``--ros-args``.
            params_file: the parameters YAML (None: none).
            connect_timeout_s: how long DDS discovery may take.
            module: the node's module (the corrector, or ``PASSTHROUGH_MODULE``).
        """
        self.ros_args = tuple(ros_args)
        self.params_file = params_file
        self.module = module
        self.connect_timeout_s = connect_timeout_s
        self.process = None
        self.context = None
        self.node = None
        self.executor = None
        self.publish_time: dict[int, float] = {}
        # The same instant on the system clock, which DDS receive timestamps are on.
        self.publish_system_ns: dict[int, int] = {}
        self.completed: dict[int, float] = {}
        self.latency_s: dict[int, list[float]] = defaultdict(list)
        self.dds_latency_s: dict[int, list[float]] = defaultdict(list)
        self.diagnostics: dict[str, str] = {}
        self.last_output = time.monotonic()
        self.node_stderr = ''
        self.node_returncode: Optional[int] = None
        self._next_stamp_ns = START_STAMP_NS
        self._callbacks = 0

    def __enter__(self) -> 'NodeHarness':
        self.process = start_node(self.ros_args, self.params_file, self.module)
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        try:
            self._connect()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc_info) -> None:
        if self.executor is not None:
            self.executor.shutdown()
            self.executor = None
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
        if self.context is not None:
            rclpy.shutdown(context=self.context)
            self.context = None
        if self.process is not None:
            self.node_returncode, stderr = stop_node(self.process)
            self.node_stderr = stderr[-4000:]

    def _connect(self) -> None:
        # No parameter services: fewer entities in every wait of this process's executor,
        # whose time would otherwise count into each received output's latency.
        self.node = rclpy.create_node('kinhand_bench', context=self.context,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.publishers = input_publishers(self.node, TOPIC_TYPES)
        point_class = message_class('geometry_msgs/msg/PointStamped')
        self.subscriptions = [
            self.node.create_subscription(point_class, topic, self._on_point, reliable,
                                          raw=True) for topic in POINT_TOPICS]
        self.subscriptions.append(self.node.create_subscription(
            message_class('kinhand_msgs/msg/Skeleton'), FRAME_TOPIC, self._on_frame, reliable,
            raw=True))
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      reliable)
        deadline = time.monotonic() + self.connect_timeout_s
        if not self.spin(deadline, self._connected):
            raise RuntimeError(f'the corrector node did not connect within '
                               f'{self.connect_timeout_s:.0f} s (exit code {self.process.poll()})')
        # The node checks once per poll period whether the body index has a publisher.
        self.spin(time.monotonic() + 0.3)

    def _connected(self) -> bool:
        if self.process.poll() is not None:
            raise RuntimeError(f'the corrector node exited with {self.process.returncode}')
        return (all(pub.get_subscription_count() > 0 for pub in self.publishers.values())
                and all(sub.get_publisher_count() > 0 for sub in self.subscriptions))

    def _on_point(self, raw: bytes, info: dict) -> None:
        received = time.monotonic()
        self._callbacks += 1
        stamp = stamp_of(raw)
        published = self.publish_time.get(stamp)
        if published is not None:
            self.latency_s[stamp].append(received - published)
            self.dds_latency_s[stamp].append(
                (info['received_timestamp'] - self.publish_system_ns[stamp]) / 1e9)
        self.last_output = received

    def _on_frame(self, raw: bytes) -> None:
        received = time.monotonic()
        self._callbacks += 1
        self.completed.setdefault(stamp_of(raw), received)
        self.last_output = received

    def _on_diagnostics(self, message: DiagnosticArray) -> None:
        self._callbacks += 1
        for status in message.status:
            self.diagnostics = {item.key: item.value for item in status.values}

    def subscription_reliability(self, topic: str, node_name: Optional[str] = None,
                                 timeout_s: float = 5.0) -> dict[str, str]:
        """Every subscription to ``topic`` on the domain: node name -> its reliability.

        With ``node_name``, first spins (at most ``timeout_s``) until that node's
        subscription is on the graph: node names reach the graph after the endpoints have
        matched, so right after connecting they may not be there yet.
        """
        def graph() -> dict[str, str]:
            return {info.node_name: info.qos_profile.reliability.name.lower()
                    for info in self.node.get_subscriptions_info_by_topic(topic)}
        if node_name is not None:
            self.spin(time.monotonic() + timeout_s, lambda: node_name in graph())
        return graph()

    @property
    def pid(self) -> int:
        """The node's process id."""
        return self.process.pid

    def publish(self, frame: SerializedFrame) -> int:
        """Publish one frame with the next stamp; return the stamp."""
        stamp_ns = self._next_stamp_ns
        self._next_stamp_ns += FRAME_PERIOD_NS
        messages = frame.stamped(stamp_ns)
        for index, (topic, raw) in enumerate(messages):
            if index == len(messages) - 1:
                self.publish_system_ns[stamp_ns] = time.time_ns()
                self.publish_time[stamp_ns] = time.monotonic()
            self.publishers[topic].publish(raw)
        return stamp_ns

    def spin(self, deadline: float, condition: Callable[[], bool] = lambda: False) -> bool:
        """Handle callbacks until ``condition()`` holds or the monotonic ``deadline`` passes.

        Returns:
            True when the condition held.
        """
        while not condition():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(remaining, 0.05))
            self._handle_ready(condition)
        return True

    def _handle_ready(self, condition: Callable[[], bool]) -> None:
        # rclpy starts a new wait whenever spin_once's timeout changes, so the outputs that
        # arrived together would each wait for a wait set of their own; a zero timeout
        # handles them from one wait.
        while not condition():
            handled = self._callbacks
            self.executor.spin_once(timeout_sec=0)
            if self._callbacks == handled:
                return

    def drain(self, quiet_s: float = 0.5, limit_s: float = 10.0) -> None:
        """Handle callbacks until no output came for ``quiet_s`` (at most ``limit_s``)."""
        self.last_output = time.monotonic()
        self.spin(time.monotonic() + limit_s,
                  lambda: time.monotonic() - self.last_output > quiet_s)

    def alive(self) -> None:
        """Raise RuntimeError when the node process has exited."""
        if self.process.poll() is not None:
            stderr = self.process.stderr.read()[-2000:] if self.process.stderr else ''
            raise RuntimeError(
                f'the corrector node exited with {self.process.returncode}: {stderr}')


def paced_run(harness: NodeHarness, frames: Sequence[SerializedFrame], count: int,
              rate_hz: float, keep_samples: bool = False) -> dict:
    """Publish ``count`` frames at ``rate_hz``, wait for the outputs, and summarize.

    Returns:
        ``rate_hz``; ``achieved_hz`` (the publishing rate reached); ``frames``; ``lost``
        (published frames without output); ``latency`` summary (ms) over every PointStamped,
        to its callback here; ``latency_dds`` the same to its DDS receive timestamp (before
        this process's executor dispatched it; system clock);
        ``node_cpu`` (node CPU seconds over wall seconds, 1.0 = one core busy) and
        ``bench_cpu`` (the same for this publishing process); with ``keep_samples``, also
        ``latency_samples_s`` and ``latency_dds_samples_s`` (the latencies in seconds).
    """
    stamps = []
    period = 1.0 / rate_hz
    cpu_node, cpu_bench = cpu_seconds(harness.pid), time.process_time()
    started = time.monotonic()
    for index in range(count):
        harness.spin(started + index * period)
        stamps.append(harness.publish(frames[index % len(frames)]))
        harness.alive()
    published_s = time.monotonic() - started
    harness.last_output = time.monotonic()
    harness.spin(time.monotonic() + 10.0,
                 lambda: all(stamp in harness.completed for stamp in stamps)
                 or time.monotonic() - harness.last_output > 0.5)
    done = max([harness.completed.get(stamp, started) for stamp in stamps] + [started])
    wall = max(done, started + published_s) - started
    node_cpu = (cpu_seconds(harness.pid) - cpu_node) / wall
    bench_cpu = (time.process_time() - cpu_bench) / wall
    latency = [value for stamp in stamps for value in harness.latency_s.get(stamp, [])]
    latency_dds = [value for stamp in stamps for value in harness.dds_latency_s.get(stamp, [])]
    lost = sum(stamp not in harness.completed for stamp in stamps)
    harness.drain(0.3)
    achieved = (count - 1) / published_s if count > 1 and published_s > 0 else float(rate_hz)
    figures = {'rate_hz': float(rate_hz), 'achieved_hz': achieved,
               'frames': count, 'lost': int(lost), 'latency': summarize(latency),
               'latency_dds': summarize(latency_dds),
               'node_cpu': float(node_cpu), 'bench_cpu': float(bench_cpu)}
    if keep_samples:
        figures.update(latency_samples_s=latency, latency_dds_samples_s=latency_dds)
    return figures
