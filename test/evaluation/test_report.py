"""The report over a fixture scene: wrong nodes score as wrong, the JSON, the plot."""

import json

import pytest

from kinhand_ros.core.joints import ARMS, TrackingState
from kinhand_ros.evaluation.outputs import OutputTable, raw_outputs, samples
from kinhand_ros.evaluation.report import evaluate, format_tables, make_report
from kinhand_ros.sim.bag import fixture_bag, read_truth
from kinhand_ros.sim.truth import SIDES


@pytest.fixture(scope='module')
def truth():
    return read_truth(fixture_bag('paper_short'))


def _filled(truth, offset=(0.0, 0.0, 0.0), every=1):
    """An 'oracle' node that reports the true visible hand centre plus ``offset``."""
    table = OutputTable(truth)
    for f in range(0, truth.n_frames, every):
        for b, body_id in enumerate(truth.body_ids):
            if not truth.reported[f, b]:
                continue
            for s, side in enumerate(SIDES):
                wrist = truth.joints[f, b, ARMS[side].wrist]
                table.record(int(truth.stamps_ns[f]), int(body_id), side,
                             truth.hand_centre[f, b, s] + offset, wrist + offset, 0.004)
    return table


def test_fixture_truth_has_both_states(truth):
    rows = samples(truth, raw_outputs(truth))
    assert len(rows.frame) == 2 * truth.n_frames
    assert (rows.state == TrackingState.TRACKED).any()
    assert (rows.state == TrackingState.INFERRED).any()


def test_a_deliberately_wrong_node_scores_as_wrong(truth):
    wrong = evaluate(truth, _filled(truth, offset=(0.0, -0.03, 0.0)))
    raw = evaluate(truth, raw_outputs(truth))
    oracle = evaluate(truth, _filled(truth))
    assert wrong['table3']['corrected']['tracked'] == 0.0
    assert wrong['table3']['corrected']['inferred'] == 0.0
    assert wrong['table2']['corrected']['Y']['tracked']['mean'] == pytest.approx(0.03)
    assert wrong['wrist_error']['corrected']['mean'] == pytest.approx(0.03)
    assert oracle['table3']['corrected']['all'] == 100.0
    # The pass-through baseline is neither perfect nor useless.
    assert 50.0 < raw['table3']['corrected']['all'] < 100.0
    assert raw['table3']['raw'] == raw['table3']['corrected']


def test_frames_without_output_count_as_misses(truth):
    figures = evaluate(truth, _filled(truth, every=2))
    misses = figures['frames_without_output']
    assert misses['frames'] == truth.n_frames // 2
    assert misses['samples'] == truth.n_frames  # two hands in each skipped frame
    assert figures['table3']['corrected']['all'] == pytest.approx(50.0)
    silent = evaluate(truth, OutputTable(truth))
    assert silent['table3']['corrected']['all'] == 0.0


def test_report_writes_json_and_plot_and_prints_the_paper_beside(truth, tmp_path):
    figures, text = make_report(truth, _filled(truth, offset=(0.0, 0.0, 0.01)), tmp_path)
    saved = json.loads((tmp_path / 'report.json').read_text())
    assert saved['table3']['corrected']['all'] == 100.0
    assert saved['paper']['table3']['kinect']['tracked'] == 91.23
    assert 'NaN' not in (tmp_path / 'report.json').read_text()
    assert (tmp_path / 'report.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    for needle in ('Table 2', 'Table 3', '91.23', '58.06', '92.21', '76.89', 'Wrist',
                   'Latency', 'Without output'):
        assert needle in text
    assert format_tables(figures) == text
