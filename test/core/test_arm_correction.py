"""Tests of kinhand_ros.core.arm_correction: an INFERRED hand on a followed arm."""

from typing import Optional

import numpy as np
from flat_scene import KINECT, bar, box, disc, render

from kinhand_ros.core import arm_reach, kinematics
from kinhand_ros.core.arm_correction import ArmCorrector
from kinhand_ros.core.arm_segmentation import ArmSplit, BlockDepths
from kinhand_ros.core.arm_state import ArmState
from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Joint, Side, TrackingState
from kinhand_ros.core.swing_table import SwingTable
from kinhand_ros.core.types import BodySkeleton, Method

DEPTH_M = 2.0
# The person's left arm hangs beside the torso, at the torso's depth: nothing is in front of
# the body, so the arm's end is one beside it.
SHOULDER = np.array([0.28, -0.30, DEPTH_M])
ELBOW = np.array([0.30, 0.00, DEPTH_M])
WRIST = np.array([0.30, 0.24, DEPTH_M])
HAND = np.array([0.30, 0.31, DEPTH_M])
HAND_RADIUS_M = 0.045
STAMP_S = 10.0


def _scene() -> tuple[BodyRegion, np.ndarray]:
    torso = box(np.array([0.0, -0.35, DEPTH_M]), np.array([0.0, 1.0, 0.0]), 0.0, 0.75, 0.18)
    depth = render((torso, bar(SHOULDER, ELBOW, 0.045), bar(ELBOW, WRIST, 0.035),
                    disc(HAND, HAND_RADIUS_M)))
    mask = depth > 0
    region = BodyRegion(Roi(0, 0, KINECT.height, KINECT.width), mask, depth, 'body_index',
                        depth)
    # The visible hand centre: the mean of the hand disc's points.
    rows, cols = np.nonzero(render((disc(HAND, HAND_RADIUS_M),)) > 0)
    visible = KINECT.back_project(cols, rows, np.full(len(rows), DEPTH_M)).mean(axis=0)
    return region, visible


def _skeleton() -> BodySkeleton:
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = DEPTH_M
    positions[Joint.SPINE_SHOULDER] = [0.0, -0.30, DEPTH_M]
    positions[Joint.SPINE_MID] = [0.0, -0.05, DEPTH_M]
    positions[Joint.SPINE_BASE] = [0.0, 0.25, DEPTH_M]
    positions[Joint.NECK] = [0.0, -0.40, DEPTH_M]
    positions[Joint.HEAD] = [0.0, -0.55, DEPTH_M]
    positions[Joint.SHOULDER_RIGHT] = [-0.28, -0.30, DEPTH_M]
    positions[Joint.ELBOW_RIGHT] = [-0.30, 0.00, DEPTH_M]
    positions[Joint.HIP_LEFT] = [0.10, 0.28, DEPTH_M]
    positions[Joint.HIP_RIGHT] = [-0.10, 0.28, DEPTH_M]
    positions[Joint.SHOULDER_LEFT] = SHOULDER
    positions[Joint.ELBOW_LEFT] = ELBOW
    # The INFERRED wrist and hand: the tracker's guesses, 2 cm and 3 cm off.
    positions[Joint.WRIST_LEFT] = WRIST + np.array([0.02, 0.0, 0.0])
    positions[Joint.HAND_LEFT] = HAND + np.array([0.0, 0.03, 0.0])
    states = np.full(JOINT_COUNT, TrackingState.TRACKED, dtype=np.uint8)
    states[[Joint.WRIST_LEFT, Joint.HAND_LEFT]] = TrackingState.INFERRED
    return BodySkeleton(1, positions, states)


def _correct(region: BodyRegion, skeleton: BodySkeleton, table_trusted: bool = False,
             table_forearm: Optional[np.ndarray] = None):
    """The left arm corrected once, its hand's track one frame old at the true hand (and
    the swing table trusted: it predicted this arm's wrist on earlier TRACKED frames; and
    holding the forearm direction ``table_forearm`` at this upper arm's angle)."""
    config = CorrectorConfig()
    state = ArmState(SwingTable(config.swing_table_bins, config.swing_table_max_age_s,
                                config.swing_max_gap_deg, config.swing_max_extrapolation_deg),
                     kinematics.ForearmLengthEstimator(config.forearm_min_samples))
    for _ in range(config.forearm_min_samples if table_trusted else 0):
        state.table_errors.append(0.01)
    if table_forearm is not None:
        axes = kinematics.body_axes(skeleton.positions)
        frame = kinematics.upper_arm_frame(SHOULDER, ELBOW, axes)
        state.table.update(kinematics.upper_arm_angle(SHOULDER, ELBOW, axes), state.half, 0.0,
                           frame @ table_forearm, STAMP_S - 0.1)
    state.track.update(HAND, STAMP_S - 0.033)
    usable = np.ones(JOINT_COUNT, bool)
    split = ArmSplit(1.9, DEPTH_M, BlockDepths(np.zeros((1, 1), np.float32), 8))
    return ArmCorrector(config).process(state, ARMS[Side.LEFT], skeleton, usable,
                                        kinematics.body_axes(skeleton.positions), region,
                                        split, KINECT, STAMP_S, np.zeros((0, 8)))


