"""Tests of kinhand_ros.core.arm_state: an arm's memory and the joint estimates."""

import json
import math

import numpy as np
import pytest

from kinhand_ros.core import kinematics
from kinhand_ros.core.arm_state import (TRACKER_OFFSET_LIMIT_M, ArmState, arm_offset_frame,
                                        estimate, tracker_estimate)
from kinhand_ros.core.joints import JOINT_COUNT
from kinhand_ros.core.swing_table import SwingHalf, SwingTable
from kinhand_ros.core.types import BodySkeleton, Method


def _new_state() -> ArmState:
    return ArmState(SwingTable(), kinematics.ForearmLengthEstimator(3))


def _learned_state() -> ArmState:
    state = _new_state()
    state.table.update(0.3, SwingHalf.FORWARD, 1.1, np.array([0.0, 0.6, 0.8]), 1.0)
    state.table.update(-1.2, SwingHalf.BACKWARD, 0.4, np.array([1.0, 0.0, 0.0]), 1.0)
    for length in (0.24, 0.25, 0.26):
        state.forearm.add(np.zeros(3), np.array([length, 0.0, 0.0]))
    for offset in (0.05, 0.07):
        state.hand_offsets.append(offset)
    state.tracker_offsets.append([0.02, -0.01, 0.015])
    state.tracker_offsets.append([-0.03, 0.025, 0.0])
    return state


def test_to_dict_and_load_dict_round_trip_through_json():
    saved = json.loads(json.dumps(_learned_state().to_dict()))
    restored = _new_state()
    restored.load_dict(saved)
    assert restored.to_dict() == saved
    assert restored.table.size() == 2
    assert restored.forearm.length() == pytest.approx(0.25)
    assert list(restored.hand_offsets) == [0.05, 0.07]
    np.testing.assert_allclose(list(restored.tracker_offsets),
                               [[0.02, -0.01, 0.015], [-0.03, 0.025, 0.0]])


def test_load_dict_refuses_implausible_offsets():
    state = _new_state()
    limit = TRACKER_OFFSET_LIMIT_M
    state.load_dict({
        'hand_offsets': [-0.01, 0.1, 0.26, float('nan'), 0.25, 0.0],
        'tracker_offsets': [
            [0.02, 0.01, -0.02],                    # kept
            [limit, -limit, limit],                 # on the limit: kept
            [limit + 0.01, 0.0, 0.0],               # too far on x
            [0.0, limit + 0.005, 0.0],              # too far on y
            [0.0, 0.0, -limit - 0.005],             # too far on z
            [0.01, float('nan'), 0.0],              # not finite
            [0.01, 0.01],                           # not three values
        ]})
    assert list(state.hand_offsets) == [0.1, 0.25, 0.0]
    np.testing.assert_allclose(list(state.tracker_offsets),
                               [[0.02, 0.01, -0.02], [limit, -limit, limit]])


def test_load_dict_of_nothing_leaves_the_state_empty():
    state = _new_state()
    state.load_dict({})
    assert state.table.size() == 0 and state.forearm.count == 0
    assert len(state.hand_offsets) == 0 and len(state.tracker_offsets) == 0


def test_load_dict_skips_malformed_values():
    state = _new_state()
    state.load_dict({'hand_offsets': ['far', None, 0.1],
                     'tracker_offsets': ['x', [0.01, 0.0, 0.0]]})
    assert list(state.hand_offsets) == [0.1]
    np.testing.assert_allclose(list(state.tracker_offsets), [[0.01, 0.0, 0.0]])


def _unit(vector) -> np.ndarray:
    vector = np.asarray(vector, dtype=np.float64)
    return vector / np.linalg.norm(vector)


def _assert_orthonormal_with_axis(frame: np.ndarray, axis: np.ndarray) -> None:
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(frame) == pytest.approx(1.0)
    np.testing.assert_allclose(frame[0], axis, atol=1e-15)


def test_arm_offset_frame_is_orthonormal_with_the_axis_first():
    rng = np.random.default_rng(3)
    for axis in rng.normal(size=(200, 3)):
        axis = _unit(axis)
        frame = arm_offset_frame(axis)
        _assert_orthonormal_with_axis(frame, axis)
        # Across the arm in the image: perpendicular to the viewing direction.
        assert frame[1, 2] == pytest.approx(0.0, abs=1e-12)
    # An arm held out to the right in the image: across is image down, the third is z.
    np.testing.assert_allclose(arm_offset_frame(np.array([1.0, 0.0, 0.0])), np.eye(3),
                               atol=1e-15)


