"""The node's latency cut into stages (bench.stages, bench.stage_probe): the arithmetic on
made-up records, and one tiny run of both nodes over DDS with the probe installed."""

import math
import os

import pytest

from kinhand_ros.bench import frames, messages
from kinhand_ros.bench.stages import (NODES, REPLAYED, frame_stages, markdown, measure,
                                      summarize_stages)

MS = 1_000_000


def _corrector_records():
    # stage -> (monotonic ns, thread CPU ns), the frame's last skeleton published at 0.
    return {'skeleton_received': (1 * MS, 10 * MS), 'depth_callback': (2 * MS, 10 * MS),
            'skeleton_callback': (3 * MS, 11 * MS), 'complete': (4 * MS, 12 * MS),
            'core_start': (5 * MS, 13 * MS), 'core_end': (8 * MS, 15 * MS),
            'points': (9 * MS, 15 * MS + MS // 2), 'done': (10 * MS, 16 * MS)}


def test_each_stage_runs_from_the_previous_boundary():
    stages = frame_stages(_corrector_records(), 0, [0.0105, 0.012])
    walls = {name: wall for name, (wall, _) in stages.items()}
    assert walls == pytest.approx({'input': 2.0, 'complete': 2.0, 'core_start': 1.0,
                                   'core_end': 3.0, 'points': 1.0, 'delivered': 3.0,
                                   'after': 1.0})
    # The stages on the measured path add up to the frame's last point's latency.
    assert sum(wall for name, wall in walls.items() if name != 'after') == pytest.approx(12.0)
    assert stages['core_end'][1] == pytest.approx(2.0)
    assert stages['points'][1] == pytest.approx(0.5)
    assert math.isnan(stages['input'][1])  # the publisher's clock has no node CPU time


def test_a_node_without_a_core_goes_from_complete_to_points():
    records = {name: value for name, value in _corrector_records().items()
               if not name.startswith('core')}
    stages = frame_stages(records, 0, [0.012])
    assert 'core_end' not in stages and 'core_start' not in stages
    assert stages['points'][0] == pytest.approx(5.0)


def test_a_frame_without_points_or_receipt_is_left_out():
    records = _corrector_records()
    assert frame_stages(records, 0, []) is None
    del records['points']
    assert frame_stages(records, 0, [0.012]) is None


def test_summaries_take_percentiles_per_stage():
    frames_ = [frame_stages(_corrector_records(), 0, [0.001 * (12 + k)]) for k in range(10)]
    summary = summarize_stages(frames_)
    assert summary['delivered']['p50_ms'] == pytest.approx(7.5)
    assert summary['delivered']['cpu_p50_ms'] is None
    assert summary['core_end']['cpu_p50_ms'] == pytest.approx(2.0)
    assert summary['core_end']['n'] == 10


def test_every_node_reports_its_stages_over_dds():
    clip = [messages.serialize_frame(frame)
            for frame in frames.standing_frames(1.0, 'kinect_v2', 3)]
    results = measure({'1': clip}, warmup=3, count=4, rounds=2, nodes=(*NODES, REPLAYED))
    corrector, passthrough = results['1']['corrector'], results['1']['passthrough']
    replayed = results['1'][REPLAYED]
    # The probe's settings went to the nodes' processes only.
    assert not [name for name in os.environ if name.startswith('KINHAND_STAGES_')]
    assert corrector['frames'] > 0 and passthrough['frames'] > 0
    assert {'input', 'complete', 'core_start', 'core_end', 'points', 'delivered',
            'after'} <= set(corrector['stages'])
    assert 'core_end' not in passthrough['stages']
    assert corrector['stages']['core_end']['cpu_p50_ms'] > 0
    # Replayed, the core's results cost next to nothing: every clip frame was seen warming up.
    assert (replayed['stages']['core_end']['cpu_p50_ms']
            < 0.2 * corrector['stages']['core_end']['cpu_p50_ms'])
    for node in (corrector, passthrough, replayed):
        assert math.isfinite(node['latency_p99_ms'])
    table = markdown(results)
    assert '| core_end |' in table and 'replayed p99 / pass-through p99' in table
