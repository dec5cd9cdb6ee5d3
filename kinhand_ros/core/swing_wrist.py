"""Step 3: the wrist by forward kinematics with the arm-swing table (eq. 8-10), where it is
known to work.

The table is learnt from fully TRACKED frames, and scored on them too: before a TRACKED
frame is learnt, the table's prediction from an earlier swing is compared with the TRACKED
wrist. Its wrist replaces the tracker's only while that error is small (a periodic motion,
as the paper's walking swing); a TRACKED wrist is never replaced.
"""

from typing import Optional

import numpy as np

from kinhand_ros.core import kinematics
from kinhand_ros.core.arm_following import on_arm
from kinhand_ros.core.arm_state import ArmState, norm, tracker_estimate
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.hand_cut import ArmPoints
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.swing_table import SwingHalf
from kinhand_ros.core.types import BodySkeleton, JointEstimate, Method

# Smoothing of the upper-arm angle's rate, which says which half of the swing the arm is in.
_ALPHA_RATE_SMOOTHING = 0.5
_ALPHA_RATE_DEADBAND = np.radians(0.3)
# The swing table's wrist is used only while its error on TRACKED frames is below this.
_TABLE_TRUST_M = 0.06
# A swing-table bin is tested only against TRACKED frames at least this long after it learnt.
_TABLE_TEST_AGE_S = 0.3
_TRACKED = int(TrackingState.TRACKED)
# Enum members as plain constants (a lookup on the class costs more than the arithmetic).
_PASSED_THROUGH = Method.PASSED_THROUGH
_TRACKER_FALLBACK = Method.TRACKER_FALLBACK
_KINEMATICS = Method.KINEMATICS


def learn_swing(state: ArmState, config: CorrectorConfig, chain: ArmChain,
                skeleton: BodySkeleton, usable: np.ndarray, upper_frame: np.ndarray,
                alpha: float, stamp_s: float) -> bool:
    """Follow the swing half and learn from a fully TRACKED arm; True when it is one."""
    positions, states = skeleton.positions, skeleton.states
    shoulder, elbow = positions[chain.shoulder], positions[chain.elbow]
    _update_half(state, alpha)
    tracked_wrist = positions[chain.wrist]
    all_tracked = bool(usable[chain.wrist] and states[chain.shoulder] == _TRACKED
                       and states[chain.elbow] == _TRACKED
                       and states[chain.wrist] == _TRACKED)
    if all_tracked and state.forearm.add(elbow, tracked_wrist):
        local = kinematics.forearm_local(upper_frame, elbow, tracked_wrist)
        if local is not None:
            _check_table(state, config, alpha, elbow, upper_frame, tracked_wrist, stamp_s)
            beta = kinematics.paper_forearm_angle(shoulder, elbow, tracked_wrist)
            state.table.update(alpha, state.half, beta, local, stamp_s)
    return all_tracked


def table_trusted(state: ArmState, config: CorrectorConfig) -> bool:
    """Whether the swing table's wrist beat the threshold on recent TRACKED frames."""
    return (len(state.table_errors) >= config.forearm_min_samples
            and state.table_errors.median() <= _TABLE_TRUST_M)


