"""Tests of core/inferred_wrist.py: the tracker's INFERRED wrist put at the forearm length."""

import numpy as np
import pytest

from kinhand_ros.core import kinematics
from kinhand_ros.core.arm_state import ArmState
from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.inferred_wrist import (AT_FOREARM, FROZEN, FROZEN_BEND, FROZEN_CARRIED,
                                            FROZEN_EXTRAPOLATED, WristMemory, at_forearm,
                                            extrapolated, final_wrist,
                                            frozen_on_depth, settle_inferred_wrist, steadied,
                                            unfreeze)
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.pulled_wrist import UNPULLED
from kinhand_ros.core.swing_table import SwingTable
from kinhand_ros.core.types import BodySkeleton, Intrinsics, JointEstimate, Method

ARM = ARMS[Side.LEFT]
ELBOW = np.array([0.2, 0.0, 2.0])
FOREARM_M = 0.25


def forearm(lengths=(0.25, 0.26, 0.24, 0.25, 0.25, 0.26, 0.24), repeat=5):
    """A forearm estimator that learnt ``lengths`` (``repeat`` times) from TRACKED frames."""
    estimator = kinematics.ForearmLengthEstimator(min_samples=5)
    for length in lengths * repeat:
        estimator.add(np.zeros(3), np.array([0.0, length, 0.0]))
    return estimator


def skeleton(wrist, wrist_state=TrackingState.INFERRED, elbow_state=TrackingState.TRACKED):
    """A body whose left elbow is at ELBOW and left wrist at ``wrist``."""
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 2.0
    positions[ARM.elbow] = ELBOW
    positions[ARM.wrist] = wrist
    states = np.full(JOINT_COUNT, int(TrackingState.TRACKED), dtype=np.uint8)
    states[ARM.wrist] = int(wrist_state)
    states[ARM.elbow] = int(elbow_state)
    return BodySkeleton(1, positions, states)


def passed_on(body, reason='swing_table_unproven'):
    return JointEstimate(body.positions[ARM.wrist].copy(), Method.TRACKER_FALLBACK, reason)


USABLE = np.ones(JOINT_COUNT, dtype=bool)


def test_at_forearm_keeps_the_direction_and_sets_the_length():
    moved = at_forearm(ELBOW, ELBOW + np.array([0.0, 0.6, 0.8]), FOREARM_M)
    np.testing.assert_allclose(moved, ELBOW + FOREARM_M * np.array([0.0, 0.6, 0.8]))
    assert at_forearm(ELBOW, ELBOW, FOREARM_M) is None
    assert at_forearm(ELBOW, ELBOW + 0.1, float('nan')) is None


def test_a_guess_pulled_toward_the_hip_comes_back_to_the_forearm_length():
    truth = ELBOW + FOREARM_M * np.array([0.0, 1.0, 0.0])
    guess = ELBOW + 0.45 * np.array([0.0, 1.0, 0.0]) + np.array([0.02, 0.0, 0.0])
    body = skeleton(guess)
    settled = settle_inferred_wrist(passed_on(body), body, ARM, USABLE, forearm())
    assert settled.method == Method.KINEMATICS and settled.reason == AT_FOREARM
    assert np.linalg.norm(settled.position - ELBOW) == pytest.approx(0.25)
    assert np.linalg.norm(settled.position - truth) < np.linalg.norm(guess - truth) / 5


def test_a_guess_at_the_forearm_length_is_left_alone():
    body = skeleton(ELBOW + np.array([0.0, 0.28, 0.0]))
    estimate = passed_on(body)
    assert settle_inferred_wrist(estimate, body, ARM, USABLE, forearm()) is estimate


def test_the_margin_follows_the_tracked_lengths_scatter():
    body = skeleton(ELBOW + np.array([0.0, 0.36, 0.0]))
    estimate = passed_on(body)
    steady = settle_inferred_wrist(estimate, body, ARM, USABLE, forearm())
    scattered = forearm((0.25, 0.13, 0.37, 0.25, 0.14, 0.36, 0.25, 0.15, 0.35, 0.25), 3)
    assert steady.reason == AT_FOREARM
    assert settle_inferred_wrist(estimate, body, ARM, USABLE, scattered) is estimate


@pytest.mark.parametrize('case', ['tracked_wrist', 'inferred_elbow', 'not_learnt',
                                  'few_frames', 'other_method', 'unusable_wrist'])
