"""The node over real DDS: latency, loss, sustained and maximum rate, CPU use, memory.

The measurements run on ``bench.harness`` (the node in its own process, fed pre-serialized
frames from this one). ``python -m kinhand_ros.bench.node`` is the child process the bench
starts once per Fast DDS transport (Fast DDS reads its profile once per process): it runs
the 30 Hz latency and loss, optionally the rate ladder and the memory run, the node's own
share of latency against the pass-through node, and the run with the reliable QoS override
(``bench.share``), and writes its figures as JSON.
"""

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Optional, Sequence

from kinhand_ros.bench.frames import LOOP_FRAMES, paper_frames, standing_frames
from kinhand_ros.bench.harness import NodeHarness, paced_run
from kinhand_ros.bench.messages import SerializedFrame, serialize_frame
from kinhand_ros.bench.share import reliable_override_benchmark, share_benchmark
from kinhand_ros.bench.stats import rss_bytes
from kinhand_ros.bench.transport import PROFILE_ENV, environment

# The camera of the node-share scenes (one person standing).
SHARE_CAMERA = 'kinect_v2'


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


def _arguments(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description='node benchmarks (run by kinhand_ros.bench)')
    parser.add_argument('--frames', type=int, default=300, help='rendered clip length')
    parser.add_argument('--warmup', type=int, default=60)
    parser.add_argument('--sustained', type=int, default=300, help='frames at 30 Hz')
    parser.add_argument('--ladder', default='', help='rates above 30 Hz, comma-separated')
    parser.add_argument('--step-s', type=float, default=3.0, help='seconds per ladder step')
    parser.add_argument('--min-step-frames', type=int, default=60)
    parser.add_argument('--memory', default='', help='RSS checkpoints in frames, e.g. '
                        '1000,10000; empty skips the memory run')
    parser.add_argument('--share', default='', help='distances (m) of the node-share runs '
                        'against the pass-through node, e.g. 1,4; empty skips them')
    parser.add_argument('--share-frames', type=int, default=LOOP_FRAMES,
                        help='rendered clip length of the node-share scenes')
    parser.add_argument('--share-rounds', type=int, default=4,
                        help='alternating rounds of each node in the node-share runs')
    parser.add_argument('--reliable-override', action='store_true',
                        help='also run the corrector with its inputs overridden to reliable')
    parser.add_argument('--out', type=Path, required=True)
    return parser.parse_args(argv)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line of the child process: run the node benchmarks, write JSON to ``--out``."""
    args = _arguments(argv)
    clip = [serialize_frame(frame) for frame in paper_frames(args.frames)]
    share_clips = {f'{float(d):g}': [serialize_frame(frame) for frame in standing_frames(
        float(d), SHARE_CAMERA, args.share_frames)] for d in args.share.split(',') if d}
    # The clips and the rendering live to the end: out of the cyclic collector's full
    # passes, which would otherwise stall a receipt now and then.
    gc.freeze()
    ladder = [float(rate) for rate in args.ladder.split(',') if rate]
    figures = {'transport': os.environ.get(PROFILE_ENV) and 'large_shm' or 'default'}
    figures['latency'] = node_benchmark(
        clip, args.warmup, args.sustained, ladder,
        lambda rate: max(args.min_step_frames, int(round(rate * args.step_s))))
    if args.reliable_override:
        figures['reliable_override'] = reliable_override_benchmark(clip, args.warmup,
                                                                   args.sustained)
    if share_clips:
        figures['share'] = share_benchmark(share_clips, args.warmup, args.sustained,
                                           args.share_rounds)
    if args.memory:
        figures['memory'] = memory_benchmark(clip, [int(c) for c in args.memory.split(',')])
    args.out.write_text(json.dumps(figures))
    return 0


if __name__ == '__main__':
    sys.exit(main())
