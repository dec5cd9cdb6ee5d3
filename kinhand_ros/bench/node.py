"""The node over real DDS: end-to-end latency, sustained and maximum rate, CPU use, memory.

The corrector runs in its own process (``kinhand_ros.evaluation.replay.start_node``), as a
user runs it. This process publishes pre-serialized frames (``bench.messages``) on the
contract's input topics, re-stamped for every frame, and subscribes to the outputs raw (only
the header stamp is read), so both sides of the measurement stay cheap. Latency is from just
before a frame's last skeleton is published to the receipt of each of its PointStamped
outputs (``latency``, taken in this process's callback; ``latency_dds`` is the same to the
moment this process's DDS layer received the output, before its executor dispatched it).
This process's receiving side stays lean (no parameter services, one wait for outputs that
arrived together) so that its own executor adds as little as it can to the figure. A frame
is lost when no ``skeleton_corrected`` with its stamp comes back.
"""

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Callable, Optional, Sequence

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from kinhand_ros.bench.frames import FRAME_PERIOD_NS, paper_frames
from kinhand_ros.bench.messages import TOPIC_TYPES, SerializedFrame, serialize_frame, stamp_of
from kinhand_ros.bench.stats import cpu_seconds, rss_bytes, summarize
from kinhand_ros.bench.transport import PROFILE_ENV, environment
from kinhand_ros.evaluation.replay import (PARAMS_FILE, input_publishers, message_class,
                                           start_node, stop_node)

POINT_TOPICS = ('hand_left', 'hand_right', 'wrist_left', 'wrist_right')
FRAME_TOPIC = 'skeleton_corrected'
# A new stamp base per run keeps every run's stamps ahead of the previous one's.
START_STAMP_NS = 1_800_000_000_000_000_000