def test_only_a_passed_on_inferred_guess_from_a_tracked_elbow_is_moved(case):
    guess = ELBOW + np.array([0.0, 0.45, 0.0])
    body = skeleton(guess, TrackingState.TRACKED if case == 'tracked_wrist'
                    else TrackingState.INFERRED,
                    TrackingState.INFERRED if case == 'inferred_elbow'
                    else TrackingState.TRACKED)
    estimate = passed_on(body)
    if case == 'other_method':
        estimate = JointEstimate(guess, Method.DEPTH_REFINED, 'wrist_on_arm')
    usable = USABLE.copy()
    usable[ARM.wrist] = case != 'unusable_wrist'
    learnt = {'not_learnt': forearm((0.25,) * 3, 1),
              'few_frames': forearm((0.25,) * 10, 1)}.get(case, forearm())
    assert settle_inferred_wrist(estimate, body, ARM, usable, learnt) is estimate


def upper_frame():
    """The upper-arm frame of a left arm hanging straight down beside a facing body."""
    return kinematics.upper_arm_frame(ELBOW - np.array([0.0, 0.3, 0.0]), ELBOW, np.eye(3))


def test_a_guess_that_does_not_move_is_frozen_and_the_tracked_bend_is_remembered():
    memory = WristMemory()
    bend = np.array([0.0, 0.6, -0.8])
    tracked = skeleton(ELBOW + FOREARM_M * bend, TrackingState.TRACKED)
    assert not memory.observe(tracked, ARM, upper_frame())
    np.testing.assert_allclose(upper_frame().T @ memory.tracked_local, bend, atol=1e-12)
    jittered = skeleton(ELBOW + FOREARM_M * bend + np.array([0.0, 0.008, 0.0]))
    assert not memory.observe(jittered, ARM, upper_frame())    # within the jitter, arm still
    assert memory.observe(jittered, ARM, upper_frame())        # the same place: frozen
    moved = skeleton(ELBOW + FOREARM_M * bend + np.array([0.0, 0.04, 0.0]))
    assert not memory.observe(moved, ARM, upper_frame())


def test_a_frozen_guess_is_averaged_with_the_last_tracked_bend():
    memory = WristMemory(tracked_local=upper_frame() @ np.array([0.0, 0.6, -0.8]))
    body = skeleton(ELBOW + np.array([0.0, 0.25, 0.0]))
    blended = unfreeze(passed_on(body), body, ARM, memory, upper_frame(), FOREARM_M)
    bent = ELBOW + FOREARM_M * np.array([0.0, 0.6, -0.8])
    assert blended.method == Method.KINEMATICS and blended.reason == FROZEN
    np.testing.assert_allclose(blended.position, 0.5 * (body.positions[ARM.wrist] + bent))


def test_a_guess_frozen_for_four_frames_gives_way_to_the_tracked_bend():
    bend = np.array([0.0, 0.6, -0.8])
    memory = WristMemory()
    memory.observe(skeleton(ELBOW + FOREARM_M * bend, TrackingState.TRACKED), ARM,
                   upper_frame())
    body = skeleton(ELBOW + np.array([0.0, 0.25, 0.0]))
    bent = ELBOW + FOREARM_M * bend
    for frame in range(1, 7):
        assert memory.observe(body, ARM, upper_frame()) == (frame > 1)
        wrist = unfreeze(passed_on(body), body, ARM, memory, upper_frame(), FOREARM_M)
        if frame < 2:
            continue
        share = 0.5 if memory.frozen_frames < 4 else 0.0
        np.testing.assert_allclose(wrist.position,
                                   share * body.positions[ARM.wrist] + (1 - share) * bent)
    assert memory.frozen_frames == 5
    memory.observe(skeleton(ELBOW + FOREARM_M * bend, TrackingState.TRACKED), ARM,
                   upper_frame())
    assert memory.frozen_frames == 0


@pytest.mark.parametrize('case', ['depth_wrist', 'no_bend', 'inferred_elbow', 'no_length'])
def test_only_a_wrist_made_from_a_frozen_guess_is_unfrozen(case):
    memory = WristMemory(None if case == 'no_bend'
                         else upper_frame() @ np.array([0.0, 0.6, -0.8]))
    body = skeleton(ELBOW + np.array([0.0, 0.25, 0.0]), TrackingState.INFERRED,
                    TrackingState.INFERRED if case == 'inferred_elbow'
                    else TrackingState.TRACKED)
    estimate = passed_on(body)
    if case == 'depth_wrist':
        estimate = JointEstimate(estimate.position, Method.DEPTH_REFINED, 'wrist_on_arm')
    length = None if case == 'no_length' else FOREARM_M
    assert unfreeze(estimate, body, ARM, memory, upper_frame(), length) is estimate


