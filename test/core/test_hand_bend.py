"""Tests of kinhand_ros.core.hand_bend: the hand's bend carried from the last TRACKED frame."""

import math

import numpy as np
import pytest

from kinhand_ros.core.hand_bend import (BENT_REASON, MAX_SEARCH_AREA_M2, MAX_SEARCH_BEYOND_M,
                                        MIN_SEARCH_AREA_M2, MIN_SEARCH_BEND_DEG,
                                        SEARCH_BENT_REASON, bend_of, carried_direction,
                                        hand_at_bend)
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.hand_track import MAX_TRACK_AGE_S, HandTrack
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, Intrinsics, JointEstimate, Method

CHAIN = ARMS[Side.LEFT]
ELBOW = np.array([0.2, 0.0, 2.0])
WRIST = ELBOW + np.array([0.25, 0.0, 0.0])
# The hand bent 45 degrees down from the forearm.
HAND = WRIST + 0.08 * np.array([np.sqrt(0.5), np.sqrt(0.5), 0.0])
GUESS = np.array([0.1, 0.4, 2.0])
CUT = np.array([0.5, 0.06, 2.0])
# A grid on which a pixel at the hands' depth (2 m) is 1 cm^2 of surface.
GRID = Intrinsics(200.0, 200.0, 160.0, 120.0, 320, 240)
HALF_GRID = Intrinsics(100.0, 100.0, 80.0, 60.0, 160, 120)    # the same camera, decimated by 2


def pixels_of(area_m2: float) -> int:
    """The pixels of ``GRID`` that cover at least ``area_m2`` at 2 m."""
    return math.ceil(round(area_m2 / 1e-4, 6))


def skeleton(state: TrackingState, hand: np.ndarray = HAND) -> BodySkeleton:
    positions = np.zeros((25, 3))
    positions[:, 2] = 2.0
    positions[CHAIN.elbow], positions[CHAIN.wrist], positions[CHAIN.hand] = ELBOW, WRIST, hand
    states = np.full(25, int(TrackingState.TRACKED), np.uint8)
    states[CHAIN.wrist] = states[CHAIN.hand] = int(state)
    return BodySkeleton(1, positions, states)


def agreed(wrist: np.ndarray = WRIST, reason: str = 'tracker_hand_agrees') -> ArmResult:
    return ArmResult(Side.LEFT, JointEstimate(wrist, Method.KINEMATICS, 'frozen_guess'),
                     JointEstimate(GUESS, Method.DEPTH_REFINED, reason))


class Cutter:
    """A stand-in for the paper's cut: records what it was asked, answers ``CUT``."""

    def __init__(self) -> None:
        self.calls = []

    def __call__(self, wrist, direction):
        self.calls.append((wrist, direction))
        return HandCut(CUT, 40, 0.1)


def run(track: HandTrack, body: BodySkeleton, result: ArmResult, stamp_s: float,
        cutter: Cutter) -> ArmResult:
    return hand_at_bend(track, body, np.ones(25, bool), CHAIN, result, stamp_s, cutter, GRID)


def test_the_bend_turns_with_the_forearm():
    bend = bend_of(ELBOW, WRIST, HAND, 1.0)
    np.testing.assert_allclose(bend.hand, [np.sqrt(0.5), np.sqrt(0.5), 0.0])
    np.testing.assert_allclose(bend.forearm, [1.0, 0.0, 0.0])
    # The forearm turned 90 degrees (now pointing down): the hand turns with it.
    raised = ELBOW + np.array([0.0, 0.25, 0.0])
    np.testing.assert_allclose(carried_direction(bend, ELBOW, raised),
                               [-np.sqrt(0.5), np.sqrt(0.5), 0.0], atol=1e-12)
    # Unturned, the bend is the hand's own direction; a forearm reversed reverses it.
    np.testing.assert_allclose(carried_direction(bend, ELBOW, WRIST), bend.hand)
    np.testing.assert_allclose(carried_direction(bend, ELBOW, 2 * ELBOW - WRIST), -bend.hand)


def test_a_bend_needs_a_forearm_and_a_hand():
    assert bend_of(ELBOW, ELBOW + 0.01, HAND, 0.0) is None
    assert bend_of(ELBOW, WRIST, WRIST + 0.001, 0.0) is None
    bend = bend_of(ELBOW, WRIST, HAND, 0.0)
    assert carried_direction(bend, ELBOW, ELBOW) is None


def test_a_frozen_guess_agreed_with_is_cut_along_the_carried_bend():
    track, cutter = HandTrack(), Cutter()
    tracked = skeleton(TrackingState.TRACKED)
    result = ArmResult(Side.LEFT, JointEstimate(WRIST, Method.PASSED_THROUGH),
                       JointEstimate(HAND, Method.DEPTH_CENTROID))
    assert run(track, tracked, result, 10.0, cutter) is result   # learns the bend only
    lost = skeleton(TrackingState.INFERRED, GUESS)
    # The first lost frame's guess is new; the next repeats it: a frozen guess.
    assert run(track, lost, agreed(), 10.1, cutter).hand.reason == 'tracker_hand_agrees'
    out = run(track, lost, agreed(), 10.2, cutter)
    assert out.hand.reason == BENT_REASON and out.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_array_equal(out.hand.position, CUT)
    assert out.hand_pixel_count == 40
    wrist, direction = cutter.calls[-1]
    np.testing.assert_array_equal(wrist, WRIST)
    np.testing.assert_allclose(direction, [np.sqrt(0.5), np.sqrt(0.5), 0.0])


