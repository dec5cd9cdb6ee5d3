"""Where the corrector's latency goes, stage by stage, against the pass-through's.

    python -m kinhand_ros.bench.stages [--distances 1,4] [--frames 150] [--rounds 2]
                                       [--replay-core]

The corrector and the pass-through node run as in the node-share benchmark (``bench.share``:
the same clip of one person standing, 30 Hz, alternating rounds, the shipped Fast DDS
profile), each with the stage clocks of ``bench.stage_probe``. Each frame's latency, from
just before its last skeleton is published to the receipt of its last point here, is cut
at these boundaries (a node without one, the pass-through without a core, skips it):

- ``input``: the node's first input callback of the frame starts (DDS delivery, the wake-up);
- ``complete``: the synchronizer released the frame (every input callback, decoding included);
- ``core_start`` / ``core_end``: ``HandCorrector.process`` (frame assembly before it);
- ``points``: the last of the four points was published;
- ``delivered``: the last point's callback ran in this process.

Each stage is timed in wall time and, inside the node, in the node's CPU time; ``after``
(the last point to the end of the frame's processing) is off the measured path. The
collections counted inside frames include those the probe's own records bring on (about 16 in
300 frames; the node alone had 3 young ones in 600 frames, fed in-process). With
``--replay-core`` a third node runs in the same rounds: the corrector with its core's results
replayed (``stage_probe``), whose latency against the pass-through's is the node's own share
without the core's.
"""

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from kinhand_ros.bench import stage_probe
from kinhand_ros.bench.frames import LOOP_FRAMES, standing_frames
from kinhand_ros.bench.harness import NodeHarness, paced_run
from kinhand_ros.bench.messages import SerializedFrame, serialize_frame
from kinhand_ros.bench.node import SHARE_CAMERA
from kinhand_ros.bench.transport import PROFILE_ENV, large_shm_profile, stay_private

RATE_HZ = 30.0
BOUNDARIES = ('published', 'input', 'complete', 'core_start', 'core_end', 'points',
              'delivered')
NODES = ('corrector', 'passthrough')
# The corrector with its core's results replayed (``bench.stage_probe``): the node less the core.
REPLAYED = 'replayed'


def frame_stages(stages: dict[str, Sequence[int]], published_ns: int,
                 latencies_s: Sequence[float]) -> Optional[dict[str, tuple[float, float]]]:
    """One frame's stages: the boundary ending each -> (wall ms, node CPU ms or NaN).

    Args:
        stages: the probe's records of the frame (stage -> [monotonic ns, thread CPU ns]).
        published_ns: when its last skeleton was published (monotonic ns).
        latencies_s: the latencies of its points as received.

    Returns:
        None when the frame lacks its input, release, points or receipt.
    """
    inputs = [stages[f'{kind}_callback'] for kind in stage_probe.INPUTS
              if f'{kind}_callback' in stages]
    if not inputs or 'complete' not in stages or 'points' not in stages or not latencies_s:
        return None
    nan = float('nan')
    times = {'published': (published_ns, nan), 'input': tuple(min(inputs)),
             'complete': tuple(stages['complete']), 'points': tuple(stages['points']),
             'delivered': (published_ns + int(max(latencies_s) * 1e9), nan)}
    for name in ('core_start', 'core_end'):
        if name in stages:
            times[name] = tuple(stages[name])
    present = [name for name in BOUNDARIES if name in times]
    result = {}
    for before, after in zip(present, present[1:]):
        (wall_a, cpu_a), (wall_b, cpu_b) = times[before], times[after]
        result[after] = ((wall_b - wall_a) / 1e6, (cpu_b - cpu_a) / 1e6)
    if 'done' in stages:
        (wall_a, cpu_a), (wall_b, cpu_b) = times['points'], stages['done']
        result['after'] = ((wall_b - wall_a) / 1e6, (cpu_b - cpu_a) / 1e6)
    return result


def summarize_stages(frames: Sequence[dict[str, tuple[float, float]]]) -> dict[str, dict]:
    """Per stage: p50 / p90 / p99 of wall time and the median CPU time (ms), and ``n``."""
    summary = {}
    for name in [*BOUNDARIES[1:], 'after']:
        walls = np.array([frame[name][0] for frame in frames if name in frame])
        cpus = np.array([frame[name][1] for frame in frames if name in frame])
        if walls.size:
            cpus = cpus[np.isfinite(cpus)]
            summary[name] = {'p50_ms': float(np.median(walls)),
                             'p90_ms': float(np.percentile(walls, 90)),
                             'p99_ms': float(np.percentile(walls, 99)),
                             'cpu_p50_ms': float(np.median(cpus)) if cpus.size else None,
                             'n': int(walls.size)}
    return summary


def _set_environment(values: dict[str, Optional[str]]) -> None:
    for name, value in values.items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value