def test_the_last_wrist_put_out_predicts_the_next_carried_with_the_elbow():
    memory = WristMemory()
    assert memory.predicted(ELBOW, 1.0) is None
    memory.put_out(ELBOW + [0.0, 0.25, 0.0], ELBOW, 1.0)
    moved_elbow = ELBOW + [0.02, 0.0, 0.0]
    np.testing.assert_allclose(memory.predicted(moved_elbow, 1.033),
                               moved_elbow + [0.0, 0.25, 0.0])
    assert memory.predicted(moved_elbow, 1.2) is None           # too old
    assert memory.predicted(moved_elbow, 1.0) is None           # not a later frame


def test_the_final_wrist_blends_a_frozen_guess_and_remembers_what_it_put_out():
    state = ArmState(SwingTable(), forearm())
    state.wrist_memory.tracked_local = upper_frame() @ np.array([0.0, 0.6, -0.8])
    body = skeleton(ELBOW + np.array([0.0, 0.25, 0.0]))
    state.wrist_memory.guess_test.observe(body.positions[ARM.wrist], False)   # frozen
    depth = np.zeros((424, 512), np.float32)
    region = BodyRegion(Roi(0, 0, 424, 512), depth > 0, depth, 'body_index', depth)
    wrist = final_wrist(passed_on(body), body, ARM, USABLE, state, upper_frame(),
                        JointEstimate(ELBOW + [0.0, 0.33, 0.0], Method.DEPTH_CENTROID, ''),
                        region, Intrinsics.kinect_v2(), 2.0)
    assert wrist.reason == FROZEN
    np.testing.assert_allclose(state.wrist_memory.previous_wrist, wrist.position)
    assert state.wrist_memory.previous_stamp_s == 2.0


def forearm_image(wrist):
    """A depth image holding only a forearm from ELBOW to ``wrist`` (Kinect v2 grid)."""
    intrinsics = Intrinsics.kinect_v2()
    depth = np.zeros((intrinsics.height, intrinsics.width), np.float32)
    for share in np.linspace(0.0, 1.1, 150):
        point = ELBOW + share * (wrist - ELBOW)
        u, v = intrinsics.project(point)
        row, column = int(round(float(v))), int(round(float(u)))
        depth[row - 3:row + 4, column - 3:column + 4] = point[2]
    return BodyRegion(Roi(0, 0, intrinsics.height, intrinsics.width), depth > 0, depth,
                      'body_index', depth), intrinsics


BEND = np.array([0.0, 0.6, -0.8])


@pytest.mark.parametrize('seen', ['estimate', 'bend', 'carried'])
def test_a_frozen_wrist_is_the_candidate_whose_forearm_the_depth_shows(seen):
    memory = WristMemory(tracked_local=upper_frame() @ BEND)
    estimate_at = ELBOW + FOREARM_M * np.array([0.0, 1.0, 0.0])
    bent_at = ELBOW + FOREARM_M * BEND
    carried_at = ELBOW + FOREARM_M * np.array([0.6, 0.0, -0.8])
    region, intrinsics = forearm_image({'estimate': estimate_at, 'bend': bent_at,
                                        'carried': carried_at}[seen])
    body = skeleton(estimate_at)
    estimate = JointEstimate(estimate_at, Method.KINEMATICS, FROZEN)
    wrist = frozen_on_depth(estimate, body, ARM, memory, upper_frame(), FOREARM_M, region,
                            intrinsics, carried_at)
    if seen == 'estimate':
        assert wrist is estimate
    else:
        assert wrist.reason == {'bend': FROZEN_BEND, 'carried': FROZEN_CARRIED}[seen]
        np.testing.assert_allclose(wrist.position, bent_at if seen == 'bend' else carried_at,
                                   atol=1e-12)


