"""Smoke run of the benchmarks at tiny sizes: the structure is complete and every figure is
finite. Timings are never asserted (they belong to BENCHMARKS.md, not to CI)."""

import json
import math
import os

import numpy as np
import pytest

from kinhand_ros.bench import frames, messages, stats
from kinhand_ros.bench.__main__ import main
from kinhand_ros.bench.report import markdown, rows
from kinhand_ros.bench.run import BODY_COUNTS, PIXEL_SIZES, QUICK


def _numbers(value, path='figures'):
    """Every number in a nested structure, with where it sits."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield path, value
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _numbers(item, f'{path}.{key}')
    elif isinstance(value, (list, tuple)):
        for index, item in enumerate(value):
            yield from _numbers(item, f'{path}[{index}]')


@pytest.fixture(scope='module')
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('bench') / 'bench.json'
    assert main(['--quick', '--json', str(out)]) == 0
    return json.loads(out.read_text())


def test_every_section_is_measured(quick_run):
    for section in ('machine', 'core', 'core_paced', 'bodies', 'bodies_paced', 'pixels', 'node',
                    'offline'):
        assert section in quick_run, section
    assert set(quick_run['bodies']) == {str(count) for count in BODY_COUNTS}
    assert set(quick_run['pixels']) == {f'{w}x{h}' for w, h in PIXEL_SIZES}
    assert set(quick_run['node']) == set(QUICK.transports)
    for item in quick_run['node'].values():
        assert 'error' not in item, item.get('error')
        assert {'at_30hz', 'ladder', 'max_rate_hz'} <= set(item['latency'])
        assert set(item['memory']['rss_mib']) == {str(c) for c in QUICK.memory}
    assert 'error' not in quick_run['offline']


def test_every_figure_is_finite_and_none_is_missing(quick_run):
    # JSON writes NaN as null: a None anywhere is a figure that was not measured.
    def nulls(value, path='figures'):
        if value is None:
            yield path
        elif isinstance(value, dict):
            for key, item in value.items():
                yield from nulls(item, f'{path}.{key}')
        elif isinstance(value, list):
            for index, item in enumerate(value):
                yield from nulls(item, f'{path}[{index}]')
    assert list(nulls(quick_run)) == []
    numbers = dict(_numbers(quick_run))
    assert all(math.isfinite(value) for value in numbers.values())


def test_the_quick_run_really_ran(quick_run):
    core = quick_run['core']
    assert core['core']['n'] == QUICK.core_frames - QUICK.core_warmup
    assert core['core']['median_ms'] > 0 and core['median_blur']['median_ms'] > 0
    paced = quick_run['core_paced']
    assert paced['core']['n'] == QUICK.core_frames - QUICK.core_warmup
    assert paced['control']['after_idle_us'] > 0 and paced['control']['warm_us'] > 0
    six, one = quick_run['bodies']['6'], quick_run['bodies']['1']
    assert six['bodies'] == 6.0
    # One body is the per-frame part plus one body; six are the per-frame part plus six.
    assert six['frame_part_ms'] + six['per_extra_body_ms'] == pytest.approx(
        one['core']['median_ms'])
    assert six['frame_part_ms'] + 6 * six['per_extra_body_ms'] == pytest.approx(
        six['core']['median_ms'])
    assert quick_run['pixels']['1024x1024']['pixels'] == 1024 * 1024
    node = quick_run['node']['large_shm']
    at_30 = node['latency']['at_30hz']
    assert at_30['frames'] == QUICK.node_sustained
    assert at_30['latency']['n'] > 0 and at_30['node_cpu'] > 0
    assert all(value > 50 for value in node['memory']['rss_mib'].values())
    assert quick_run['offline']['frames'] == QUICK.offline_frames


def test_the_table_has_a_row_per_figure_with_a_verdict_for_each_target(quick_run):
    table = rows(quick_run)
    verdicts = [verdict for _, _, target, verdict in table if target]
    # core ratio, six bodies, two larger depth sizes, latency, memory, offline.
    assert len(verdicts) == 7
    assert all(verdict in ('met', '**missed**') for verdict in verdicts)
    text = markdown(quick_run)
    assert text.startswith('| figure | value | target |')
    assert 'nproc' in text


def test_restamping_changes_only_the_stamp():
    frame = frames.paper_frames(1)[0]
    serialized = messages.serialize_frame(frame)
    topics = [topic for topic, _ in serialized.messages]
    assert topics[-1] == 'skeleton' and 'depth/image_raw' in topics
    stamp = 1_234_567_890_123_456_789
    for (_, raw), (_, moved) in zip(serialized.messages, serialized.stamped(stamp)):
        assert messages.stamp_of(raw) == frame.stamp_ns
        assert messages.stamp_of(moved) == stamp
        assert len(moved) == len(raw) and moved[12:] == raw[12:]


def test_resized_frames_see_the_same_scene():
    frame = frames.paper_frames(1)[0]
    big = frames.resize_frame(frame, 1024, 1024)
    assert big.depth.shape == (1024, 1024) and big.body_index.shape == (1024, 1024)
    joints = frame.skeletons[0].positions
    small_uv = np.rint(frame.intrinsics.project(joints)).astype(int)
    big_uv = np.rint(big.intrinsics.project(joints)).astype(int)
    inside = ((small_uv >= 0) & (small_uv < [512, 424])).all(axis=1)
    inside &= ((big_uv >= 0) & (big_uv < [1024, 1024])).all(axis=1)
    assert inside.sum() > 10
    # Every joint lands on the same body index in both sizes.
    small = frame.body_index[small_uv[inside, 1], small_uv[inside, 0]]
    large = big.body_index[big_uv[inside, 1], big_uv[inside, 0]]
    assert np.mean(small == large) > 0.9


def test_process_accounting_reads_this_process():
    assert stats.cpu_seconds(os.getpid()) > 0
    assert stats.rss_bytes(os.getpid()) > 10 * 2**20
    summary = stats.summarize([0.001, 0.002, 0.003])
    assert summary['median_ms'] == pytest.approx(2.0) and summary['n'] == 3
    assert math.isnan(stats.summarize([])['median_ms'])
