"""Tests of kinhand_ros.core.slid_search: a search hand slid past the hand, cut at the wrist."""

import numpy as np

from kinhand_ros.core.hand_bend import HandBend
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ARMS, Joint, Side, TrackingState
from kinhand_ros.core.slid_search import (BENT_REASON, MAX_HANG_DEG, MAX_STRAIGHT_BEND_DEG,
                                          MAX_THIGH_M, MIN_SLID_M, REASON, beside_thigh,
                                          hand_slid_past, hanging_hand_at_bend,
                                          hangs_along_body, slid_past)
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

CHAIN = ARMS[Side.LEFT]
# A left arm hanging beside the body (optical frame: y down); the body's axis at x = 0.
ELBOW = np.array([0.20, 0.00, 2.0])
WRIST = np.array([0.20, 0.25, 2.0])
SPINE_BASE = np.array([0.0, 0.30, 2.0])
HIP, KNEE = np.array([0.10, 0.30, 2.0]), np.array([0.10, 0.75, 2.0])
SHOULDERS = np.array([0.0, -0.20, 2.0])
CUT = WRIST + np.array([0.0, 0.06, 0.0])
# The search slid 3 cm farther down and 1.5 cm in toward the body.
SLID = CUT + np.array([-0.015, 0.03, 0.0])


def skeleton(state: TrackingState = TrackingState.INFERRED) -> BodySkeleton:
    positions = np.zeros((25, 3))
    positions[:, 2] = 2.0
    positions[CHAIN.elbow], positions[CHAIN.wrist] = ELBOW, WRIST
    positions[CHAIN.hand] = WRIST + np.array([0.0, 0.05, 0.0])
    positions[Joint.SPINE_BASE], positions[Joint.SPINE_SHOULDER] = SPINE_BASE, SHOULDERS
    positions[Joint.HIP_LEFT], positions[Joint.KNEE_LEFT] = HIP, KNEE
    states = np.full(25, int(TrackingState.TRACKED), np.uint8)
    states[CHAIN.hand] = int(state)
    return BodySkeleton(1, positions, states)


def result(hand: np.ndarray, reason: str = '',
           method: Method = Method.DEPTH_CENTROID) -> ArmResult:
    return ArmResult(Side.LEFT, JointEstimate(WRIST, Method.KINEMATICS, 'frozen_guess'),
                     JointEstimate(hand, method, reason), 3, 50)


class Cutter:
    """A stand-in for the paper's cut: records what it was asked, answers ``CUT``."""

    def __init__(self, answer=HandCut(CUT, 80, 0.1)) -> None:
        self.calls, self.answer = [], answer

    def __call__(self, wrist, direction):
        self.calls.append((wrist, direction))
        return self.answer


USABLE = np.ones(25, dtype=bool)


def test_slid_past_needs_the_hand_beyond_the_cut_and_nearer_the_body():
    assert slid_past(SLID, CUT, ELBOW, WRIST, SPINE_BASE)
    # Farther along but outward (away from the body): not the body's pull.
    assert not slid_past(CUT + [0.015, 0.03, 0.0], CUT, ELBOW, WRIST, SPINE_BASE)
    # Inward but not far enough along.
    assert not slid_past(CUT + [-0.015, MIN_SLID_M - 0.001, 0.0], CUT, ELBOW, WRIST,
                         SPINE_BASE)
    # Nearer the wrist than the cut.
    assert not slid_past(CUT + [-0.015, -0.03, 0.0], CUT, ELBOW, WRIST, SPINE_BASE)
    # No forearm.
    assert not slid_past(SLID, CUT, WRIST, WRIST, SPINE_BASE)


def test_beside_thigh_measures_to_the_hip_knee_segment():
    assert beside_thigh(HIP + [MAX_THIGH_M - 0.01, 0.1, 0.0], HIP, KNEE)
    assert not beside_thigh(HIP + [MAX_THIGH_M + 0.01, 0.1, 0.0], HIP, KNEE)
    # Above the hip: measured to the hip itself.
    assert not beside_thigh(HIP + [0.1, -0.12, 0.0], HIP, KNEE)
    assert not beside_thigh(HIP, HIP, HIP)


def test_hangs_along_body_compares_the_forearm_with_the_spine():
    assert hangs_along_body(ELBOW, WRIST, SHOULDERS, SPINE_BASE)
    tilt = np.radians(MAX_HANG_DEG)
    for angle, hangs in ((tilt - 0.05, True), (tilt + 0.05, False)):
        wrist = ELBOW + 0.25 * np.array([np.sin(angle), np.cos(angle), 0.0])
        assert hangs_along_body(ELBOW, wrist, SHOULDERS, SPINE_BASE) == hangs
    # A forearm reaching forward (toward the camera), as on a desk, does not hang.
    assert not hangs_along_body(ELBOW, ELBOW + [0.0, 0.02, -0.25], SHOULDERS, SPINE_BASE)
    assert not hangs_along_body(ELBOW, ELBOW, SHOULDERS, SPINE_BASE)


def test_a_raised_forearm_keeps_the_search_hand():
    body = skeleton()
    body.positions[CHAIN.elbow] = WRIST + [0.0, 0.02, 0.25]
    given = result(SLID)
    assert hand_slid_past(given, body, USABLE, CHAIN, Cutter()) is given


