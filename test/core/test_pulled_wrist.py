"""Tests of core/pulled_wrist.py: a drifting INFERRED wrist taken back from the body."""

import numpy as np
import pytest

from kinhand_ros.core import kinematics
from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Joint, Side, TrackingState
from kinhand_ros.core.pulled_wrist import (UNPULLED, anchors, beyond_on_sphere,
                                           segment_off_share, unpull)
from kinhand_ros.core.types import BodySkeleton, Intrinsics, JointEstimate, Method

INTRINSICS = Intrinsics(365.0, 365.0, 256.0, 212.0, 512, 424)
ROI = Roi(0, 0, 424, 512)
ARM = ARMS[Side.LEFT]
ELBOW = np.array([-0.20, 0.00, 2.00])
TRUE_WRIST = np.array([-0.45, 0.00, 2.00])     # the forearm points out, level
HIP = np.array([-0.10, 0.45, 2.05])
LENGTH = 0.25


def pulled(share: float) -> np.ndarray:
    """The true wrist pulled ``share`` of the way toward the hip."""
    return TRUE_WRIST + share * (HIP - TRUE_WRIST)


def forearm_estimator(length=LENGTH, samples=40) -> kinematics.ForearmLengthEstimator:
    estimator = kinematics.ForearmLengthEstimator()
    for k in range(samples):
        wrist = ELBOW + np.array([0.0, length + 0.004 * (k % 3 - 1), 0.0])
        estimator.add(ELBOW, wrist)
    return estimator


def body(guess, hand_guess, wrist_state=TrackingState.INFERRED) -> BodySkeleton:
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 2.0
    positions[ARM.shoulder] = ELBOW + [0.0, -0.28, 0.0]
    positions[ARM.elbow] = ELBOW
    positions[ARM.wrist] = guess
    positions[ARM.hand] = hand_guess
    positions[Joint.HIP_LEFT] = HIP
    positions[Joint.SPINE_BASE] = [0.0, 0.45, 2.05]
    positions[Joint.SPINE_MID] = [0.0, 0.10, 2.05]
    states = np.full(JOINT_COUNT, int(TrackingState.TRACKED), dtype=np.uint8)
    states[[ARM.wrist, ARM.hand]] = int(wrist_state)
    return BodySkeleton(1, positions, states)


def arm_region(surface=None) -> BodyRegion:
    """A depth image holding only the forearm (from the elbow to the true wrist) and a
    torso strip at 2.05 m beside it; ``surface`` replaces the forearm's depth."""
    depth = np.zeros((ROI.bottom, ROI.right), np.float32)
    for share in np.linspace(0.0, 1.2, 200):
        point = ELBOW + share * (TRUE_WRIST - ELBOW)
        u, v = INTRINSICS.project(point)
        row, column = int(round(float(v))), int(round(float(u)))
        depth[row - 3:row + 4, column - 3:column + 4] = point[2] if surface is None else surface
    torso_u = int(round(float(INTRINSICS.project(np.array([0.0, 0.2, 2.05]))[0])))
    depth[150:300, torso_u - 15:torso_u + 15] = 2.05
    return BodyRegion(ROI, depth > 0, depth.copy(), 'body_index', depth)


def usable():
    return np.ones(JOINT_COUNT, bool)


def test_beyond_on_sphere_undoes_a_pull_toward_the_anchor():
    for share in (0.1, 0.3, 0.5):
        back = beyond_on_sphere(HIP, pulled(share), ELBOW, LENGTH)
        np.testing.assert_allclose(back, TRUE_WRIST, atol=1e-9)
    # Pulled out of the sphere again, the ray crosses it twice: the nearer crossing is taken.
    back = beyond_on_sphere(HIP, pulled(0.7), ELBOW, LENGTH)
    assert abs(np.linalg.norm(back - ELBOW) - LENGTH) < 1e-9
    assert np.linalg.norm(back - pulled(0.7)) < np.linalg.norm(TRUE_WRIST - pulled(0.7))


def test_beyond_on_sphere_never_goes_back_toward_the_anchor_or_misses():
    # A guess beyond the sphere: the ray has no point at the radius past 95% of the guess.
    assert beyond_on_sphere(HIP, ELBOW + [0.0, 0.6, 0.0], ELBOW, LENGTH) is None
    # A ray that passes the sphere by.
    assert beyond_on_sphere(np.array([1.0, 0.5, 2.0]), np.array([0.9, 0.5, 2.0]), ELBOW,
                            LENGTH) is None
    assert beyond_on_sphere(HIP, HIP, ELBOW, LENGTH) is None
    assert beyond_on_sphere(HIP, pulled(0.3), ELBOW, 0.0) is None