@pytest.mark.parametrize('case', ['moving', 'other_reason', 'stale', 'no_bend'])
def test_the_bend_is_used_only_for_a_frozen_guess_agreed_with_soon_after_a_tracked_frame(case):
    track, cutter = HandTrack(), Cutter()
    if case != 'no_bend':
        result = ArmResult(Side.LEFT, JointEstimate(WRIST, Method.PASSED_THROUGH),
                           JointEstimate(HAND, Method.DEPTH_CENTROID))
        run(track, skeleton(TrackingState.TRACKED), result, 10.0, cutter)
    stamp = 10.0 + (MAX_TRACK_AGE_S + 0.1 if case == 'stale' else 0.2)
    reason = '' if case == 'other_reason' else 'tracker_hand_agrees'
    run(track, skeleton(TrackingState.INFERRED, GUESS), agreed(), stamp - 0.05, cutter)
    guess = GUESS + (0.001 if case == 'moving' else 0.0)
    result = agreed(reason=reason)
    assert run(track, skeleton(TrackingState.INFERRED, guess), result, stamp, cutter) is result
    assert cutter.calls == []


def test_no_cut_leaves_the_result_and_a_forgotten_track_forgets_the_bend():
    track = HandTrack()
    result = ArmResult(Side.LEFT, JointEstimate(WRIST, Method.PASSED_THROUGH),
                       JointEstimate(HAND, Method.DEPTH_CENTROID))
    run(track, skeleton(TrackingState.TRACKED), result, 10.0, Cutter())
    lost = skeleton(TrackingState.INFERRED, GUESS)
    run(track, lost, agreed(), 10.1, Cutter())
    out = hand_at_bend(track, lost, np.ones(25, bool), CHAIN, agreed(), 10.2,
                       lambda wrist, direction: None)
    assert out.hand.reason == 'tracker_hand_agrees'
    track.reset()
    assert track.bend is None and track.last_guess is None


def searched(method: Method = Method.DEPTH_CENTROID,
             pixels: int = pixels_of(MIN_SEARCH_AREA_M2), hand: np.ndarray = GUESS) -> ArmResult:
    return ArmResult(Side.LEFT, JointEstimate(WRIST, Method.KINEMATICS, 'frozen_guess'),
                     JointEstimate(hand, method), hand_pixel_count=pixels)


def bent_track(degrees: float, stamp_s: float = 10.0) -> HandTrack:
    """A track that saw the hand bent ``degrees`` off the forearm at ``stamp_s``."""
    track = HandTrack()
    angle = np.radians(degrees)
    hand = WRIST + 0.08 * np.array([np.cos(angle), np.sin(angle), 0.0])
    result = ArmResult(Side.LEFT, JointEstimate(WRIST, Method.PASSED_THROUGH),
                       JointEstimate(hand, Method.DEPTH_CENTROID))
    run(track, skeleton(TrackingState.TRACKED, hand), result, stamp_s, Cutter())
    return track


def test_a_lost_search_hand_is_cut_along_a_carried_bend_far_off_the_forearm():
    cutter = Cutter()
    out = run(bent_track(45.0), skeleton(TrackingState.INFERRED, GUESS), searched(), 10.2,
              cutter)
    assert out.hand.reason == SEARCH_BENT_REASON and out.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_array_equal(out.hand.position, CUT)
    wrist, direction = cutter.calls[-1]
    np.testing.assert_array_equal(wrist, WRIST)
    np.testing.assert_allclose(direction, [np.sqrt(0.5), np.sqrt(0.5), 0.0])


def test_a_search_hand_is_measured_by_its_surface_not_its_pixel_count():
    lost = skeleton(TrackingState.INFERRED, GUESS)
    small = searched(pixels=pixels_of(MIN_SEARCH_AREA_M2 / 4))   # a quarter of the surface
    assert run(bent_track(45.0), lost, small, 10.2, Cutter()) is small
    # On a grid decimated by 2 each pixel covers four times the surface.
    out = hand_at_bend(bent_track(45.0), lost, np.ones(25, bool), CHAIN, small, 10.2,
                       Cutter(), HALF_GRID)
    assert out.hand.reason == SEARCH_BENT_REASON
    # Without the grid's intrinsics no search hand is cut along the bend.
    assert hand_at_bend(bent_track(45.0), lost, np.ones(25, bool), CHAIN, searched(), 10.2,
                        Cutter()).hand.reason == ''


@pytest.mark.parametrize('case', ['straight', 'tracked', 'refined', 'stale', 'far_out',
                                  'whole_hand'])
def test_a_search_hand_is_left_where_the_bend_is_small_old_the_hand_tracked_or_far_out(case):
    cutter = Cutter()
    track = bent_track(MIN_SEARCH_BEND_DEG - 2.0 if case == 'straight' else 45.0)
    stamp = 10.0 + (MAX_TRACK_AGE_S + 0.1 if case == 'stale' else 0.2)
    state = TrackingState.TRACKED if case == 'tracked' else TrackingState.INFERRED
    # Far out: found farther beyond the wrist along the forearm than a bent hand reaches.
    far = WRIST + np.array([MAX_SEARCH_BEYOND_M + 0.01, 0.03, 0.0])
    hand = far if case == 'far_out' else GUESS
    result = searched(Method.DEPTH_REFINED if case == 'refined' else Method.DEPTH_CENTROID,
                      pixels_of(MAX_SEARCH_AREA_M2 if case == 'whole_hand'
                                else MIN_SEARCH_AREA_M2), hand)
    assert run(track, skeleton(state, GUESS), result, stamp, cutter) is result
    assert cutter.calls == []
