"""Tests of core/clipped_hand.py: a search hand clipped by a thigh, moved onto its ray."""

import numpy as np

from kinhand_ros.core.capsules import Capsule, capsule_table, in_capsules
from kinhand_ros.core.clipped_hand import (CLIPPED_SHARE, MAX_SHIFT_M, REASON, clipped_share,
                                           depth_on_ray, hand_clipped_by_thigh,
                                           inside_capsules, on_top_of)
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.joints import Joint, Side, TrackingState
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method

CONFIG = CorrectorConfig()
# A forearm pointing at the camera over the lap, its wrist 1 m away.
WRIST = np.array([0.0, 0.2, 1.0])
AXIS = np.array([0.0, 0.0, -1.0])
# The hand's surface: a patch 4-12 cm beyond the wrist, sloping toward the camera.
ALONG = np.linspace(0.04, 0.12, 9)
ACROSS = np.linspace(-0.03, 0.03, 7)
HAND = np.array([[x, 0.2 + 0.3 * a, 1.0 - a] for a in ALONG for x in ACROSS])
# The thigh under its near half (the fingers lie inside its capsule).
THIGH = capsule_table((Capsule(np.array([0.0, 0.3, 1.3]), np.array([0.0, 0.29, 0.92]),
                               0.075),))


def _skeleton(state: TrackingState = TrackingState.INFERRED) -> BodySkeleton:
    states = np.full(25, int(TrackingState.TRACKED), dtype=np.uint8)
    states[Joint.HAND_RIGHT] = int(state)
    return BodySkeleton(1, np.zeros((25, 3)), states)


def _result(position: np.ndarray, reason: str = '') -> ArmResult:
    joint = JointEstimate(np.asarray(position, np.float64), Method.DEPTH_CENTROID, reason)
    return ArmResult(Side.RIGHT, joint, joint)


def test_inside_capsules_is_the_compiled_test():
    rng = np.random.default_rng(3)
    points = rng.uniform([-0.1, 0.15, 0.85], [0.1, 0.45, 1.35], size=(500, 3))
    expected = [in_capsules(*point, THIGH) for point in points]
    np.testing.assert_array_equal(inside_capsules(points, THIGH), expected)


def test_the_share_counts_the_search_cylinder_inside_the_thigh():
    far = HAND[:, 2].max()
    share = clipped_share(HAND, WRIST, AXIS, HAND.mean(axis=0), far, CONFIG, THIGH)
    inside = inside_capsules(HAND, THIGH)
    assert inside.any() and not inside.all()
    assert share >= CLIPPED_SHARE
    assert clipped_share(HAND, WRIST, AXIS, HAND.mean(axis=0), far, CONFIG,
                         np.zeros((0, 8))) == 0.0


def test_the_ray_meets_the_surface_at_the_hand_s_centroid():
    # The search kept the far half: its centroid lies behind the hand's surface.
    behind = np.array([0.0, 0.2 + 0.3 * 0.08, 1.0 - 0.08 + 0.025])
    moved = depth_on_ray(HAND, behind)
    assert moved is not None
    assert abs(moved[2] - (1.0 - 0.08)) < 0.012
    np.testing.assert_allclose(moved / np.linalg.norm(moved),
                               behind / np.linalg.norm(behind), atol=1e-12)
    # No surface near the ray, or one farther than the bound: not moved.
    assert depth_on_ray(HAND, behind + [0.3, 0.0, 0.0]) is None
    assert depth_on_ray(HAND - [0.0, 0.0, MAX_SHIFT_M + 0.01], behind) is None


def test_a_lost_search_hand_clipped_by_the_thigh_moves_onto_its_ray():
    behind = np.array([0.0, 0.2 + 0.3 * 0.08, 1.0 - 0.08 + 0.025])
    depth = float(behind[2])
    for reason in ('', 'hand_beyond_search_wrist'):
        moved = hand_clipped_by_thigh(_result(behind, reason), _skeleton(), Joint.HAND_RIGHT,
                                      lambda: HAND, WRIST, AXIS, depth, CONFIG, THIGH)
        assert moved.hand.reason == REASON and moved.hand.method == Method.DEPTH_CENTROID
        assert moved.hand.position[2] < depth - 0.01