def test_a_segment_along_the_forearm_is_on_the_body_and_one_into_the_air_is_not():
    region = arm_region()
    assert segment_off_share(region, INTRINSICS, ELBOW, TRUE_WRIST) == 0.0
    upward = ELBOW + [0.0, -0.25, 0.0]           # over the empty background
    assert segment_off_share(region, INTRINSICS, ELBOW, upward) > 0.6
    toward_camera = ELBOW + [0.0, 0.0, -0.25]    # floats in front of the elbow's surface
    assert segment_off_share(region, INTRINSICS, ELBOW, toward_camera) > 0.6


def test_a_segment_behind_the_body_counts_as_on_it():
    # The same arm 30 cm behind a surface drawn where the forearm is: hidden, not off.
    region = arm_region(surface=1.70)
    assert segment_off_share(region, INTRINSICS, ELBOW, TRUE_WRIST) == 0.0
    behind = np.array([np.nan, 0.0, 2.0])
    assert segment_off_share(region, INTRINSICS, ELBOW, behind) == 1.0


def test_the_anchors_are_the_hip_and_the_nearest_point_of_the_lower_spine():
    skeleton = body(pulled(0.3), pulled(0.3))
    hip, spine = anchors(skeleton, ARM, usable())
    np.testing.assert_allclose(hip, HIP)
    assert spine[0] == 0.0 and 0.10 <= spine[1] <= 0.45 and spine[2] == 2.05
    no_hip = usable()
    no_hip[Joint.HIP_LEFT] = False
    assert len(anchors(skeleton, ARM, no_hip)) == 1


def test_the_spine_anchor_is_clipped_to_the_segment_as_np_clip_clips():
    skeleton = body(pulled(0.3), pulled(0.3))
    base, mid = skeleton.positions[Joint.SPINE_BASE], skeleton.positions[Joint.SPINE_MID]
    axis = mid - base
    for wrist_y in (-1.0, 0.0, 0.2, 0.3, 5.0):
        positions = skeleton.positions.copy()
        positions[ARM.wrist] = (0.1, wrist_y, 2.0)
        moved = BodySkeleton(skeleton.body_id, positions, skeleton.states)
        share = float(np.clip((positions[ARM.wrist] - base) @ axis / max(float(axis @ axis),
                                                                          1e-12), 0.0, 1.0))
        assert anchors(moved, ARM, usable())[1].tobytes() == (base + share * axis).tobytes()


def found(hand, method=Method.DEPTH_CENTROID):
    """A corrected hand found in the depth (or, with ``method``, not)."""
    return JointEstimate(np.array(hand, dtype=np.float64), method, '')


def passed_on(guess):
    return JointEstimate(np.array(guess, dtype=np.float64), Method.TRACKER_FALLBACK,
                         'swing_table_unproven')


def test_a_pulled_guess_whose_hand_disagrees_with_the_depth_is_taken_back():
    guess = pulled(0.4)
    skeleton = body(guess, guess + [0.0, 0.08, 0.0])
    hand = found(TRUE_WRIST + [0.0, 0.08, 0.0])  # the corrected hand, at the true one
    wrist = unpull(passed_on(guess), skeleton, ARM, usable(), forearm_estimator(), hand,
                   arm_region(), INTRINSICS)
    assert wrist.method == Method.KINEMATICS and wrist.reason == UNPULLED
    assert np.linalg.norm(wrist.position - TRUE_WRIST) < 0.01


def test_a_guess_pulled_past_half_the_way_is_taken_back_too():
    # A tracker's guess pulled 0.6 of the way is taken back 1.5 times its distance from the
    # hip; a hip beside the elbow keeps such a guess inside the forearm's sphere.
    hip = np.array([0.0, 0.10, 2.0])
    guess = TRUE_WRIST + 0.6 * (hip - TRUE_WRIST)
    skeleton = body(guess, guess + [0.0, 0.08, 0.0])
    skeleton.positions[Joint.HIP_LEFT] = hip
    hand = found(TRUE_WRIST + [0.0, 0.08, 0.0])
    wrist = unpull(passed_on(guess), skeleton, ARM, usable(), forearm_estimator(), hand,
                   arm_region(), INTRINSICS)
    assert wrist.reason == UNPULLED
    assert np.linalg.norm(wrist.position - TRUE_WRIST) < 0.01


