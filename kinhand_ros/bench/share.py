"""The node's own share of latency, and loss under a reliable QoS override, over real DDS.

The share: the corrector and the benchmark's pass-through node (``bench.passthrough``: the
same inputs, QoS, decoders and synchronizer, no core) each get the same clip at 30 Hz from the
same process, so over the same transport, in alternating rounds (corrector first in even
rounds, pass-through first in odd ones): load that drifts over the run falls on both alike.
Each node's figures pool its rounds' samples. The corrector's share is its end-to-end
p50 / p99 less the pass-through's.

The reliable override: the corrector started with a params file that sets
``qos_overrides./<topic>.subscription.reliability: reliable`` on its depth, body index and
skeleton inputs, fed by this process's reliable publishers. Whether the node applied it is
read back from the graph (``get_subscriptions_info_by_topic``): the figure says so when it
did not, instead of passing off a best-effort run as a reliable one.
"""

import sys
import tempfile
from pathlib import Path
from typing import Sequence

from kinhand_ros.bench.harness import PASSTHROUGH_MODULE, NodeHarness, paced_run
from kinhand_ros.bench.messages import SerializedFrame
from kinhand_ros.bench.stats import summarize

RATE_HZ = 30.0
# The corrector's inputs that a driver may publish reliably (camera info stays best effort:
# it repeats with every frame).
OVERRIDDEN_TOPICS = ('/depth/image_raw', '/body_index/image_raw', '/skeleton')
CORRECTOR_NODE = 'corrector'


_NODES = {'corrector': {}, 'passthrough': {'params_file': None, 'module': PASSTHROUGH_MODULE}}


def _run(clip: Sequence[SerializedFrame], warmup: int, sustained: int, **harness) -> dict:
    with NodeHarness(**harness) as running:
        paced_run(running, clip, warmup, RATE_HZ)
        return paced_run(running, clip, sustained, RATE_HZ, keep_samples=True)


def round_frames(sustained: int, rounds: int) -> list[int]:
    """The measured frames of each round: ``sustained`` split as evenly as it goes."""
    base, extra = divmod(sustained, max(1, rounds))
    counts = [base + (index < extra) for index in range(max(1, rounds))]
    return [count for count in counts if count > 0]


def pooled(runs: Sequence[dict]) -> dict:
    """One node's ``paced_run`` figures over its rounds, latency from the pooled samples."""
    frames = sum(run['frames'] for run in runs)
    return {'rate_hz': runs[0]['rate_hz'], 'rounds': len(runs),
            'achieved_hz': min(run['achieved_hz'] for run in runs), 'frames': frames,
            'lost': sum(run['lost'] for run in runs),
            'latency': summarize([v for run in runs for v in run['latency_samples_s']]),
            'latency_dds': summarize([v for run in runs for v in run['latency_dds_samples_s']]),
            'node_cpu': sum(run['node_cpu'] * run['frames'] for run in runs) / frames,
            'bench_cpu': sum(run['bench_cpu'] * run['frames'] for run in runs) / frames}


def share_benchmark(clips: dict[str, Sequence[SerializedFrame]], warmup: int,
                    sustained: int, rounds: int = 4) -> dict:
    """The corrector against the pass-through at 30 Hz, for each clip, in alternating rounds.

    Args:
        clips: a name (the person's distance) -> a serialized clip, cycled.
        warmup: frames published at 30 Hz before measuring (per node and round).
        sustained: frames measured per node, split over the rounds.
        rounds: how many times each node is started, warmed up and measured.

    Returns:
        name -> ``corrector`` and ``passthrough`` (``paced_run`` figures pooled over the
        rounds, with ``rounds``), ``share_p50_ms`` and ``share_p99_ms`` (the corrector's
        latency less the pass-through's) and ``p99_ratio`` (corrector p99 / pass-through p99).
    """
    results = {}
    for name, clip in clips.items():
        runs: dict[str, list[dict]] = {node: [] for node in _NODES}
        for index, count in enumerate(round_frames(sustained, rounds)):
            order = list(_NODES) if index % 2 == 0 else list(reversed(_NODES))
            for node in order:
                runs[node].append(_run(clip, warmup, count, **_NODES[node]))
        corrector, passthrough = (pooled(runs[node]) for node in _NODES)
        mine, floor = corrector['latency'], passthrough['latency']
        results[name] = {'corrector': corrector, 'passthrough': passthrough,
                         'share_p50_ms': mine['median_ms'] - floor['median_ms'],
                         'share_p99_ms': mine['p99_ms'] - floor['p99_ms'],
                         'p99_ratio': mine['p99_ms'] / floor['p99_ms']}
    return results


def override_params(path: Path, topics: Sequence[str] = OVERRIDDEN_TOPICS) -> Path:
    """Write a params file that makes the corrector's ``topics`` subscriptions reliable."""
    lines = [f'{CORRECTOR_NODE}:', '  ros__parameters:', '    qos_overrides:']
    for topic in topics:
        lines += [f'      {topic}:', '        subscription:', '          reliability: reliable']
    path.write_text('\n'.join(lines) + '\n')
    return path


def reliable_override_benchmark(clip: Sequence[SerializedFrame], warmup: int,
                                sustained: int) -> dict:
    """The corrector at 30 Hz with its inputs overridden to reliable, fed reliably.

    Returns:
        ``at_30hz`` (``paced_run`` figures), ``subscription_reliability`` (topic -> the
        corrector's subscription's reliability as the graph reports it) and
        ``override_applied`` (every overridden topic reliable).
    """
    with tempfile.TemporaryDirectory(prefix='kinhand_bench_') as directory:
        params = override_params(Path(directory) / 'reliable_inputs.yaml')
        ros_args = ['--params-file', str(params)]
        with NodeHarness(ros_args) as harness:
            reliability = {topic: harness.subscription_reliability(topic, CORRECTOR_NODE).get(
                CORRECTOR_NODE, 'no subscription') for topic in OVERRIDDEN_TOPICS}
            applied = all(value == 'reliable' for value in reliability.values())
            if not applied:
                print('bench: the reliable QoS override was NOT applied (the corrector\'s '
                      f'subscriptions: {reliability}); this run is best effort', file=sys.stderr)
            paced_run(harness, clip, warmup, RATE_HZ)
            at_30 = paced_run(harness, clip, sustained, RATE_HZ)
    return {'at_30hz': at_30, 'subscription_reliability': reliability,
            'override_applied': applied}