def test_a_slid_search_hand_away_from_its_thigh_is_kept():
    body = skeleton()
    body.positions[Joint.HIP_LEFT] = HIP + [-0.2, 0.0, 0.0]
    body.positions[Joint.KNEE_LEFT] = KNEE + [-0.2, 0.0, 0.0]
    given = result(SLID)
    assert hand_slid_past(given, body, USABLE, CHAIN, Cutter()) is given


def test_a_slid_search_hand_is_the_cut_at_the_corrected_wrist_along_the_forearm():
    cutter = Cutter()
    out = hand_slid_past(result(SLID), skeleton(), USABLE, CHAIN, cutter)
    assert out.hand.reason == REASON and out.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_array_equal(out.hand.position, CUT)
    assert out.hand_pixel_count == 80 and out.swing_table_size == 3
    np.testing.assert_array_equal(out.wrist.position, WRIST)
    wrist, direction = cutter.calls[-1]
    np.testing.assert_array_equal(wrist, WRIST)
    assert direction is None


def test_a_search_hand_at_the_cut_is_kept():
    given = result(CUT + [-0.005, 0.005, 0.0])
    assert hand_slid_past(given, skeleton(), USABLE, CHAIN, Cutter()) is given


def test_other_hands_are_left_alone():
    cutter = Cutter()
    for given, body in ((result(SLID), skeleton(TrackingState.TRACKED)),
                        (result(SLID, 'hand_at_tracked_wrist'), skeleton()),
                        (result(SLID, method=Method.TRACKER_FALLBACK), skeleton())):
        assert hand_slid_past(given, body, USABLE, CHAIN, cutter) is given
    assert cutter.calls == []
    for joint in (Joint.SPINE_BASE, Joint.SPINE_SHOULDER, Joint.HIP_LEFT, Joint.KNEE_LEFT):
        unusable = USABLE.copy()
        unusable[joint] = False
        given = result(SLID)
        assert hand_slid_past(given, skeleton(), unusable, CHAIN, cutter) is given


def test_no_cut_keeps_the_search_hand():
    given = result(SLID)
    assert hand_slid_past(given, skeleton(), USABLE, CHAIN, Cutter(None)) is given


DOWN = np.array([0.0, 1.0, 0.0])


def bent(degrees: float, stamp_s: float = 1.0) -> HandBend:
    """A bend of ``degrees`` outward (away from the body) off a forearm hanging straight down."""
    angle = np.radians(degrees)
    return HandBend(np.array([np.sin(angle), np.cos(angle), 0.0]), DOWN, stamp_s)


def test_a_hanging_search_hand_is_cut_along_its_straight_carried_bend():
    cutter = Cutter()
    out = hanging_hand_at_bend(result(CUT), skeleton(), USABLE, CHAIN, bent(10.0), 1.2, cutter)
    assert out.hand.reason == BENT_REASON and out.hand.method == Method.DEPTH_CENTROID
    np.testing.assert_array_equal(out.hand.position, CUT)
    wrist, direction = cutter.calls[-1]
    np.testing.assert_array_equal(wrist, WRIST)
    # The forearm has not turned: the direction is the bend's own.
    np.testing.assert_allclose(direction, bent(10.0).hand, atol=1e-12)


def test_a_bent_an_old_or_no_bend_keeps_the_hanging_search_hand():
    given = result(CUT)
    cutter = Cutter()
    for bend, stamp_s in ((bent(MAX_STRAIGHT_BEND_DEG + 1.0), 1.2), (bent(5.0), 1.7),
                          (bent(5.0), 0.9), (None, 1.2)):
        assert hanging_hand_at_bend(given, skeleton(), USABLE, CHAIN, bend, stamp_s,
                                    cutter) is given
    assert cutter.calls == []


def test_a_search_hand_away_from_the_thigh_or_not_hanging_is_not_cut_at_the_bend():
    cutter = Cutter()
    away = skeleton()
    away.positions[Joint.HIP_LEFT] = HIP + [-0.2, 0.0, 0.0]
    away.positions[Joint.KNEE_LEFT] = KNEE + [-0.2, 0.0, 0.0]
    raised = skeleton()
    raised.positions[CHAIN.elbow] = WRIST + [0.0, 0.02, 0.25]
    for body in (away, raised, skeleton(TrackingState.TRACKED)):
        given = result(CUT)
        assert hanging_hand_at_bend(given, body, USABLE, CHAIN, bent(5.0), 1.2,
                                    cutter) is given
    given = result(CUT, 'search_slid_past_hand')
    assert hanging_hand_at_bend(given, skeleton(), USABLE, CHAIN, bent(5.0), 1.2,
                                cutter) is given
    assert cutter.calls == []


def test_a_hanging_hand_cut_at_its_tracked_wrist_is_cut_again_along_a_bent_carried_bend():
    cutter = Cutter()
    given = result(CUT, 'hand_at_tracked_wrist')
    out = hanging_hand_at_bend(given, skeleton(), USABLE, CHAIN,
                               bent(MAX_STRAIGHT_BEND_DEG + 10.0), 1.2, cutter)
    assert out.hand.reason == BENT_REASON
    np.testing.assert_allclose(cutter.calls[-1][1], bent(MAX_STRAIGHT_BEND_DEG + 10.0).hand,
                               atol=1e-12)
    # Nearly straight, the cut along the forearm stands.
    assert hanging_hand_at_bend(given, skeleton(), USABLE, CHAIN, bent(5.0), 1.2,
                                cutter) is given