def test_a_guess_the_depth_hand_bears_out_is_kept():
    guess = pulled(0.4)
    hand = guess + [0.0, 0.08, 0.0]
    estimate = passed_on(guess)
    kept = unpull(estimate, body(guess, hand), ARM, usable(), forearm_estimator(),
                  found(hand + [0.01, 0.0, 0.0]), arm_region(), INTRINSICS)
    assert kept is estimate


def test_a_hand_not_found_in_the_depth_bears_nothing_out():
    guess = pulled(0.4)
    hand = guess + [0.0, 0.08, 0.0]
    for method in (Method.TRACKER_FALLBACK, Method.KINEMATICS):
        wrist = unpull(passed_on(guess), body(guess, hand), ARM, usable(), forearm_estimator(),
                       found(hand, method), arm_region(), INTRINSICS)
        assert wrist.reason == UNPULLED, method


@pytest.mark.parametrize('depth_gap, taken', [(0.03, True), (0.016, False)])
def test_an_agreed_hand_shows_the_pull_by_its_gap_to_the_depth_hand(depth_gap, taken):
    # The agreed hand is the mean of the guess and the depth's hand: the guess lies half
    # the gap from it, and the whole gap from the depth's hand, which is what tells a pull.
    guess = pulled(0.4)
    hand_guess = guess + [0.0, 0.08, 0.0]
    agreed = JointEstimate(hand_guess + [0.5 * depth_gap, 0.0, 0.0], Method.DEPTH_REFINED,
                           'tracker_hand_agrees')
    estimate = passed_on(guess)
    wrist = unpull(estimate, body(guess, hand_guess), ARM, usable(), forearm_estimator(),
                   agreed, arm_region(), INTRINSICS)
    assert (wrist.reason == UNPULLED) is taken
    assert taken or wrist is estimate


def test_a_hand_kept_on_its_track_is_the_guess_and_bears_nothing_out():
    # ``tracker_hand_on_track`` is the tracker's own guess, kept where the depth's hand
    # jumped off the track: its gap of 0 shows no agreement with the depth.
    guess = pulled(0.4)
    hand_guess = guess + [0.0, 0.08, 0.0]
    on_track = JointEstimate(hand_guess.copy(), Method.DEPTH_REFINED, 'tracker_hand_on_track')
    wrist = unpull(passed_on(guess), body(guess, hand_guess), ARM, usable(),
                   forearm_estimator(), on_track, arm_region(), INTRINSICS)
    assert wrist.reason == UNPULLED
    assert np.linalg.norm(wrist.position - TRUE_WRIST) < 0.01


@pytest.mark.parametrize('case', ['tracked', 'elbow_inferred', 'few_lengths', 'table',
                                  'at_length', 'on_arm'])
def test_nothing_else_is_taken_back(case):
    guess = pulled(0.4)
    hand = found(TRUE_WRIST + [0.0, 0.08, 0.0])
    skeleton = body(guess, guess + [0.0, 0.08, 0.0],
                    TrackingState.TRACKED if case == 'tracked' else TrackingState.INFERRED)
    if case == 'elbow_inferred':
        skeleton.states[ARM.elbow] = int(TrackingState.INFERRED)
    estimator = forearm_estimator(samples=10 if case == 'few_lengths' else 40)
    estimate = passed_on(guess)
    if case == 'table':
        estimate = JointEstimate(guess.copy(), Method.KINEMATICS, '')
    if case == 'at_length':
        # A guess at the forearm length was not pulled closer to the elbow.
        estimator = forearm_estimator(length=float(np.linalg.norm(guess - ELBOW)) + 0.005)
    if case == 'on_arm':
        # A guess on the arm's own points needs its hand 4 cm off, not 3.
        estimate = JointEstimate(guess.copy(), Method.TRACKER_FALLBACK, 'tracker_wrist_on_arm')
        hand = found(guess + [0.0, 0.08, 0.0] + [0.03, 0.0, 0.0])
    kept = unpull(estimate, skeleton, ARM, usable(), estimator, hand, arm_region(), INTRINSICS)
    assert kept is estimate, case