def choose_wrist(state: ArmState, config: CorrectorConfig, chain: ArmChain,
                 skeleton: BodySkeleton, usable: np.ndarray, upper_frame: np.ndarray,
                 alpha: float, forearm_length: float,
                 stamp_s: float) -> tuple[np.ndarray, Method, str]:
    """The wrist: the TRACKED one when it is consistent, else forward kinematics.

    Forward kinematics replaces the tracker's wrist only where the swing table has
    shown on earlier TRACKED frames that it predicts this arm's wrist; otherwise the
    tracker's own wrist is passed on.
    """
    positions, states = skeleton.positions, skeleton.states
    elbow, tracked = positions[chain.elbow], positions[chain.wrist]
    if usable[chain.wrist]:
        if states[chain.wrist] == _TRACKED:
            # A TRACKED wrist is never replaced; an unexpected forearm length is noted.
            consistent = (abs(norm(tracked - elbow) - forearm_length)
                          <= config.wrist_tolerance_m)
            reason = '' if consistent else 'forearm_length_off'
            return tracked.copy(), _PASSED_THROUGH, reason
        if not table_trusted(state, config):
            return tracked.copy(), _TRACKER_FALLBACK, 'swing_table_unproven'
    entry = state.table.lookup(alpha, state.half, stamp_s)
    if entry is not None:
        wrist = kinematics.wrist_from_local(elbow, upper_frame, entry.local, forearm_length)
        if wrist is not None:
            reason = '' if entry.half == state.half else 'other_swing_half'
            return wrist, _KINEMATICS, reason
    direction = kinematics.unit(tracked - elbow) if usable[chain.wrist] else None
    if direction is not None:
        return elbow + forearm_length * direction, _KINEMATICS, 'no_swing_entry'
    return (elbow + forearm_length * upper_frame[0], _KINEMATICS,
            'no_swing_entry_straight_arm')


def kinematic_wrist_off_arm(state: ArmState, skeleton: BodySkeleton, chain: ArmChain,
                            usable: np.ndarray, wrist: np.ndarray, wrist_reason: str,
                            arm: Optional[ArmPoints]) -> Optional[JointEstimate]:
    """The tracker's wrist where the kinematic ``wrist`` is no better a guess (None: it is).

    Forward kinematics predicts the wrist from the upper arm alone; one that lands on no
    pixel of the ``arm`` (a gesture the swing table never saw), or one that is only the
    tracker's wrist rescaled (no swing-table entry), is no better than the tracker's own.
    """
    if not usable[chain.wrist]:
        return None
    if wrist_reason == 'no_swing_entry':
        # Only the tracker's own wrist rescaled to the forearm: it searched the hand, but
        # it is no better a wrist than the tracker's.
        return tracker_estimate(skeleton, chain.wrist, usable, 'no_swing_entry')
    errors = state.table_errors
    if len(errors) and norm(wrist - skeleton.positions[chain.wrist]) <= errors.median():
        # The guess lies within the table's own error (on TRACKED frames) of its wrist:
        # nothing shows it wrong.
        return tracker_estimate(skeleton, chain.wrist, usable, 'tracker_agrees')
    if arm is None or on_arm(arm, wrist):
        return None
    return tracker_estimate(skeleton, chain.wrist, usable, 'kinematic_wrist_off_arm')


def _check_table(state: ArmState, config: CorrectorConfig, alpha: float, elbow: np.ndarray,
                 upper_frame: np.ndarray, tracked_wrist: np.ndarray,
                 stamp_s: float) -> None:
    """Score the swing table's wrist against a TRACKED wrist before learning from it."""
    # Only a prediction from an earlier swing tests the table: the bin learned from the
    # last few frames repeats them.
    if stamp_s - state.table.updated_s(alpha, state.half) < _TABLE_TEST_AGE_S:
        return
    entry = state.table.lookup(alpha, state.half, stamp_s)
    if entry is None:
        return
    length = state.forearm.length() or config.default_forearm_m
    predicted = kinematics.wrist_from_local(elbow, upper_frame, entry.local, length)
    if predicted is not None:
        state.table_errors.append(norm(predicted - tracked_wrist))


def _update_half(state: ArmState, alpha: float) -> None:
    if state.previous_alpha is not None:
        rate = alpha - state.previous_alpha
        state.alpha_rate += _ALPHA_RATE_SMOOTHING * (rate - state.alpha_rate)
        if state.alpha_rate > _ALPHA_RATE_DEADBAND:
            state.half = SwingHalf.FORWARD
        elif state.alpha_rate < -_ALPHA_RATE_DEADBAND:
            state.half = SwingHalf.BACKWARD
    state.previous_alpha = alpha
