"""Tests of kinhand_ros.core.hand_fusion: a TRACKED hand passed, refined or replaced."""

import numpy as np
import pytest

from kinhand_ros.core import kinematics
from kinhand_ros.core.arm_state import ArmState
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.hand_fusion import fuse, off_centre, wants_cut
from kinhand_ros.core.swing_table import SwingTable
from kinhand_ros.core.types import Method

CONFIG = CorrectorConfig()
# The arm points down the image; the arm frame's rows are then (along, across, depth-ish).
AXIS = np.array([0.0, 1.0, 0.0])
TRACKED = np.array([0.1, 0.3, 2.0])
# A centroid 2.5 cm deep of the tracker: what a hand resting on the lap gives.
DEEP = TRACKED + np.array([0.0, 0.0, 0.025])
HAND_PIXELS = 200


def _state() -> ArmState:
    return ArmState(SwingTable(), kinematics.ForearmLengthEstimator(3))


def _no_contact() -> float:
    return 0.0


def _touching() -> float:
    return 0.6


def _cut(gap: np.ndarray) -> HandCut:
    return HandCut(TRACKED + gap, HAND_PIXELS, 0.08)


def _learn_gaps(state: ArmState, gap: np.ndarray, count: int) -> None:
    for _ in range(count):
        off_centre(state, CONFIG, TRACKED, AXIS, _cut(gap))


def test_a_free_hand_the_depth_disagrees_with_is_replaced():
    hand = fuse(_state(), CONFIG, TRACKED, DEEP, AXIS, HAND_PIXELS, _no_contact)
    assert hand.reason == 'tracker_disagrees' and hand.method == Method.DEPTH_CENTROID
    np.testing.assert_allclose(hand.position, DEEP)


def test_a_touching_hand_keeps_a_tracker_not_shown_off_centre():
    state = _state()
    hand = fuse(state, CONFIG, TRACKED, DEEP, AXIS, HAND_PIXELS, _touching)
    assert hand.reason == 'hand_touching' and hand.method == Method.PASSED_THROUGH
    np.testing.assert_array_equal(hand.position, TRACKED)
    # Nor is the surface's pull learnt as the tracker's steady offset.
    assert len(state.tracker_offsets) == 0


def test_a_touching_hand_is_not_refined_by_the_steady_offset():
    state = _state()
    offset = np.array([0.0, 0.0, 0.008])
    for _ in range(CONFIG.forearm_min_samples):
        fuse(state, CONFIG, TRACKED, TRACKED + offset, AXIS, HAND_PIXELS, _no_contact)
    free = fuse(state, CONFIG, TRACKED, TRACKED + offset, AXIS, HAND_PIXELS, _no_contact)
    assert free.reason == 'tracker_offset'
    touching = fuse(state, CONFIG, TRACKED, TRACKED + offset, AXIS, HAND_PIXELS, _touching)
    assert touching.reason == 'hand_touching'
    np.testing.assert_array_equal(touching.position, TRACKED)


def test_contact_is_measured_only_where_the_hand_would_move():
    calls = []

    def counted() -> float:
        calls.append(1)
        return 0.6

    state = _state()
    agreeing = fuse(state, CONFIG, TRACKED, TRACKED + 0.001, AXIS, HAND_PIXELS, counted)
    assert agreeing.reason == 'agrees_with_depth' and not calls
    far = fuse(state, CONFIG, TRACKED, TRACKED + np.array([0.0, 0.0, 0.2]), AXIS, HAND_PIXELS,
               counted)
    assert far.reason == 'depth_implausible' and not calls


def test_a_touching_hand_of_an_off_centre_tracker_follows_the_depth():
    state = _state()
    _learn_gaps(state, np.array([0.0, 0.0, 0.03]), CONFIG.forearm_min_samples)
    assert state.hand_off_centre
    hand = fuse(state, CONFIG, TRACKED, DEEP, AXIS, HAND_PIXELS, _touching)
    assert hand.reason == 'tracker_disagrees'