def test_other_hands_are_kept():
    behind = np.array([0.0, 0.2 + 0.3 * 0.08, 1.0 - 0.08 + 0.025])
    depth = float(behind[2])

    def run(result, skeleton=None, capsules=THIGH, points=lambda: HAND):
        return hand_clipped_by_thigh(result, skeleton or _skeleton(), Joint.HAND_RIGHT, points,
                                     WRIST, AXIS, depth, CONFIG, capsules)

    tracked = _result(behind)
    assert run(tracked, _skeleton(TrackingState.TRACKED)) is tracked
    other = _result(behind, 'hand_on_track_at_thigh')
    assert run(other) is other
    assert run(tracked, capsules=np.zeros((0, 8))) is tracked
    assert run(tracked, points=lambda: None) is tracked
    # Far from any thigh, the search's cylinder is not clipped.
    away = capsule_table((Capsule(np.array([0.5, 0.3, 1.3]), np.array([0.5, 0.3, 0.9]),
                                  0.075),))
    assert run(tracked, capsules=away) is tracked


def test_only_a_hand_on_top_of_the_thigh_is_moved():
    up = np.array([0.0, -1.0, 0.0])
    assert on_top_of(np.array([0.0, 0.22, 1.0]), up, THIGH)
    # Beside the thigh (a hanging hand), or under it.
    assert not on_top_of(np.array([0.08, 0.3, 1.0]), up, THIGH)
    assert not on_top_of(np.array([0.0, 0.38, 1.0]), up, THIGH)
    assert not on_top_of(np.array([0.0, 0.22, 1.0]), up, np.zeros((0, 8)))
    beside = np.array([0.07, 0.3, 0.96])
    kept = _result(beside)
    assert hand_clipped_by_thigh(kept, _skeleton(), Joint.HAND_RIGHT, lambda: HAND, WRIST,
                                 AXIS, 0.96, CONFIG, THIGH) is kept


def test_a_guess_on_the_track_and_a_hand_resting_on_its_track_move_too():
    behind = np.array([0.0, 0.2 + 0.3 * 0.08, 1.0 - 0.08 + 0.025])
    guess = ArmResult(Side.RIGHT, _result(behind).wrist, JointEstimate(
        behind, Method.DEPTH_REFINED, 'tracker_hand_on_track'))
    moved = hand_clipped_by_thigh(guess, _skeleton(), Joint.HAND_RIGHT, lambda: HAND, WRIST,
                                  AXIS, float(behind[2]), CONFIG, THIGH)
    assert moved.hand.reason == REASON and moved.hand.method == Method.DEPTH_CENTROID
    # A hand resting on its track: its own depth, not the search's (here the shin's, 9 cm
    # nearer), sets the cylinder's depth band.
    resting = ArmResult(Side.RIGHT, guess.wrist, JointEstimate(
        behind, Method.KINEMATICS, 'hand_on_track_at_shank'))
    moved = hand_clipped_by_thigh(resting, _skeleton(), Joint.HAND_RIGHT, lambda: HAND, WRIST,
                                  AXIS, float(behind[2]) - 0.09, CONFIG, THIGH)
    assert moved.hand.reason == REASON
    # A reason with another method than its own is not taken.
    other = ArmResult(Side.RIGHT, guess.wrist, JointEstimate(
        behind, Method.KINEMATICS, 'tracker_hand_on_track'))
    assert hand_clipped_by_thigh(other, _skeleton(), Joint.HAND_RIGHT, lambda: HAND, WRIST,
                                 AXIS, float(behind[2]), CONFIG, THIGH) is other
