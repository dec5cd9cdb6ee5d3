"""The model matrix: its cells, its scoring and flags, and one small cell end to end.

The corrector's accuracy targets are not asserted here (the accuracy tests do that); these
tests check that the matrix measures what it says.
"""

import json

import numpy as np
import pytest

from kinhand_ros.core.joints import ARMS, TrackingState
from kinhand_ros.evaluation import matrix
from kinhand_ros.evaluation.__main__ import main
from kinhand_ros.evaluation.metrics import paper_correct
from kinhand_ros.sim.config import FLYING_MODELS, TRACKER_HAND_MODELS, TRACKER_INFERRED_MODELS
from kinhand_ros.sim.motion import MOTIONS, desk_scene
from kinhand_ros.sim.truth import SIDES

SMALL = matrix.Cell('desk_point/small', 'motion',
                    desk_scene('point', n_frames=45).replace(warmup_s=0.5))


def test_every_model_and_motion_has_a_cell():
    cells = matrix.matrix_cells()
    names = [cell.name for cell in cells]
    assert len(names) == len(set(names))
    configs = [cell.config for cell in cells]
    for base in ('walk', 'desk'):
        mine = [c for c in configs if (c.motion == 'walk') == (base == 'walk')]
        assert {c.tracker_hand_model for c in mine} == set(TRACKER_HAND_MODELS)
        assert {c.tracker_inferred_model for c in mine} == set(TRACKER_INFERRED_MODELS)
        assert {c.flying_model for c in mine} == set(FLYING_MODELS)
        assert {c.flying_side for c in mine if c.flying_model == 'mixed'} == {
            'near', 'far', 'both'}
    assert {c.motion for c in configs} == {'walk', *MOTIONS}
    assert {c.posture for c in configs if c.motion != 'walk'} == {'sitting', 'standing'}
    for config in configs:
        config.validate()
        assert 150 <= config.n_frames <= 300 and config.warmup_s == 1.5
    quick = matrix.matrix_cells(quick=True)
    assert 0 < len(quick) < len(cells)
    assert {cell.name for cell in quick} <= set(names)


def test_tracker_and_sensor_variants_are_grouped_to_share_a_rendering():
    groups = matrix.scene_groups(matrix.matrix_cells())
    by_first = {group[0].name: [cell.name for cell in group] for group in groups}
    walk = len(matrix.TRACKER_MODELS) + len(matrix.FLYING_MODELS)
    assert len(by_first['walk/default']) == walk
    assert len(by_first['desk_reach/default']) == len(matrix.TRACKER_MODELS)
    assert len(by_first['desk_wave/mixed_near']) == 1 + len(matrix.FLYING_MODELS)
    assert sum(len(group) for group in groups) == len(matrix.matrix_cells())


def _figures(tracked, inferred, inferred_wrist, n=10):
    return {'hand': {'tracked': {'raw': tracked[0], 'corrected': tracked[1], 'n': n},
                     'inferred': {'raw': inferred[0], 'corrected': inferred[1], 'n': n}},
            'wrist_mm': {'inferred': {'raw': inferred_wrist[0], 'corrected': inferred_wrist[1],
                                      'n': n},
                         'tracked': {'raw': 10.0, 'corrected': 10.0, 'n': n}}}


def test_flags_name_each_way_the_correction_is_worse():
    assert matrix.flags(_figures((95, 95), (50, 92), (30, 30))) == []
    assert matrix.flags(_figures((95, 94.9), (50, 95), (30, 30))) == ['TRACKED hands worse']
    assert matrix.flags(_figures((95, 96), (50, 95), (30, 31))) == ['INFERRED wrists worse']
    assert matrix.flags(_figures((95, 96), (50, 91.9), (30, 20))) == ['INFERRED hands < 92%']
    assert matrix.flags(_figures((95, 96), (100, 93), (30, 20))) == ['INFERRED hands worse']
    # A missing corrected wrist mean (no output at all) is worse, never silently fine.
    assert 'INFERRED wrists worse' in matrix.flags(_figures((95, 96), (50, 95),
                                                            (30, float('nan'))))
    assert matrix.flags(_figures((95, 0), (50, 0), (30, 99), n=0)) == []


@pytest.fixture(scope='module')
def small_cell(tmp_path_factory):
    cache = tmp_path_factory.mktemp('cache')
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv('KINHAND_CACHE', str(cache))
        matrix.render_group([SMALL])
        row = matrix.run_cell(SMALL)
        bag = matrix.cached_scene(SMALL.config, matrix._cache_name(SMALL))
        return row, matrix.read_truth(bag), cache


def test_one_cell_runs_end_to_end_and_scores_the_raw_tracker_from_the_truth(small_cell):
    row, truth, _ = small_cell
    assert row['name'] == SMALL.name and row['frames'] == 45
    figures = row['figures']
    # The raw TRACKED hand accuracy, recomputed here straight from the truth arrays.
    scored = ~truth.warmup
    raw, centre, states = [], [], []
    for s, side in enumerate(SIDES):
        raw.append(truth.raw_positions[scored, 0, ARMS[side].hand])
        centre.append(truth.hand_centre[scored, 0, s])
        states.append(truth.raw_states[scored, 0, ARMS[side].hand])
    raw, centre, states = np.concatenate(raw), np.concatenate(centre), np.concatenate(states)
    for name, state in (('tracked', TrackingState.TRACKED),
                        ('inferred', TrackingState.INFERRED)):
        mine = states == state
        assert figures['hand'][name]['n'] == int(mine.sum())
        if mine.any():
            expected = 100.0 * paper_correct(raw[mine], centre[mine]).mean()
            assert figures['hand'][name]['raw'] == pytest.approx(expected)
    assert figures['hand']['tracked']['n'] + figures['hand']['inferred']['n'] == len(states)
    assert figures['hand']['inferred']['n'] > 0
    # The corrected figures exist (whatever the core's accuracy) and the flags follow them.
    for name in ('tracked', 'inferred'):
        assert np.isfinite(figures['hand'][name]['corrected'])
        assert np.isfinite(figures['wrist_mm'][name]['raw'])
    assert row['flags'] == matrix.flags(figures)


def test_the_table_and_the_json_hold_every_cell(small_cell, tmp_path, monkeypatch, capsys):
    row, _, cache = small_cell
    text = matrix.format_matrix([row, row])
    assert text.count(SMALL.name) == 2 and 'TRACKED hand %' in text
    monkeypatch.setenv('KINHAND_CACHE', str(cache))  # the scene is cached there already
    monkeypatch.setattr(matrix, 'matrix_cells', lambda quick=False: [SMALL])
    monkeypatch.setattr(matrix, 'MATRIX_WORKERS', 1)
    assert main(['--matrix', '--quick', '--out', str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert SMALL.name in printed and 'cells flagged' in printed
    report = json.loads((tmp_path / matrix.JSON_FILE).read_text())
    assert [cell['name'] for cell in report['cells']] == [SMALL.name]
    assert report['cells'][0]['figures']['hand'] == row['figures']['hand']