class NodeHarness:
    """A corrector node in its own process, with publishers and raw output subscriptions.

    Use as a context manager; ``publish`` sends one frame, ``outputs`` and ``latency_s``
    collect what came back.
    """

    def __init__(self, ros_args: Sequence[str] = (), params_file=PARAMS_FILE,
                 connect_timeout_s: float = 30.0) -> None:
        """Prepare (not start) a node.

        Args:
            ros_args: extra node arguments after ``--ros-args``.
            params_file: the parameters YAML.
            connect_timeout_s: how long DDS discovery may take.
        """
        self.ros_args = tuple(ros_args)
        self.params_file = params_file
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
        self.process = start_node(self.ros_args, self.params_file)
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
              rate_hz: float) -> dict:
    """Publish ``count`` frames at ``rate_hz``, wait for the outputs, and summarize.

    Returns:
        ``rate_hz``; ``achieved_hz`` (the publishing rate reached); ``frames``; ``lost``
        (published frames without output); ``latency`` summary (ms) over every PointStamped,
        to its callback here; ``latency_dds`` the same to its DDS receive timestamp (before
        this process's executor dispatched it; system clock);
        ``node_cpu`` (node CPU seconds over wall seconds, 1.0 = one core busy) and
        ``bench_cpu`` (the same for this publishing process).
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
    return {'rate_hz': float(rate_hz), 'achieved_hz': achieved,
            'frames': count, 'lost': int(lost), 'latency': summarize(latency),
            'latency_dds': summarize(latency_dds),
            'node_cpu': float(node_cpu), 'bench_cpu': float(bench_cpu)}


def node_benchmark(frames: Sequence[SerializedFrame], warmup: int, sustained: int,
                   ladder: Sequence[float], step_frames: Callable[[float], int]) -> dict:
    """Latency at 30 Hz, then the rate ladder up to the first rate with a lost frame.

    Args:
        frames: a serialized clip, cycled.
        warmup: frames published at 30 Hz first (swing tables built, body count learned).
        sustained: frames of the 30 Hz measurement.
        ladder: rates above 30 Hz to try, ascending.
        step_frames: how many frames to publish at a given rate.

    Returns:
        ``at_30hz`` (a ``paced_run``), ``ladder`` (a ``paced_run`` per rate tried) and
        ``max_rate_hz``: the highest rate (30 Hz included) at which no frame was lost (0 when
        even 30 Hz lost frames), with ``max_rate_run`` its figures.
    """
    with NodeHarness() as harness:
        paced_run(harness, frames, warmup, 30.0)
        at_30 = paced_run(harness, frames, sustained, 30.0)
        runs = []
        best = at_30 if at_30['lost'] == 0 else None
        if best is not None:
            for rate in ladder:
                run = paced_run(harness, frames, step_frames(rate), rate)
                runs.append(run)
                if run['lost']:
                    break
                best = run
        diagnostics = dict(harness.diagnostics)
    return {'at_30hz': at_30, 'ladder': runs,
            'max_rate_hz': best['rate_hz'] if best else 0.0, 'max_rate_run': best,
            'node_core_time_p50_ms': _number(diagnostics.get('core time p50 (ms)'))}


def _number(text: Optional[str]) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return float('nan')


def _table_entries(diagnostics: dict[str, str]) -> int:
    sizes = [int(value) for key, value in diagnostics.items()
             if key.startswith('swing table') and value.isdigit()]
    return max(sizes) if sizes else 0


def memory_benchmark(frames: Sequence[SerializedFrame], checkpoints: Sequence[int],
                     window: int = 2, frame_timeout_s: float = 1.0) -> dict:
    """The node's RSS after each checkpoint's number of frames, fed as fast as it keeps up.

    At most ``window`` frames are in flight: the next is published once an earlier one came
    back (or after ``frame_timeout_s``), so nothing is lost to a full queue.

    Returns:
        ``rss_mib``: checkpoint (as a string) -> RSS in MiB; ``table_entries``: checkpoint ->
        the largest swing table the node reported on /diagnostics; ``first`` and ``last``
        checkpoints, ``growth_mib`` and ``growth_percent`` from first to last; ``lost``
        frames; ``rate_hz`` reached.
    """
    checkpoints = sorted(set(int(c) for c in checkpoints))
    rss, tables = {}, {}
    lost = 0
    with NodeHarness() as harness:
        outstanding: list[int] = []
        started = time.monotonic()
        for index in range(checkpoints[-1]):
            if len(outstanding) >= window:
                oldest = outstanding[0]
                harness.spin(time.monotonic() + frame_timeout_s,
                             lambda: oldest in harness.completed)
                outstanding = [s for s in outstanding if s not in harness.completed]
                if len(outstanding) >= window:
                    outstanding.pop(0)
                    lost += 1
            outstanding.append(harness.publish(frames[index % len(frames)]))
            harness.spin(time.monotonic())
            if index + 1 in checkpoints:
                harness.spin(time.monotonic() + frame_timeout_s,
                             lambda: all(s in harness.completed for s in outstanding))
                lost += sum(s not in harness.completed for s in outstanding)
                outstanding = []
                harness.alive()
                rss[str(index + 1)] = rss_bytes(harness.pid) / 2**20
                tables[str(index + 1)] = _table_entries(harness.diagnostics)
                # Keep the bookkeeping of this process small over a long run.
                harness.publish_time.clear()
                harness.publish_system_ns.clear()
                harness.latency_s.clear()
                harness.dds_latency_s.clear()
                harness.completed.clear()
        elapsed = time.monotonic() - started
    first, last = str(checkpoints[0]), str(checkpoints[-1])
    return {'rss_mib': rss, 'table_entries': tables, 'first': int(first), 'last': int(last),
            'growth_mib': rss[last] - rss[first],
            'growth_percent': 100.0 * (rss[last] - rss[first]) / rss[first],
            'lost': int(lost), 'rate_hz': checkpoints[-1] / elapsed}


def run_child(arguments: Sequence[str], profile, timeout_s: float = 1800.0) -> dict:
    """Run this module's command line in a child process with the Fast DDS ``profile``.

    Fast DDS reads its profile once per process, so each transport gets its own process.

    Args:
        arguments: command-line arguments of ``python -m kinhand_ros.bench.node``
            (without ``--out``).
        profile: a Fast DDS XML profile path, or None for the defaults.
        timeout_s: the child is killed after this long.

    Returns:
        The figures the child wrote; ``{'error': ...}`` when it failed.
    """
    with tempfile.TemporaryDirectory(prefix='kinhand_bench_') as directory:
        out = Path(directory) / 'node.json'
        command = [sys.executable, '-m', 'kinhand_ros.bench.node', *arguments, '--out',
                   str(out)]
        try:
            done = subprocess.run(command, env=environment(profile), capture_output=True,
                                  text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return {'error': f'timed out after {timeout_s:.0f} s'}
        if done.returncode != 0 or not out.is_file():
            return {'error': f'exit code {done.returncode}: {done.stderr[-2000:]}'}
        return json.loads(out.read_text())


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line of the child process: run the node benchmarks, write JSON to ``--out``."""
    parser = argparse.ArgumentParser(description='node benchmarks (run by kinhand_ros.bench)')
    parser.add_argument('--frames', type=int, default=300, help='rendered clip length')
    parser.add_argument('--warmup', type=int, default=60)
    parser.add_argument('--sustained', type=int, default=300, help='frames at 30 Hz')
    parser.add_argument('--ladder', default='', help='rates above 30 Hz, comma-separated')
    parser.add_argument('--step-s', type=float, default=3.0, help='seconds per ladder step')
    parser.add_argument('--min-step-frames', type=int, default=60)
    parser.add_argument('--memory', default='', help='RSS checkpoints in frames, e.g. '
                        '1000,10000; empty skips the memory run')
    parser.add_argument('--out', type=Path, required=True)
    args = parser.parse_args(argv)
    clip = [serialize_frame(frame) for frame in paper_frames(args.frames)]
    # The clip and the rendering live to the end: out of the cyclic collector's full
    # passes, which would otherwise stall a receipt now and then.
    gc.freeze()
    ladder = [float(rate) for rate in args.ladder.split(',') if rate]
    figures = {'transport': os.environ.get(PROFILE_ENV) and 'large_shm' or 'default'}
    figures['latency'] = node_benchmark(
        clip, args.warmup, args.sustained, ladder,
        lambda rate: max(args.min_step_frames, int(round(rate * args.step_s))))
    if args.memory:
        figures['memory'] = memory_benchmark(clip, [int(c) for c in args.memory.split(',')])
    args.out.write_text(json.dumps(figures))
    return 0


if __name__ == '__main__':
    sys.exit(main())
