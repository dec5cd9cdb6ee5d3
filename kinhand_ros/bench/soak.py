"""The soak: the corrector node fed at 30 Hz with 2 bodies for 10 minutes, over real DDS.

    python -m kinhand_ros.bench.soak [--minutes 10] [--bodies 2] [--json out/soak.json]

The node runs in its own process (as a user runs it, its log in a file beside the JSON).
This process publishes a pre-rendered clip of people standing and swinging their arms,
played again and again with stamps that keep advancing, at a fixed rate on the contract's
input topics, and listens to ``skeleton_corrected`` and ``/diagnostics``. It reports:

- frames lost: published frames for which some body got no ``skeleton_corrected`` (the
  contract: nothing is skipped while the node keeps up), and whether the node kept up
  (this publisher on schedule, the node's median core time within the frame period, and
  no answered frame as late as the input queue lasts, 5 frames);
- the node's RSS over time (flat: the growth after the warm-up, and its slope);
- the swing-table sizes the node reports (bounded: at most 2 x ``swing_table_bins`` per
  arm, and no more tables than bodies x 2);
- latency from a frame's last input to its corrected skeleton.

Fast DDS's default shared-memory segment (512 KB) is smaller than a depth image plus its
body index, and best-effort readers then lose frames (see ``kinhand_ros.bench.transport``);
the soak therefore runs both processes with the 16 MB segment profile, as a deployment
beside a Kinect should (``--default-transport`` measures the defaults instead).

The exit code is 0 when the soak passed (no frame lost, RSS flat, tables bounded, node
alive without a traceback), 1 otherwise.
"""

import argparse
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from kinhand_ros.bench.soak_driver import SoakDriver, render_clip, start_node, stop_node
from kinhand_ros.bench.stats import cpu_seconds, rss_bytes
from kinhand_ros.bench.transport import PROFILE_ENV, large_shm_profile
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.node_config import NodeConfig

# The soak's stamps start here; a new run's stamps never go back behind an older run's.
START_STAMP_NS = 1_900_000_000_000_000_000
# RSS growth after the warm-up that still counts as flat (allocator noise, DDS pools).
RSS_GROWTH_LIMIT_MIB = 25.0


@dataclass
class SoakResult:
    """The soak's figures (all times in seconds unless the name says otherwise)."""

    duration_s: float
    rate_hz: float
    bodies: int
    transport: str
    burst: int = 1
    frames_published: int = 0
    frames_lost: int = 0
    lost_stamps: list[int] = field(default_factory=list)
    achieved_hz: float = 0.0
    publisher_max_lateness_ms: float = 0.0
    latency_p50_ms: float = float('nan')
    latency_p99_ms: float = float('nan')
    latency_max_ms: float = float('nan')
    core_time_p50_ms_max: float = float('nan')
    core_time_p99_ms_max: float = float('nan')
    node_cpu: float = float('nan')
    kept_up: bool = False
    rss_mib: list[tuple[float, float]] = field(default_factory=list)
    rss_baseline_mib: float = float('nan')
    rss_final_mib: float = float('nan')
    rss_growth_mib: float = float('nan')
    rss_slope_mib_per_min: float = float('nan')
    table_sizes_max: dict[str, int] = field(default_factory=dict)
    table_entry_bound: int = 0
    tables_bounded: bool = False
    node_dropped: dict[str, int] = field(default_factory=dict)
    node_alive: bool = False
    node_exit_code: Optional[int] = None
    node_traceback: bool = False
    node_log: str = ''
    load_average: list[float] = field(default_factory=list)
    passed: bool = False

    def to_dict(self) -> dict:
        """The figures as JSON-ready values."""
        values = asdict(self)
        values['rss_mib'] = [list(sample) for sample in self.rss_mib]
        return values


