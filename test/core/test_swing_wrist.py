"""Tests of core/swing_wrist.py's kinematic wrist against the tracker's guess."""

import numpy as np

from kinhand_ros.core import kinematics
from kinhand_ros.core.arm_state import ArmState
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.swing_table import SwingTable
from kinhand_ros.core.swing_wrist import kinematic_wrist_off_arm
from kinhand_ros.core.types import BodySkeleton, Method

ARM = ARMS[Side.LEFT]


def off_arm(guess, table_wrist, table_error_m):
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 2.0
    positions[ARM.elbow] = [0.2, 0.0, 2.0]
    positions[ARM.wrist] = guess
    states = np.full(JOINT_COUNT, int(TrackingState.TRACKED), dtype=np.uint8)
    states[ARM.wrist] = int(TrackingState.INFERRED)
    state = ArmState(SwingTable(), kinematics.ForearmLengthEstimator(3))
    for _ in range(5):
        state.table_errors.append(table_error_m)
    return kinematic_wrist_off_arm(state, BodySkeleton(1, positions, states), ARM,
                                   np.ones(JOINT_COUNT, dtype=bool),
                                   np.asarray(table_wrist, float), '', None)


def test_a_guess_within_the_tables_own_error_is_kept():
    kept = off_arm([0.2, 0.25, 2.0], [0.21, 0.25, 2.0], 0.02)
    assert kept is not None and kept.method == Method.TRACKER_FALLBACK
    assert kept.reason == 'tracker_agrees'
    np.testing.assert_allclose(kept.position, [0.2, 0.25, 2.0])


def test_a_guess_farther_than_the_tables_error_is_not_kept_for_agreeing():
    # No arm points: the table's wrist cannot be shown off the arm, so it stays.
    assert off_arm([0.2, 0.25, 2.0], [0.26, 0.25, 2.0], 0.02) is None