def _run(node: str, clip: Sequence[SerializedFrame], warmup: int, count: int,
         directory: Path) -> tuple[list[dict], list[float], int]:
    out = directory / f'{node}.json'
    probe = {stage_probe.OUT_ENV: str(out),
             stage_probe.NODE_ENV: 'corrector' if node == REPLAYED else node,
             stage_probe.REPLAY_ENV: '1' if node == REPLAYED else None}
    saved = {name: os.environ.get(name) for name in probe}
    params = {'params_file': None} if node == 'passthrough' else {}
    try:
        _set_environment(probe)  # the node's process inherits this one's environment
        with NodeHarness(module='kinhand_ros.bench.stage_probe', **params) as harness:
            paced_run(harness, clip, warmup, RATE_HZ)
            harness.publish_time.clear()
            run = paced_run(harness, clip, count, RATE_HZ, keep_samples=True)
            published = dict(harness.publish_time)
            latencies = {stamp: list(harness.latency_s.get(stamp, [])) for stamp in published}
    finally:
        _set_environment(saved)
    records = json.loads(out.read_text())
    frames = [frame_stages(records['frames'].get(str(stamp), {}), int(at * 1e9),
                           latencies[stamp]) for stamp, at in published.items()]
    collections = sum(1 for *_, stamp in records['collections'] if stamp in published)
    return [f for f in frames if f is not None], run['latency_samples_s'], collections


def measure(clips: dict[str, Sequence[SerializedFrame]], warmup: int, count: int,
            rounds: int, nodes: Sequence[str] = NODES) -> dict:
    """The ``nodes``' stages for each clip, in rounds of ``count`` frames each (the order of
    the nodes reversed every other round).

    Returns:
        clip name -> node -> ``stages`` (``summarize_stages``), ``latency_p50_ms`` and
        ``latency_p99_ms`` (every point, as the share counts them), ``frames`` timed and
        ``collections`` (cyclic garbage collections inside a timed frame).
    """
    results: dict = {}
    with tempfile.TemporaryDirectory(prefix='kinhand_stages_') as directory:
        for name, clip in clips.items():
            pooled = {node: ([], [], 0) for node in nodes}
            for index in range(rounds):
                for node in (nodes if index % 2 == 0 else nodes[::-1]):
                    frames, samples, collections = _run(node, clip, warmup, count,
                                                        Path(directory))
                    done, latency, gcs = pooled[node]
                    pooled[node] = (done + frames, latency + samples, gcs + collections)
            results[name] = {node: {
                'stages': summarize_stages(frames), 'frames': len(frames),
                'latency_p50_ms': float(np.median(latency) * 1e3),
                'latency_p99_ms': float(np.percentile(latency, 99) * 1e3),
                'collections': gcs} for node, (frames, latency, gcs) in pooled.items()}
    return results


def markdown(results: dict) -> str:
    """The stage table of each clip: wall p50 / p90 / p99 (node CPU p50) per node."""
    lines = []
    for name, nodes in results.items():
        lines += [f'\n1 body at {name} m, wall p50 / p90 / p99 (node CPU p50), ms: stage | '
                  + ' | '.join(nodes), '|---' * (len(nodes) + 1) + '|']
        for stage in [*BOUNDARIES[1:], 'after']:
            cells = []
            for node in nodes:
                item = nodes[node]['stages'].get(stage)
                cpu = item and item['cpu_p50_ms']
                cells.append('-' if item is None else
                             f'{item["p50_ms"]:.2f} / {item["p90_ms"]:.2f} / '
                             f'{item["p99_ms"]:.2f}' + (f' ({cpu:.2f})' if cpu else ''))
            lines.append(f'| {stage} | ' + ' | '.join(cells) + ' |')
        lines.append('| end to end, every point: p50 / p99 | ' + ' | '.join(
            f'{nodes[node]["latency_p50_ms"]:.2f} / {nodes[node]["latency_p99_ms"]:.2f} '
            f'({nodes[node]["frames"]} frames, {nodes[node]["collections"]} collections)'
            for node in nodes) + ' |')
        for node in nodes:
            if node != 'passthrough' and 'passthrough' in nodes:
                ratio = nodes[node]['latency_p99_ms'] / nodes['passthrough']['latency_p99_ms']
                lines.append(f'| {node} p99 / pass-through p99 | {ratio:.2f}x |')
    return '\n'.join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line: measure, print the tables, optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--distances', default='1,4', help='metres, comma-separated')
    parser.add_argument('--warmup', type=int, default=60)
    parser.add_argument('--frames', type=int, default=150, help='timed frames per round')
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--replay-core', action='store_true',
                        help='also run the corrector with its core\'s results replayed')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args(argv)
    # Before the first DDS participant: Fast DDS reads its profile once per process.
    os.environ.setdefault(PROFILE_ENV, str(large_shm_profile()))
    stay_private()
    clips = {f'{float(d):g}': [serialize_frame(frame) for frame in standing_frames(
        float(d), SHARE_CAMERA, LOOP_FRAMES)] for d in args.distances.split(',') if d}
    nodes = (*NODES, REPLAYED) if args.replay_core else NODES
    results = measure(clips, args.warmup, args.frames, args.rounds, nodes)
    print(markdown(results))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
