"""The soak's short version: ``python -m kinhand_ros.bench.soak`` for a few seconds.

The full soak (10 minutes, ``make soak``) is outside CI's time budget; this runs the same
script, in its own process as a user runs it, at 30 Hz with 2 bodies, and checks its JSON:
no frame lost while the node keeps up, the node alive without a traceback, the swing tables
bounded (one per body and arm, each within its bins), and no RSS growth beyond a loose bound.
"""

import json
import subprocess
import sys

import pytest

from kinhand_ros.bench.soak_driver import soak_scene
from kinhand_ros.core.config import CorrectorConfig

SECONDS = 10
RATE_HZ = 30
BODIES = 2
BURST_SECONDS = 4
BURST = 4
# Loose: a short run's RSS still moves with DDS pools and the allocator.
RSS_GROWTH_LIMIT_MIB = 40.0


def run_soak(out, seconds: int, *extra: str):
    command = [sys.executable, '-m', 'kinhand_ros.bench.soak', '--seconds', str(seconds),
               '--bodies', str(BODIES), '--rate', str(RATE_HZ), '--sample-s', '1',
               '--out-dir', str(out), '--json', str(out / 'soak.json'), *extra]
    done = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert (out / 'soak.json').is_file(), f'no figures:\n{done.stdout}\n{done.stderr}'
    print(done.stdout)
    return done, json.loads((out / 'soak.json').read_text())


@pytest.fixture(scope='module')
def soak(tmp_path_factory):
    return run_soak(tmp_path_factory.mktemp('soak'), SECONDS)


def test_the_soak_clip_loops_with_every_body_in_every_frame():
    config = soak_scene(BODIES)
    assert config.walking_speed_mps == 0.0 and config.n_bodies == BODIES
    # A whole number of swing periods, so the clip loops without a jump.
    periods = config.duration_s / config.swing_period_s
    assert abs(periods - round(periods)) < 1e-9


def test_every_frame_was_published_and_the_node_survived(soak):
    done, figures = soak
    assert figures['frames_published'] == SECONDS * RATE_HZ
    assert figures['node_alive'], done.stdout
    assert not figures['node_traceback'], open(figures['node_log']).read()[-3000:]
    assert figures['node_exit_code'] == 0


def test_no_frame_is_lost_while_the_node_keeps_up(soak):
    _, figures = soak
    if figures['kept_up']:
        assert figures['frames_lost'] == 0, figures['lost_stamps']
    else:
        # A machine too busy to give the node its 33 ms per frame: the best-effort inputs'
        # queue overflows and frames are lost before the node sees them (the contract only
        # holds while it keeps up), but the node must still be correcting frames.
        print(f"the node did not keep up: {figures['frames_lost']} frames lost, core time "
              f"p99 {figures['core_time_p99_ms_max']} ms, load {figures['load_average']}")
        assert figures['frames_lost'] < figures['frames_published'], figures


def test_frames_in_bursts_are_not_lost_while_the_node_keeps_up(tmp_path):
    """Frames that come back to back (a bag replayed, a bridge that batches) at the same
    mean rate: every body's Skeleton of a burst must fit the node's input queue as well as
    the burst's images do."""
    _, figures = run_soak(tmp_path, BURST_SECONDS, '--burst', str(BURST))
    assert figures['frames_published'] == BURST_SECONDS * RATE_HZ
    assert figures['node_alive'] and not figures['node_traceback']
    if figures['kept_up']:
        assert figures['frames_lost'] == 0, (figures['lost_stamps'], figures['node_dropped'])
    else:
        print(f"the node did not keep up: latency max {figures['latency_max_ms']} ms")
        assert figures['frames_lost'] < figures['frames_published'], figures


def test_the_swing_tables_stay_bounded(soak):
    _, figures = soak
    sizes = figures['table_sizes_max']
    assert len(sizes) == 2 * BODIES, sizes
    assert all(0 < size <= 2 * CorrectorConfig().swing_table_bins for size in sizes.values())
    assert figures['tables_bounded']


def test_rss_does_not_grow_beyond_a_loose_bound(soak):
    _, figures = soak
    assert len(figures['rss_mib']) >= SECONDS // 2
    assert figures['rss_growth_mib'] <= RSS_GROWTH_LIMIT_MIB, figures['rss_mib']