def test_a_frozen_wrist_is_kept_on_a_tie_or_without_a_tracked_elbow():
    memory = WristMemory(tracked_local=upper_frame() @ BEND)
    bent_at = ELBOW + FOREARM_M * BEND
    region, intrinsics = forearm_image(bent_at)
    estimate = JointEstimate(ELBOW + FOREARM_M * np.array([0.0, 1.0, 0.0]), Method.KINEMATICS,
                             FROZEN)
    inferred_elbow = skeleton(estimate.position, elbow_state=TrackingState.INFERRED)
    assert frozen_on_depth(estimate, inferred_elbow, ARM, memory, upper_frame(), FOREARM_M,
                           region, intrinsics, None) is estimate
    # The estimate on the same forearm as the bend: a tie, the estimate stays.
    on_bend = JointEstimate(bent_at.copy(), Method.KINEMATICS, FROZEN)
    assert frozen_on_depth(on_bend, skeleton(bent_at), ARM, memory, upper_frame(), FOREARM_M,
                           region, intrinsics, None) is on_bend


def test_an_inferred_wrist_is_steadied_toward_the_predicted_one():
    body = skeleton(ELBOW + [0.0, 0.25, 0.0])
    estimate = passed_on(body)
    predicted = ELBOW + [0.1, 0.2, 0.0]
    blended = steadied(estimate, body, ARM, predicted)
    np.testing.assert_allclose(blended.position,
                               0.8 * estimate.position + 0.2 * predicted)
    assert blended.method == Method.KINEMATICS and blended.reason == estimate.reason
    depth = JointEstimate(estimate.position, Method.DEPTH_REFINED, 'wrist_on_arm')
    assert steadied(depth, body, ARM, predicted).method == Method.DEPTH_REFINED


@pytest.mark.parametrize('case', ['no_prediction', 'unpulled', 'tracked', 'inferred_elbow'])
def test_only_an_inferred_wrist_with_a_prediction_is_steadied(case):
    body = skeleton(ELBOW + [0.0, 0.25, 0.0],
                    TrackingState.TRACKED if case == 'tracked' else TrackingState.INFERRED,
                    TrackingState.INFERRED if case == 'inferred_elbow'
                    else TrackingState.TRACKED)
    estimate = passed_on(body, UNPULLED if case == 'unpulled' else 'swing_table_unproven')
    predicted = None if case == 'no_prediction' else ELBOW + [0.1, 0.2, 0.0]
    assert steadied(estimate, body, ARM, predicted) is estimate


def tracked_then_frozen(memory, offsets, stamps):
    """Let ``memory`` see TRACKED wrists at ELBOW + ``offsets`` at ``stamps``."""
    for offset, stamp in zip(offsets, stamps):
        memory.observe(skeleton(ELBOW + offset, TrackingState.TRACKED), ARM, upper_frame(),
                       stamp)


def test_a_wrist_just_frozen_carries_on_the_last_tracked_motion():
    memory = WristMemory()
    first, last = np.array([0.0, 0.25, 0.0]), np.array([0.02, 0.25, 0.0])
    tracked_then_frozen(memory, [first, last], [1.0, 1.0 + 1 / 30])
    body = skeleton(ELBOW + last)
    assert memory.observe(body, ARM, upper_frame(), 1.0 + 2 / 30)
    wrist = extrapolated(passed_on(body), body, ARM, memory, FOREARM_M, 1.0 + 2 / 30)
    assert wrist.method == Method.KINEMATICS and wrist.reason == FROZEN_EXTRAPOLATED
    assert abs(np.linalg.norm(wrist.position - ELBOW) - FOREARM_M) < 1e-12
    # Moved on the way the wrist went (+x), by less than a full frame's step (damped).
    assert 0.0 < wrist.position[0] - (ELBOW + last)[0] < 0.02


@pytest.mark.parametrize('case', ['third_frame', 'one_tracked', 'old', 'inferred_elbow',
                                  'no_length'])
def test_a_wrist_is_extrapolated_only_on_the_first_frozen_frames(case):
    memory = WristMemory()
    first, last = np.array([0.0, 0.25, 0.0]), np.array([0.02, 0.25, 0.0])
    stamps = [1.0, 1.0 + 1 / 30]
    tracked_then_frozen(memory, [last] if case == 'one_tracked' else [first, last],
                        stamps[1:] if case == 'one_tracked' else stamps)
    body = skeleton(ELBOW + last, TrackingState.INFERRED,
                    TrackingState.INFERRED if case == 'inferred_elbow'
                    else TrackingState.TRACKED)
    now = 1.5 if case == 'old' else stamps[1]
    for frame in range(3 if case == 'third_frame' else 1):
        now += 1 / 30
        memory.observe(body, ARM, upper_frame(), now)
    estimate = passed_on(body)
    length = None if case == 'no_length' else FOREARM_M
    assert extrapolated(estimate, body, ARM, memory, length, now) is estimate, case
