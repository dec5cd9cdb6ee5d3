"""Tests of core/thigh_search.py: a searched hand inside a thigh, the track's prediction."""

import functools

import numpy as np

from kinhand_ros.core.capsules import Capsule, capsule_table
from kinhand_ros.core.hand_track import HandTrack
from kinhand_ros.core.joints import Joint, Side
from kinhand_ros.core.thigh_search import (FRESH_S, MAX_COASTED, OFF_TRACK_M, REASON,
                                           SHANK_RADIUS_M, SHANK_REASON, end_on_track,
                                           inside_any, shank_capsules,
                                           track_over_search_in_thigh)
from kinhand_ros.core.types import ArmResult, JointEstimate, Method

# A thigh pointing at the camera (hip far, knee near), as a sitting person's.
HIP = np.array([-0.09, 0.30, 1.35])
KNEE = np.array([-0.09, 0.30, 0.92])
THIGHS = capsule_table((Capsule(HIP, KNEE, 0.075),))
# The thigh's rim beside the knee: inside the capsule.
RIM = np.array([-0.13, 0.29, 0.88])
# The hand resting on the knee, just outside the capsule, where the track expects it.
ON_KNEE = np.array([-0.08, 0.22, 0.97])
WRIST = JointEstimate(np.array([-0.08, 0.15, 0.92]), Method.KINEMATICS)


def result(hand: np.ndarray, method: Method = Method.DEPTH_CENTROID) -> ArmResult:
    return ArmResult(Side.RIGHT, WRIST, JointEstimate(np.asarray(hand, np.float64), method))


def test_inside_any_is_the_capsules_own_test():
    assert inside_any(RIM, THIGHS)
    assert not inside_any(ON_KNEE, THIGHS)
    assert not inside_any(RIM, np.zeros((0, 8)))
    assert not inside_any(np.full(3, np.nan), THIGHS)


def test_a_searched_hand_inside_the_thigh_off_the_track_is_the_prediction():
    taken = track_over_search_in_thigh(result(RIM), False, ON_KNEE, THIGHS)
    assert taken.hand.method == Method.KINEMATICS and taken.hand.reason == REASON
    np.testing.assert_array_equal(taken.hand.position, ON_KNEE)
    assert taken.wrist is WRIST


def test_other_hands_are_kept():
    kept = result(RIM)
    # The tracker tracks the hand; no prediction; a prediction inside the thigh too.
    assert track_over_search_in_thigh(kept, True, ON_KNEE, THIGHS) is kept
    assert track_over_search_in_thigh(kept, False, None, THIGHS) is kept
    assert track_over_search_in_thigh(kept, False, RIM + [0.0, 0.0, 0.04], THIGHS) is kept
    # A searched hand outside the thigh, or one not from the depth.
    outside = result(ON_KNEE + [0.05, 0.0, 0.0])
    assert track_over_search_in_thigh(outside, False, ON_KNEE, THIGHS) is outside
    fallback = result(RIM, Method.TRACKER_FALLBACK)
    assert track_over_search_in_thigh(fallback, False, ON_KNEE, THIGHS) is fallback


def test_a_searched_hand_inside_the_thigh_on_the_track_is_kept():
    # Just inside the thigh, within OFF_TRACK_M of a prediction just outside it.
    near = np.array([-0.08, 0.23, 1.0])
    predicted = near - [0.0, OFF_TRACK_M - 0.01, 0.0]
    assert inside_any(near, THIGHS) and not inside_any(predicted, THIGHS)
    kept = result(near)
    assert track_over_search_in_thigh(kept, False, predicted, THIGHS) is kept


def test_the_hand_rests_where_the_track_last_had_it_and_the_track_slows_down():
    track = HandTrack()
    track.update(ON_KNEE + [0.0, -0.02, 0.0], 1.0)
    track.update(ON_KNEE, 1.0 + 1 / 30)
    before = track.velocity.copy()
    taken = end_on_track(result(RIM), False, track, 1.0 + 2 / 30, THIGHS)
    assert taken.hand.reason == REASON
    np.testing.assert_array_equal(taken.hand.position, ON_KNEE)
    np.testing.assert_array_equal(track.position, ON_KNEE)
    assert np.linalg.norm(track.velocity) < 0.6 * np.linalg.norm(before)