def test_arm_offset_frame_turns_continuously_with_the_arm():
    rng = np.random.default_rng(4)
    for axis in rng.normal(size=(100, 3)):
        axis = _unit(axis)
        # Away from the camera's axis (more than 10 degrees off it).
        if abs(axis[2]) > math.cos(math.radians(10.0)):
            continue
        nudged = _unit(axis + 1e-4 * _unit(rng.normal(size=3)))
        change = np.abs(arm_offset_frame(nudged) - arm_offset_frame(axis)).max()
        # A 1e-4 rad turn, at least sin(10 deg) from the camera axis: under 1e-4 / 0.17.
        assert change < 1e-4 / math.sin(math.radians(10.0))


@pytest.mark.parametrize('axis', [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [2e-4, -3e-4, -1.0]])
def test_arm_offset_frame_of_an_arm_pointing_at_the_camera(axis):
    axis = _unit(axis)
    frame = arm_offset_frame(axis)
    assert np.isfinite(frame).all()
    _assert_orthonormal_with_axis(frame, axis)
    # The image's y is crossed with the arm instead: across is (nearly) the image's x.
    assert abs(frame[1, 0]) == pytest.approx(1.0, abs=1e-6)
    assert frame[1, 1] == pytest.approx(0.0, abs=1e-12)


def test_estimate_keeps_a_finite_position_and_copies_it():
    position = np.array([0.1, -0.2, 1.5])
    result = estimate(position, Method.KINEMATICS, 'swing_table')
    position[0] = 5.0
    np.testing.assert_array_equal(result.position, [0.1, -0.2, 1.5])
    assert result.method == Method.KINEMATICS and result.reason == 'swing_table'
    assert result.position.dtype == np.float64


@pytest.mark.parametrize('position', [None, [np.nan, 0.0, 1.0], [0.0, np.inf, 1.0],
                                      [0.0, 0.0, -np.inf]])
def test_estimate_of_a_missing_or_non_finite_position_fails(position):
    result = estimate(None if position is None else np.array(position), Method.DEPTH_CENTROID)
    assert result.method == Method.FAILED
    assert result.reason == 'not_finite'
    assert np.isnan(result.position).all() and result.position.shape == (3,)
    kept = estimate(None if position is None else np.array(position), Method.KINEMATICS,
                    'hand_too_few_pixels')
    assert kept.method == Method.FAILED and kept.reason == 'hand_too_few_pixels'


def test_estimate_of_a_failed_method_has_no_position():
    result = estimate(np.array([0.1, 0.2, 1.0]), Method.FAILED, 'no_elbow')
    assert result.method == Method.FAILED and result.reason == 'no_elbow'
    assert np.isnan(result.position).all()


def _skeleton() -> BodySkeleton:
    positions = np.arange(JOINT_COUNT * 3, dtype=np.float64).reshape(JOINT_COUNT, 3) / 10.0
    positions[7] = [np.nan, 0.0, 1.0]
    return BodySkeleton(1, positions, np.full(JOINT_COUNT, 2, dtype=np.uint8))


def test_tracker_estimate_passes_the_trackers_joint_on():
    skeleton = _skeleton()
    usable = np.ones(JOINT_COUNT, dtype=bool)
    usable[6] = False
    result = tracker_estimate(skeleton, 5, usable, 'hand_outside_image')
    assert result.method == Method.TRACKER_FALLBACK and result.reason == 'hand_outside_image'
    np.testing.assert_array_equal(result.position, [1.5, 1.6, 1.7])
    unusable = tracker_estimate(skeleton, 6, usable, 'hand_outside_image')
    assert unusable.method == Method.FAILED and unusable.reason == 'hand_outside_image'
    assert np.isnan(unusable.position).all()
    assert tracker_estimate(skeleton, 6, usable, '').reason == 'joint_not_usable'
    # Marked usable but not finite: still FAILED, never a NaN passed on.
    assert tracker_estimate(skeleton, 7, usable, 'x').method == Method.FAILED
