"""Tests of core/pulled_guess_pair.py: whether the hand and wrist guesses move as one pair."""

import numpy as np

from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.pulled_guess_pair import (MAX_FRAME_GAP_S, MAX_OFFSET_STEP_M,
                                                MIN_STEADY_FRAMES, GuessPair, steady_offset)
from kinhand_ros.core.types import BodySkeleton

ARM = ARMS[Side.LEFT]
HIP = np.array([-0.10, 0.45, 2.05])
WRIST = np.array([-0.45, -0.10, 1.90])
HAND = np.array([-0.48, -0.15, 1.87])
USABLE = np.ones(JOINT_COUNT, bool)
FRAME_S = 1.0 / 30.0


def body(wrist_share: float, hand_share: float, jitter=np.zeros((2, 3))) -> BodySkeleton:
    """The wrist and the hand pulled their shares toward the hip, moved by jitter (2, 3)."""
    positions = np.zeros((JOINT_COUNT, 3))
    positions[ARM.wrist] = WRIST + wrist_share * (HIP - WRIST) + jitter[0]
    positions[ARM.hand] = HAND + hand_share * (HIP - HAND) + jitter[1]
    states = np.full(JOINT_COUNT, int(TrackingState.INFERRED), np.uint8)
    return BodySkeleton(1, positions, states)


def test_a_pair_pulled_alike_is_steady():
    pair = GuessPair()
    for k in range(20):
        share = 0.4 * (1.0 - np.exp(-k / 10.0))
        steady = pair.observe(body(share, share), ARM, USABLE, k * FRAME_S)
        assert steady == (k >= MIN_STEADY_FRAMES)      # the first frame has nothing to go by


def test_a_jittered_pair_is_not():
    pair, rng = GuessPair(), np.random.default_rng(3)
    steady = [pair.observe(body(0.2, 0.3, rng.normal(0.0, 0.015, (2, 3))), ARM, USABLE,
                           k * FRAME_S) for k in range(100)]
    assert sum(steady) <= 3, sum(steady)


def test_a_jump_of_the_gap_or_a_turn_is_not_steady():
    offset = HAND - WRIST
    along = offset / np.linalg.norm(offset)
    assert steady_offset(offset, offset - 0.8 * MAX_OFFSET_STEP_M * along)
    assert not steady_offset(offset, offset - 1.2 * MAX_OFFSET_STEP_M * along)
    across = np.cross(along, [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across)
    assert steady_offset(offset, offset + 0.8 * MAX_OFFSET_STEP_M * across)
    assert not steady_offset(offset, offset + 1.2 * MAX_OFFSET_STEP_M * across)


def test_the_last_offset_must_be_recent_and_a_frame_seen_twice_keeps_its_answer():
    pair = GuessPair()
    for k in range(MIN_STEADY_FRAMES + 1):
        steady = pair.observe(body(0.1, 0.1), ARM, USABLE, k * FRAME_S)
    assert steady
    late = MIN_STEADY_FRAMES * FRAME_S + 2 * MAX_FRAME_GAP_S
    assert not pair.observe(body(0.1, 0.1), ARM, USABLE, late)     # a gap: start again
    for k in range(1, MIN_STEADY_FRAMES + 1):
        steady = pair.observe(body(0.1, 0.1), ARM, USABLE, late + k * FRAME_S)
    assert steady
    assert pair.observe(body(0.1, 0.1), ARM, USABLE, late + MIN_STEADY_FRAMES * FRAME_S)
    usable = USABLE.copy()
    usable[ARM.hand] = False
    assert not pair.observe(body(0.1, 0.1), ARM, usable, late + 5 * FRAME_S)