def test_a_hand_beside_the_body_comes_from_the_search_beyond_the_wrist():
    region, visible = _scene()
    result = _correct(region, _skeleton())
    # The paper's search (here averaged with the tracker's guess, which the depth bears
    # out: 'tracker_hand_agrees'), not the followed arm's end ('arm_end').
    assert result.hand.method == Method.DEPTH_REFINED
    assert result.hand.reason == 'tracker_hand_agrees'
    assert np.all(np.abs(result.hand.position - visible) <= 0.02)
    # The followed arm still places the hidden wrist: the tracker's own guess lies on it.
    assert result.wrist.reason in ('tracker_wrist_on_arm', 'wrist_on_arm')
    assert np.linalg.norm(result.wrist.position - WRIST) < 0.04


def _skeleton_with_guesses(offset: np.ndarray):
    """The skeleton with the INFERRED wrist and hand guesses moved by ``offset``."""
    skeleton = _skeleton()
    skeleton.positions[Joint.WRIST_LEFT] = WRIST + offset
    skeleton.positions[Joint.HAND_LEFT] = HAND + offset
    return skeleton


def test_where_the_search_finds_no_hand_or_another_body_part_the_arm_end_is_the_hand():
    region, visible = _scene()
    # Guesses 30 cm in front of the arm: the search beyond that wrist finds no hand.
    # Guesses drifted 10 cm onto the torso: the search takes the torso's edge, 17 cm from
    # the arm's end.
    for offset in (np.array([0.0, 0.0, -0.30]), np.array([-0.10, -0.05, 0.0])):
        result = _correct(region, _skeleton_with_guesses(offset))
        assert result.hand.method == Method.DEPTH_CENTROID
        assert result.hand.reason == 'arm_end'
        assert np.all(np.abs(result.hand.position - visible) <= 0.02)


def test_an_inferred_guess_the_depth_bears_out_is_averaged_with_the_search():
    region, visible = _scene()
    guess = _skeleton().positions[Joint.HAND_LEFT]
    agreed = _correct(region, _skeleton()).hand.position
    # The search's own hand: the same guess moved off the body (in front of the disc), where
    # the depth does not bear it out.
    off_body = _skeleton()
    off_body.positions[Joint.HAND_LEFT] = guess + np.array([0.0, 0.0, -0.10])
    searched = _correct(region, off_body)
    assert searched.hand.reason == '' and searched.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_allclose(agreed, (guess + searched.hand.position) / 2, atol=1e-9)


def test_a_trusted_swing_table_still_lets_the_arm_end_be_a_hand_the_search_cannot_find():
    region, visible = _scene()
    # Guesses 20 cm in front of the arm: the search beyond that wrist finds no hand; the
    # arm is followed all the same, and its end is near enough to the guess to be the hand.
    result = _correct(region, _skeleton_with_guesses(np.array([0.0, 0.0, -0.20])), True)
    assert result.hand.method == Method.DEPTH_CENTROID
    assert result.hand.reason == 'arm_end'
    assert np.all(np.abs(result.hand.position - visible) <= 0.02)
    # Guesses 40 cm off: an arm's end that far from the tracker's guess is another body
    # part (a second person in front of the hidden hand), so it is not the hand; the guess,
    # beyond any arm's reach from the TRACKED elbow, is not passed on either (arm_reach).
    result = _correct(region, _skeleton_with_guesses(np.array([0.0, 0.0, -0.40])), True)
    assert result.hand.method == Method.KINEMATICS
    assert result.hand.reason in (arm_reach.REASON, arm_reach.PREDICTED)


def test_a_trusted_swing_table_far_from_the_trackers_wrist_is_of_another_pose():
    region, visible = _scene()
    # The table holds a forearm bent across the body: its wrist lies on the torso, 28 cm
    # from the tracker's own, and the search beyond it takes the torso (37 cm off). The arm
    # is followed through the depth as where the table is not trusted: its end is the hand.
    result = _correct(region, _skeleton(), True, np.array([-1.0, 0.0, 0.0]))
    assert result.hand.method == Method.DEPTH_CENTROID
    assert result.hand.reason == 'arm_end'
    assert np.all(np.abs(result.hand.position - visible) <= 0.02)


def test_in_front_of_a_sitting_chest_only_a_trackers_wrist_behind_the_arm_is_refused():
    from types import SimpleNamespace
    from kinhand_ros.core.types import JointEstimate
    chain = ARMS[Side.LEFT]
    positions = np.zeros((JOINT_COUNT, 3))
    positions[chain.elbow] = [0.0, 0.0, 1.2]
    states = np.full(JOINT_COUNT, TrackingState.TRACKED, dtype=np.uint8)
    states[chain.wrist] = TrackingState.INFERRED
    end = SimpleNamespace(tracked=True, in_front=True, wrist=np.array([0.0, 0.25, 1.0]))
    depth_hand = SimpleNamespace(end=end, points=object(), wrist_hidden=False)
    corrector = ArmCorrector(CorrectorConfig())
    kept = JointEstimate(np.zeros(3), Method.TRACKER_FALLBACK, 'tracker_wrist_on_arm')
    corrector._wrist_kept = lambda work, points: kept

    def wrist(tracker_depth_m: float) -> str:
        positions[chain.wrist] = [0.0, 0.25, tracker_depth_m]
        work = SimpleNamespace(skeleton=BodySkeleton(1, positions.copy(), states), chain=chain,
                               chest_front_m=1.3, wrist=positions[chain.wrist])
        return corrector._arm_end_wrist(work, depth_hand).reason

    assert wrist(1.01) == 'tracker_wrist_on_arm'      # on the forearm: kept where it fits
    assert wrist(1.10) == 'wrist_on_arm'              # on the chest behind it