def test_resting_is_the_hand_given():
    taken = track_over_search_in_thigh(result(RIM), False, ON_KNEE, THIGHS, ON_KNEE + 0.01)
    np.testing.assert_array_equal(taken.hand.position, ON_KNEE + 0.01)


def test_a_stale_track_predicts_nothing_here():
    track = HandTrack()
    track.update(ON_KNEE, 1.0)
    kept = result(RIM)
    assert end_on_track(kept, False, track, 1.0 + FRESH_S + 0.01, THIGHS) is kept
    # The searched hand, from the depth, still feeds the track.
    np.testing.assert_array_equal(track.position, RIM)


def test_the_track_coasts_on_its_own_predictions_a_few_frames_at_most():
    track = HandTrack()
    track.update(ON_KNEE, 1.0)
    stamp, taken = 1.0, 0
    for _ in range(MAX_COASTED + 2):
        stamp += 1 / 30
        taken += end_on_track(result(RIM), False, track, stamp, THIGHS).hand.reason == REASON
    assert taken == MAX_COASTED
    # A hand from the depth starts it again.
    track.update(ON_KNEE, stamp + 1 / 30)
    assert track.coasted == 0
    assert end_on_track(result(RIM), False, track, stamp + 2 / 30, THIGHS).hand.reason == REASON
    assert track.coasted == 1


# The shin below that knee, pointing down to the floor.
ANKLE = np.array([-0.09, 0.75, 0.92])
# The search's centroid on the shin, 18 cm below the hand resting on the knee.
ON_SHIN = np.array([-0.09, 0.40, 0.90])


def test_shank_capsules_run_knee_to_ankle_of_usable_joints():
    positions = np.zeros((25, 3))
    positions[Joint.KNEE_RIGHT], positions[Joint.ANKLE_RIGHT] = KNEE, ANKLE
    usable = np.zeros(25, np.bool_)
    usable[[Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT]] = True
    shanks = shank_capsules(positions, usable)
    assert shanks.shape[0] == 1
    assert inside_any(ON_SHIN, shanks) and not inside_any(ON_KNEE, shanks)
    assert not inside_any(ON_SHIN + [SHANK_RADIUS_M + 0.01, 0.0, 0.0], shanks)
    usable[Joint.ANKLE_RIGHT] = False
    assert shank_capsules(positions, usable).shape[0] == 0


def test_a_searched_hand_on_the_shin_off_the_track_rests_where_the_track_had_it():
    positions = np.zeros((25, 3))
    positions[Joint.KNEE_RIGHT], positions[Joint.ANKLE_RIGHT] = KNEE, ANKLE
    shanks = functools.partial(shank_capsules, positions, np.ones(25, np.bool_))
    track = HandTrack()
    track.update(ON_KNEE, 1.0)
    track.update(ON_KNEE, 1.0 + 1 / 30)
    # Outside the thighs, inside a shank: only the shanks take it.
    assert not inside_any(ON_SHIN, THIGHS)
    kept = end_on_track(result(ON_SHIN), False, HandTrack(), 1.0, THIGHS, shanks)
    assert kept.hand.method == Method.DEPTH_CENTROID
    taken = end_on_track(result(ON_SHIN), False, track, 1.0 + 2 / 30, THIGHS, shanks)
    assert taken.hand.reason == SHANK_REASON and taken.hand.method == Method.KINEMATICS
    np.testing.assert_array_equal(taken.hand.position, ON_KNEE)
    # Without the shanks the searched hand stays.
    track.update(ON_KNEE, 1.0 + 3 / 30)
    kept = end_on_track(result(ON_SHIN), False, track, 1.0 + 4 / 30, THIGHS)
    assert kept.hand.method == Method.DEPTH_CENTROID
