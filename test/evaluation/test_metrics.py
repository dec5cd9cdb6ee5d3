"""The paper's criterion and tables, on hand-made arrays."""

import numpy as np
import pytest

from kinhand_ros.core.joints import TrackingState
from kinhand_ros.evaluation import metrics

T, I = TrackingState.TRACKED, TrackingState.INFERRED


def test_paper_criterion_needs_every_axis_within_two_centimetres():
    truth = np.zeros((5, 3))
    estimate = np.array([[0.019, -0.019, 0.019],   # inside on every axis
                         [0.0, 0.0, 0.021],        # Z just outside
                         [0.021, 0.0, 0.0],        # X just outside
                         [np.nan, 0.0, 0.0],       # no output: a miss
                         [0.0, -0.03, 0.0]])       # Y outside
    assert metrics.paper_correct(estimate, truth).tolist() == [True, False, False, False, False]
    assert metrics.missing(estimate).tolist() == [False, False, False, True, False]


def test_table2_reports_mean_and_std_of_absolute_y_and_z_errors():
    truth = np.zeros((4, 3))
    estimate = np.array([[0.0, 0.01, -0.02], [0.0, -0.03, 0.04],
                         [0.0, 0.1, 0.0], [np.nan, np.nan, np.nan]])
    states = np.array([T, T, I, I])
    table = metrics.table2(estimate, truth, states)
    assert table['Y']['tracked']['mean'] == pytest.approx(0.02)
    assert table['Y']['tracked']['std'] == pytest.approx(0.01)
    assert table['Z']['tracked']['mean'] == pytest.approx(0.03)
    assert table['Y']['inferred'] == {'mean': pytest.approx(0.1), 'std': 0.0, 'n': 1,
                                      'missing': 1}


def test_table3_scores_a_wrong_output_as_wrong_and_counts_misses():
    rng = np.random.default_rng(0)
    truth = rng.uniform(-1.0, 1.0, (200, 3)) + [0.0, 0.0, 3.0]
    states = np.where(np.arange(200) % 4 == 0, I, T)
    good = truth + rng.normal(0.0, 0.003, truth.shape)
    wrong = truth + [0.0, 0.0, 0.05]       # a node that reports hands 5 cm too deep
    gappy = good.copy()
    gappy[::2] = np.nan                     # a node that answers every other frame
    table = metrics.table3(wrong, good, truth, states)
    assert table['raw']['tracked'] == 0.0 and table['raw']['inferred'] == 0.0
    assert table['corrected']['tracked'] == 100.0 and table['corrected']['inferred'] == 100.0
    assert table['raw']['n_tracked'] == 150 and table['raw']['n_inferred'] == 50
    gaps = metrics.accuracy_by_state(gappy, truth, states)
    assert gaps['all'] == pytest.approx(50.0)
    assert gaps['missing'] == 100


def test_empty_groups_give_nan_not_errors():
    truth = np.zeros((2, 3))
    table = metrics.table3(truth, truth, truth, np.array([T, T]))
    assert table['raw']['tracked'] == 100.0
    assert np.isnan(table['raw']['inferred'])
    assert metrics.table2(truth, truth, np.array([T, T]))['Z']['inferred']['n'] == 0


def test_point_error_and_latency_summaries():
    truth = np.zeros((4, 3))
    estimate = np.array([[0.03, 0.04, 0.0], [0.0, 0.0, 0.1], [0.0, 0.0, 0.0],
                         [np.nan, 0.0, 0.0]])
    error = metrics.point_error(estimate, truth)
    assert error['mean'] == pytest.approx(0.05)
    assert error['median'] == pytest.approx(0.05)
    assert error['max'] == pytest.approx(0.1)
    assert (error['n'], error['missing']) == (3, 1)
    latency = metrics.latency_summary(np.array([0.01, 0.02, np.nan, 0.03]))
    assert latency['mean_ms'] == pytest.approx(20.0) and latency['n'] == 3
    assert latency['max_ms'] == pytest.approx(30.0)


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError):
        metrics.paper_correct(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError):
        metrics.axis_errors(np.zeros((3, 3)), np.zeros((4, 3)))