def test_a_steady_gap_along_the_arm_alone_is_not_an_off_centre_tracker():
    # A hand resting on a surface: its cut is off along the arm, not across it.
    state = _state()
    _learn_gaps(state, np.array([0.0, -0.028, 0.0]), 60)
    assert not state.hand_off_centre
    assert off_centre(state, CONFIG, TRACKED, AXIS, _cut(np.array([0.0, -0.028, 0.0]))) is None


def test_a_steady_gap_across_the_arm_shows_an_off_centre_tracker():
    state = _state()
    gap = np.array([0.03, 0.0, 0.0])
    _learn_gaps(state, gap, CONFIG.forearm_min_samples - 1)
    assert not state.hand_off_centre
    hand = off_centre(state, CONFIG, TRACKED, AXIS, _cut(gap))
    assert hand.reason == 'tracker_off_hand_centre' and hand.method == Method.DEPTH_CENTROID
    np.testing.assert_allclose(hand.position, TRACKED + gap)


def test_a_smaller_gap_across_the_arm_needs_a_full_window():
    state = _state()
    gap = np.array([0.0, 0.005, 0.02])          # 2.06 cm long, 2.0 cm of it across the arm
    _learn_gaps(state, gap, 59)
    assert not state.hand_off_centre
    _learn_gaps(state, gap, 1)
    assert state.hand_off_centre


def test_an_off_centre_tracker_is_released_only_below_the_release_gap():
    state = _state()
    _learn_gaps(state, np.array([0.0, 0.0, 0.03]), 60)
    assert state.hand_off_centre
    # Its gap settled over a full window, a dip to 1.2 cm across (a gesture changing) keeps
    # it, and so does one to 0.6 cm (the Kinect v1 SDK's in a fast swing on real depth).
    _learn_gaps(state, np.array([0.0, 0.0, 0.012]), 60)
    assert state.hand_off_centre
    _learn_gaps(state, np.array([0.0, 0.0, 0.006]), 60)
    assert state.hand_off_centre
    _learn_gaps(state, np.array([0.0, 0.0, 0.002]), 60)
    assert not state.hand_off_centre


def test_a_tracker_set_off_centre_by_its_first_cuts_is_released_within_its_window():
    state = _state()
    _learn_gaps(state, np.array([0.0, 0.0, 0.03]), CONFIG.forearm_min_samples)
    assert state.hand_off_centre
    _learn_gaps(state, np.array([0.0, 0.0, 0.006]), 20)
    assert not state.hand_off_centre


def test_an_implausibly_far_cut_is_not_taken():
    state = _state()
    _learn_gaps(state, np.array([0.0, 0.0, 0.03]), 10)
    assert off_centre(state, CONFIG, TRACKED, AXIS, _cut(np.array([0.0, 0.4, 0.0]))) is None
    assert off_centre(state, CONFIG, TRACKED, AXIS, None) is None


@pytest.mark.parametrize('gap, every_frame', [(np.array([0.0, 0.0, 0.002]), False),
                                              (np.array([0.0, 0.0, 0.01]), True)])
def test_cuts_are_paced_once_the_tracker_is_clearly_a_visible_centre_one(gap, every_frame):
    state = _state()
    _learn_gaps(state, gap, 10)
    wanted = [wants_cut(state, CONFIG) for _ in range(8)]
    assert all(wanted) == every_frame
    assert sum(wanted) >= 2


def test_a_far_segment_is_believed_over_an_off_centre_tracker():
    far_segment = TRACKED + np.array([0.0, 0.0, 0.06])
    trusted = fuse(_state(), CONFIG, TRACKED, far_segment, AXIS, HAND_PIXELS, _no_contact)
    assert trusted.reason == 'depth_implausible'
    np.testing.assert_array_equal(trusted.position, TRACKED)
    state = _state()
    _learn_gaps(state, np.array([0.0, 0.0, 0.03]), CONFIG.forearm_min_samples)
    hand = fuse(state, CONFIG, TRACKED, far_segment, AXIS, HAND_PIXELS, _no_contact)
    assert hand.reason == 'tracker_disagrees'
    np.testing.assert_allclose(hand.position, far_segment)