def test_a_candidate_off_the_body_is_not_taken():
    guess = pulled(0.4)
    skeleton = body(guess, guess + [0.0, 0.08, 0.0])
    estimate = passed_on(guess)
    empty = BodyRegion(ROI, np.zeros((ROI.bottom, ROI.right), bool),
                       np.zeros((ROI.bottom, ROI.right), np.float32), 'body_index',
                       np.zeros((ROI.bottom, ROI.right), np.float32))
    # Over an empty image every segment is off the body; the estimate, handicapped last,
    # is kept only when it lies better, so here the first candidate still wins ...
    wrist = unpull(estimate, skeleton, ARM, usable(), forearm_estimator(),
                   found(TRUE_WRIST + [0.0, 0.08, 0.0]), empty, INTRINSICS)
    assert wrist.reason == UNPULLED
    # ... but where the estimate's segment lies on the arm and the candidates' do not, the
    # estimate stays.
    region = arm_region()
    on_arm = JointEstimate(TRUE_WRIST.copy(), Method.DEPTH_REFINED, 'wrist_on_arm')
    hanging = ELBOW + [0.0, 0.2, 0.0]
    bent = body(hanging, TRUE_WRIST)
    for anchor in anchors(bent, ARM, usable()):
        candidate = beyond_on_sphere(anchor, hanging, ELBOW, LENGTH)
        assert segment_off_share(region, INTRINSICS, ELBOW, candidate) > 0.3
    kept = unpull(on_arm, bent, ARM, usable(), forearm_estimator(),
                  found(TRUE_WRIST + [0.0, 0.08, 0.0]), region, INTRINSICS)
    assert kept is on_arm


def test_the_predicted_wrist_decides_between_anchors_the_depth_cannot_tell_apart():
    guess = pulled(0.4)
    skeleton = body(guess, guess + [0.0, 0.08, 0.0])
    hand = found(TRUE_WRIST + [0.0, 0.08, 0.0])
    full = np.full((ROI.bottom, ROI.right), 2.0, np.float32)
    flat = BodyRegion(ROI, full > 0, full.copy(), 'body_index', full)
    spine = anchors(skeleton, ARM, usable())[1]
    from_spine = beyond_on_sphere(spine, guess, ELBOW, LENGTH)
    assert np.linalg.norm(from_spine - TRUE_WRIST) > 0.02
    plain = unpull(passed_on(guess), skeleton, ARM, usable(), forearm_estimator(), hand, flat,
                   INTRINSICS)
    np.testing.assert_allclose(plain.position, TRUE_WRIST, atol=1e-6)   # the hip's, first
    near_spine = unpull(passed_on(guess), skeleton, ARM, usable(), forearm_estimator(), hand,
                        flat, INTRINSICS, predicted=from_spine)
    np.testing.assert_allclose(near_spine.position, from_spine, atol=1e-6)


def test_a_segment_running_past_the_arm_or_the_region_is_partly_off():
    region = arm_region()
    past_the_hand = ELBOW + 2.0 * (TRUE_WRIST - ELBOW)
    assert 0.3 < segment_off_share(region, INTRINSICS, ELBOW, past_the_hand) < 0.8
    small = BodyRegion(Roi(0, 195, ROI.bottom, ROI.right), region.mask[:, 195:].copy(),
                       region.depth[:, 195:].copy(), 'body_index',
                       region.raw_depth[:, 195:].copy())
    # The forearm (image columns 174-220) leaves this crop at column 195: the samples beyond
    # it are off.
    cut = segment_off_share(small, INTRINSICS, ELBOW, TRUE_WRIST)
    assert 0.3 < cut < 1.0
    assert segment_off_share(region, INTRINSICS, ELBOW, np.array([0.0, 0.0, -1.0])) == 1.0


def test_a_wrist_taken_back_for_a_replaced_hand_near_the_guess_is_the_trackers_again():
    from kinhand_ros.core.pulled_wrist import pull_unshown
    from kinhand_ros.core.types import ArmResult
    guess = pulled(0.3)
    hand_guess = guess + [-0.08, 0.0, 0.0]
    skeleton = body(guess, hand_guess)
    taken = JointEstimate(TRUE_WRIST.copy(), Method.KINEMATICS, UNPULLED)

    def result(hand):
        return ArmResult(Side.LEFT, taken, JointEstimate(hand, Method.DEPTH_CENTROID,
                                                         'arm_end_behind_search'), 0, 50)
    near = result(hand_guess + [0.0, 0.02, -0.01])
    out = pull_unshown(near, skeleton, ARM, lambda: True)
    np.testing.assert_array_equal(out.wrist.position, guess)
    assert out.wrist.reason == 'tracker_wrist_on_arm' and out.hand is near.hand
    assert pull_unshown(near, skeleton, ARM, lambda: False) is near       # off the arm
    far = result(hand_guess + [0.0, 0.05, 0.0])
    assert pull_unshown(far, skeleton, ARM, lambda: True) is far
    kept = ArmResult(Side.LEFT, JointEstimate(guess, Method.TRACKER_FALLBACK, 'x'),
                     near.hand, 0, 50)
    assert pull_unshown(kept, skeleton, ARM, lambda: True) is kept