def _rss_figures(samples: list[tuple[float, float]], warmup_s: float) -> tuple[float, ...]:
    """RSS figures of the samples after the warm-up: baseline (median of their first fifth),
    final (median of their last fifth), growth, and slope (MiB/min, least squares)."""
    after = [(t, mib) for t, mib in samples if t >= warmup_s] or samples
    if not after:
        return (float('nan'),) * 4
    times = np.array([t for t, _ in after])
    values = np.array([mib for _, mib in after])
    window = max(1, len(after) // 5)
    baseline = float(np.median(values[:window]))
    final = float(np.median(values[-window:]))
    slope = float(np.polyfit(times, values, 1)[0] * 60.0) if len(after) >= 3 and np.ptp(
        times) > 0 else 0.0
    return baseline, final, final - baseline, slope


def _environment(large_shm: bool) -> dict[str, str]:
    """This process's environment with the soak's transport, set for this process too."""
    env = dict(os.environ)
    env.pop('FASTDDS_DEFAULT_PROFILES_FILE', None)
    if large_shm:
        env[PROFILE_ENV] = str(large_shm_profile())
    else:
        env.pop(PROFILE_ENV, None)
    # Fast DDS reads its profile when this process's first participant is made: set it now.
    os.environ.clear()
    os.environ.update(env)
    return env


def _publish(driver: SoakDriver, process, clip: list, result: SoakResult,
             sample_period_s: float, progress: bool) -> list[int]:
    """Publish the run's frames on schedule, sampling the node's RSS; return the stamps."""
    period = 1.0 / result.rate_hz
    total = int(round(result.duration_s * result.rate_hz))
    stamps: list[int] = []
    lateness = 0.0
    started = time.monotonic()
    next_sample = 0.0
    for index in range(total):
        due = started + (index - index % result.burst) * period
        driver.spin_until(due)
        lateness = max(lateness, time.monotonic() - due)
        stamp = START_STAMP_NS + index * 33_333_333
        driver.publish(clip[index % len(clip)], stamp)
        stamps.append(stamp)
        elapsed = time.monotonic() - started
        if elapsed >= next_sample:
            if process.poll() is not None:
                raise RuntimeError(f'the corrector exited with {process.returncode}')
            mib = rss_bytes(process.pid) / 2 ** 20
            result.rss_mib.append((round(elapsed, 2), round(mib, 2)))
            next_sample += sample_period_s
            if progress:
                answered = sum(driver.received[s] >= result.bodies for s in stamps[:-30])
                print(f'  {elapsed:7.1f} s  {index + 1:6d} frames  rss {mib:7.1f} MiB  '
                      f'unanswered (older than 1 s) {max(0, len(stamps) - 30) - answered}',
                      flush=True)
        # Keep this process's bookkeeping small: forget frames answered long ago.
        if index % 300 == 299:
            for old in stamps[:-300]:
                driver.publish_time.pop(old, None)
    published_s = time.monotonic() - started
    result.frames_published = total
    result.achieved_hz = (total - 1) / published_s if total > 1 else result.rate_hz
    result.publisher_max_lateness_ms = lateness * 1e3
    return stamps


def _finish(driver: SoakDriver, process, result: SoakResult, stamps: list[int],
            started: float, cpu_before: float) -> None:
    """Wait for the last outputs and one more diagnostics report; take the figures."""
    bodies = result.bodies
    driver.last_output = time.monotonic()
    # The last outputs: until all came (or none came for a second: those are lost).
    driver.spin_until(time.monotonic() + 10.0, lambda: (all(
        driver.received[s] >= bodies for s in stamps[-30:])
        and time.monotonic() - driver.last_output > 0.3)
        or time.monotonic() - driver.last_output > 1.0)
    wall = time.monotonic() - started
    result.node_cpu = (cpu_seconds(process.pid) - cpu_before) / wall
    reports = driver.diagnostics_count
    driver.spin_until(time.monotonic() + 3.0, lambda: driver.diagnostics_count > reports)
    result.rss_mib.append((round(time.monotonic() - started, 2),
                           round(rss_bytes(process.pid) / 2 ** 20, 2)))
    lost = [s for s in stamps if driver.received[s] < bodies]
    result.frames_lost = len(lost)
    result.lost_stamps = lost[:20]
    if driver.latency_s:
        latency = np.array(driver.latency_s) * 1e3
        result.latency_p50_ms = float(np.median(latency))
        result.latency_p99_ms = float(np.percentile(latency, 99))
        result.latency_max_ms = float(latency.max())
    result.core_time_p50_ms_max = float(driver.core_ms_max['p50'])
    result.core_time_p99_ms_max = float(driver.core_ms_max['p99'])
    result.table_sizes_max = dict(sorted(driver.table_sizes_max.items()))
    result.node_dropped = {key[len('dropped '):]: int(value)
                           for key, value in driver.diagnostics.items()
                           if key.startswith('dropped ') and value.isdigit()}
    result.node_alive = process.poll() is None


def _judge(result: SoakResult, warmup_s: float) -> None:
    """RSS figures, the tables' bound, whether the node kept up and whether the soak passed."""
    (result.rss_baseline_mib, result.rss_final_mib, result.rss_growth_mib,
     result.rss_slope_mib_per_min) = _rss_figures(result.rss_mib, warmup_s)
    result.table_entry_bound = 2 * CorrectorConfig().swing_table_bins
    result.tables_bounded = (len(result.table_sizes_max) <= 2 * result.bodies and all(
        size <= result.table_entry_bound for size in result.table_sizes_max.values()))
    # Kept up: this publisher stayed on schedule, the node's typical frame fits the period,
    # and no answered frame waited as long as the input queue lasts (5 frames by default):
    # a stall that long pushes frames out of the best-effort queue before the node sees them.
    period_ms = 1e3 / result.rate_hz
    queue_ms = NodeConfig().input_queue_depth * period_ms
    result.kept_up = bool(result.publisher_max_lateness_ms < period_ms * result.burst
                          and result.core_time_p50_ms_max < period_ms
                          and result.latency_max_ms < queue_ms)
    result.passed = bool(result.frames_lost == 0 and result.node_alive
                         and not result.node_traceback and result.tables_bounded
                         and result.rss_growth_mib <= RSS_GROWTH_LIMIT_MIB)


def run_soak(duration_s: float, bodies: int = 2, rate_hz: float = 30.0,
             out_dir: Path = Path('out/soak'), sample_period_s: float = 10.0,
             warmup_s: Optional[float] = None, large_shm: bool = True,
             ros_args: Sequence[str] = (), progress: bool = False,
             burst: int = 1) -> SoakResult:
    """Run the soak and return its figures (the node's log goes to ``out_dir/node.log``).

    Args:
        duration_s: how long frames are published.
        bodies: people in every frame (1-4).
        rate_hz: publishing rate.
        out_dir: where the node's log is written.
        sample_period_s: how often the node's RSS is sampled.
        warmup_s: RSS before this is not judged (default: 20% of the run, at most 60 s).
        large_shm: run both processes with the 16 MB shared-memory profile.
        ros_args: extra node arguments.
        progress: print a line per RSS sample.
        burst: frames published back to back, every ``burst`` periods (the same mean rate;
            a bag replay or a bridge that batches does this). 1 publishes evenly.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    warmup_s = min(60.0, 0.2 * duration_s) if warmup_s is None else warmup_s
    env = _environment(large_shm)
    result = SoakResult(duration_s, rate_hz, bodies, 'large_shm' if large_shm else 'default',
                        burst=burst)
    clip = render_clip(bodies)
    log_path = out_dir / 'node.log'
    namespace = f'/kinhand_soak_{os.getpid()}'
    process = start_node(log_path, env, namespace, ros_args)
    driver = None
    try:
        driver = SoakDriver(bodies, namespace)
        driver.connect(process)
        cpu_before = cpu_seconds(process.pid)
        started = time.monotonic()
        stamps = _publish(driver, process, clip, result, sample_period_s, progress)
        _finish(driver, process, result, stamps, started, cpu_before)
    finally:
        if driver is not None:
            driver.close()
        result.node_exit_code = stop_node(process)
    log = log_path.read_text(errors='replace')
    result.node_traceback = 'Traceback' in log
    result.node_log = str(log_path)
    result.load_average = [round(v, 2) for v in os.getloadavg()]
    _judge(result, warmup_s)
    return result


def print_report(result: SoakResult) -> None:
    """Print the soak's figures as a short table."""
    print(f'soak: {result.duration_s / 60:.1f} min at {result.rate_hz:.0f} Hz, '
          f'{result.bodies} bodies, transport {result.transport}'
          + (f', bursts of {result.burst} frames' if result.burst > 1 else ''))
    print(f'  frames published        {result.frames_published}')
    print(f'  frames lost             {result.frames_lost}')
    print(f'  node kept up            {result.kept_up} (core time p50 / p99, worst window '
          f'{result.core_time_p50_ms_max:.1f} / {result.core_time_p99_ms_max:.1f} ms; '
          f'publisher late by at most {result.publisher_max_lateness_ms:.1f} ms; achieved '
          f'{result.achieved_hz:.2f} Hz)')
    print(f'  latency p50 / p99 / max {result.latency_p50_ms:.1f} / {result.latency_p99_ms:.1f}'
          f' / {result.latency_max_ms:.1f} ms')
    print(f'  node CPU                {result.node_cpu:.2f} cores')
    print(f'  RSS baseline -> final   {result.rss_baseline_mib:.1f} -> '
          f'{result.rss_final_mib:.1f} MiB (growth {result.rss_growth_mib:+.1f} MiB, slope '
          f'{result.rss_slope_mib_per_min:+.2f} MiB/min)')
    print('  RSS over time (s: MiB)  ' + ', '.join(f'{t:.0f}: {mib:.0f}'
                                                 for t, mib in result.rss_mib))
    print(f'  swing tables (max)      {len(result.table_sizes_max)} tables, largest '
          f'{max(result.table_sizes_max.values(), default=0)} entries (bound '
          f'{result.table_entry_bound} per arm, {2 * result.bodies} tables)')
    print(f'  node drops              {result.node_dropped or "none"}')
    print(f'  node alive / traceback  {result.node_alive} / {result.node_traceback} '
          f'(log {result.node_log})')
    print(f'  load average            {result.load_average}')
    print('  PASSED' if result.passed else '  FAILED')


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the soak from the command line; exit code 0 when it passed."""
    parser = argparse.ArgumentParser(prog='python -m kinhand_ros.bench.soak',
                                     description='soak the corrector node over DDS (issue 7)')
    parser.add_argument('--minutes', type=float, default=10.0)
    parser.add_argument('--seconds', type=float, default=None,
                        help='duration in seconds (overrides --minutes)')
    parser.add_argument('--bodies', type=int, default=2)
    parser.add_argument('--rate', type=float, default=30.0, help='frames per second')
    parser.add_argument('--sample-s', type=float, default=None,
                        help='RSS sample period (default: 10 s, 1 s for short runs)')
    parser.add_argument('--out-dir', type=Path, default=Path('out/soak'))
    parser.add_argument('--json', type=Path, default=None,
                        help='where the figures are written (default OUT_DIR/soak.json)')
    parser.add_argument('--burst', type=int, default=1,
                        help='publish this many frames back to back (same mean rate)')
    parser.add_argument('--default-transport', action='store_true',
                        help='Fast DDS defaults instead of the 16 MB shared-memory profile')
    args = parser.parse_args(argv)
    duration = args.seconds if args.seconds is not None else args.minutes * 60.0
    sample = args.sample_s if args.sample_s is not None else (1.0 if duration < 120 else 10.0)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    result = run_soak(duration, args.bodies, args.rate, args.out_dir, sample,
                      large_shm=not args.default_transport, progress=True,
                      burst=max(1, args.burst))
    print_report(result)
    path = args.json or args.out_dir / 'soak.json'
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result.to_dict(), indent=1))
    print(f'figures written to {path}')
    return 0 if result.passed else 1


if __name__ == '__main__':
    sys.exit(main())
