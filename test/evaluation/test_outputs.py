"""Collected outputs beside a scene's truth: recording, flattening, the replay adapter."""

from types import SimpleNamespace

import numpy as np
import pytest

from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side
from kinhand_ros.core.types import (ArmResult, BodyResult, FrameResult, JointEstimate,
                                    Method)
from kinhand_ros.evaluation.outputs import (OutputTable, from_replay, raw_outputs,
                                            samples)
from kinhand_ros.evaluation.report import evaluate
from kinhand_ros.sim.bag import fixture_bag, read_truth


@pytest.fixture(scope='module')
def truth():
    return read_truth(fixture_bag('paper_short'))


@pytest.fixture(scope='module')
def crowd():
    return read_truth(fixture_bag('two_bodies_short'))


def test_outputs_for_unknown_stamps_are_counted_not_scored(truth):
    table = OutputTable(truth)
    assert not table.record(123, int(truth.body_ids[0]), Side.LEFT, np.zeros(3))
    assert not table.record(int(truth.stamps_ns[0]), 7, Side.LEFT, np.zeros(3))
    assert evaluate(truth, table)['frames_without_output']['unmatched_outputs'] == 2


def test_core_results_are_recorded_and_failed_joints_stay_missing(truth):
    table = OutputTable(truth)
    body_id = int(truth.body_ids[0])
    good = JointEstimate(truth.hand_centre[0, 0, 0], Method.DEPTH_CENTROID)
    failed = JointEstimate(np.full(3, np.nan), Method.FAILED, 'no_elbow')
    arms = {Side.LEFT: ArmResult(Side.LEFT, good, good), Side.RIGHT: ArmResult(Side.RIGHT,
                                                                                failed, failed)}
    body = BodyResult(body_id, np.zeros((JOINT_COUNT, 3)), np.zeros(JOINT_COUNT, np.uint8),
                      np.zeros(JOINT_COUNT, np.uint8), arms)
    table.record_result(FrameResult(int(truth.stamps_ns[0]), (body,), 0.002))
    assert np.array_equal(table.hand[0, 0, 0], truth.hand_centre[0, 0, 0])
    assert np.isnan(table.hand[0, 0, 1]).all()
    assert table.latency_s[0, 0, 0] == pytest.approx(0.002)


def test_samples_keep_one_row_per_reported_body_side_and_frame(crowd):
    rows = samples(crowd, OutputTable(crowd))
    assert len(rows.frame) == 2 * int(crowd.reported.sum())
    assert np.isnan(rows.hand).all()
    raw = samples(crowd, raw_outputs(crowd))
    assert np.array_equal(raw.hand, raw.raw_hand, equal_nan=True)
    left = raw.side == 0
    expected = crowd.raw_positions[raw.frame[left], raw.body[left], ARMS[Side.LEFT].hand]
    assert np.array_equal(raw.raw_hand[left], expected)


def test_replay_result_is_read_from_the_corrected_skeletons(crowd):
    skeletons = {}
    for f, stamp in enumerate(crowd.stamps_ns[:-1]):  # the last frame gets no output
        skeletons[int(stamp)] = {}
        for b, body_id in enumerate(crowd.body_ids):
            positions = crowd.raw_positions[f, b].copy()
            for s, side in enumerate((Side.LEFT, Side.RIGHT)):
                positions[ARMS[side].hand] = crowd.hand_centre[f, b, s]
            skeletons[int(stamp)][int(body_id)] = (positions, crowd.raw_states[f, b])
    result = SimpleNamespace(skeletons=skeletons, points={}, latency_s=[0.01, 0.02])
    table = from_replay(crowd, result)
    figures = evaluate(crowd, table, np.asarray(result.latency_s))
    n_bodies = len(crowd.body_ids)
    assert figures['frames_without_output'] == {'samples': 2 * n_bodies, 'frames': 1,
                                                'unmatched_outputs': 0}
    assert figures['table3']['corrected']['all'] == pytest.approx(
        100.0 * (crowd.n_frames - 1) / crowd.n_frames)
    assert figures['latency']['mean_ms'] == pytest.approx(15.0)


def test_replay_points_fill_gaps_in_a_one_body_scene(truth):
    stamp = int(truth.stamps_ns[3])
    points = {'hand_left': {stamp: np.array([0.1, 0.2, 3.0])},
              'wrist_right': {stamp: np.array([0.0, 0.1, 3.0])}}
    table = from_replay(truth, SimpleNamespace(skeletons={}, points=points, latency_s=[]))
    assert np.array_equal(table.hand[3, 0, 0], [0.1, 0.2, 3.0])
    assert np.array_equal(table.wrist[3, 0, 1], [0.0, 0.1, 3.0])
    assert np.isnan(table.hand[3, 0, 1]).all() and np.isnan(table.hand[2]).all()
