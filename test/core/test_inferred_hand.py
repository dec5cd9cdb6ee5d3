"""Tests of core/inferred_hand.py: the tracker's INFERRED hand where the depth bears it out."""

from types import SimpleNamespace

import numpy as np
import pytest
from flat_scene import KINECT, bar, disc, plane, render

from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.hand_centroid import HandSegment
from kinhand_ros.core.hand_cut import arm_points
from kinhand_ros.core.hand_track import HandTrack
from kinhand_ros.core.inferred_hand import (agreed_hand, borne_out_guess, cut_wrist,
                                            guess_on_hand, hand_at_tracked_wrist,
                                            hand_beside_wrist, hand_lost_at_tracked_wrist,
                                            on_track, tracker_centre_like)
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.medians import RecentValues
from kinhand_ros.core.pulled_wrist import UNPULLED
from kinhand_ros.core.types import Intrinsics, JointEstimate, Method

INTRINSICS = Intrinsics(365.0, 365.0, 256.0, 212.0, 512, 424)
ROI = Roi(150, 200, 270, 320)
HAND = np.array([0.05, 0.02, 1.5])
WRIST = HAND + [0.0, -0.08, 0.0]


def region(surface_m: float) -> BodyRegion:
    """A body whose surface lies at ``surface_m`` over its whole region of interest."""
    shape = (ROI.bottom - ROI.top, ROI.right - ROI.left)
    raw = np.full(shape, surface_m, dtype=np.float32)
    return BodyRegion(ROI, raw > 0, raw.copy(), 'body_index', raw)


def fits(value: bool = True):
    calls = []

    def wrist_fits_arm() -> bool:
        calls.append(1)
        return value
    return wrist_fits_arm, calls


def test_a_guess_just_behind_the_surface_near_its_wrist_is_on_the_hand():
    assert guess_on_hand(region(1.48), INTRINSICS, HAND, WRIST)


@pytest.mark.parametrize('surface_m', [0.0, 1.40, 1.53])
def test_a_guess_in_mid_air_inside_the_body_or_in_front_of_it_is_not(surface_m):
    # No surface (mid-air), a surface 10 cm in front (a guess inside the torso), or one
    # behind it (the guess floats in front of what is seen).
    assert not guess_on_hand(region(surface_m), INTRINSICS, HAND, WRIST)


def test_a_guess_far_from_its_wrist_or_outside_the_region_is_not():
    assert not guess_on_hand(region(1.48), INTRINSICS, HAND, HAND + [0.0, -0.25, 0.0])
    outside = np.array([1.0, 0.0, 1.5])   # projects right of the region
    assert not guess_on_hand(region(1.48), INTRINSICS, outside, outside + [0.0, -0.08, 0.0])


def test_an_agreeing_guess_borne_out_by_the_depth_is_averaged_with_the_depth():
    found = HAND + [0.02, -0.01, 0.03]
    wrist_fits_arm, calls = fits()
    mean, reason = agreed_hand(region(1.48), INTRINSICS, HAND, found, WRIST, wrist_fits_arm)
    np.testing.assert_allclose(mean, (HAND + found) / 2)
    assert reason == 'tracker_hand_agrees'
    assert calls == [1]


def test_an_agreeing_guess_on_the_track_of_a_hand_touching_a_surface_is_kept_as_it_is():
    found = HAND + [0.02, -0.01, 0.02]
    predicted = HAND + [0.01, 0.0, 0.0]
    touching = []

    def touches() -> bool:
        touching.append(1)
        return True
    kept, reason = agreed_hand(region(1.48), INTRINSICS, HAND, found, WRIST, fits()[0],
                               predicted, touches)
    np.testing.assert_allclose(kept, HAND)
    assert reason == 'tracker_hand_agrees' and touching == [1]
    # Not borne out: the contact is never measured.
    assert agreed_hand(region(1.48), INTRINSICS, HAND, found, WRIST, fits(False)[0],
                       predicted, touches) is None
    assert touching == [1]


@pytest.mark.parametrize('found_offset, predicted_offset, touching', [
    ([0.02, -0.01, 0.03], [0.01, 0.0, 0.0], True),    # 3 cm from the depth's hand
    ([0.02, -0.01, 0.02], [0.025, 0.0, 0.0], True),   # 2.5 cm off the track
    ([0.02, -0.01, 0.02], None, True),                # no track
    ([0.02, -0.01, 0.02], [0.01, 0.0, 0.0], False),   # a free hand
])
def test_an_agreeing_guess_is_averaged_unless_all_keep_conditions_hold(
        found_offset, predicted_offset, touching):
    found = HAND + found_offset
    predicted = None if predicted_offset is None else HAND + predicted_offset
    mean, reason = agreed_hand(region(1.48), INTRINSICS, HAND, found, WRIST, fits()[0],
                               predicted, lambda: touching)
    np.testing.assert_allclose(mean, (HAND + found) / 2)
    assert reason == 'tracker_hand_agrees'


def test_a_guess_on_the_track_is_kept_where_the_depth_hand_left_the_track():
    predicted = HAND + [0.01, 0.0, -0.01]
    jumped = HAND + [0.0, 0.12, 0.0]           # the search took the desk or the torso
    # Even a depth hand that agrees with the guess is not taken once it left the track.
    near = HAND + [0.0, 0.035, 0.0]
    kept, reason = agreed_hand(region(1.48), INTRINSICS, HAND, near, WRIST, fits()[0],
                               HAND + [0.0, -0.015, 0.0])
    np.testing.assert_allclose(kept, HAND)
    assert reason == 'tracker_hand_on_track'
    kept, reason = agreed_hand(region(1.48), INTRINSICS, HAND, jumped, WRIST, fits()[0],
                               predicted)
    np.testing.assert_allclose(kept, HAND)
    assert reason == 'tracker_hand_on_track'
    # Without a track, or a guess off the track, the depth's hand stays.
    assert agreed_hand(region(1.48), INTRINSICS, HAND, jumped, WRIST, fits()[0]) is None
    assert agreed_hand(region(1.48), INTRINSICS, HAND, jumped, WRIST, fits()[0],
                       HAND + [0.05, 0.0, 0.0]) is None
    # On the track but not borne out by the depth (inside the body).
    assert agreed_hand(region(1.40), INTRINSICS, HAND, jumped, WRIST, fits()[0],
                       predicted) is None


def test_on_track_needs_the_guess_near_the_prediction_and_the_depth_hand_away_from_it():
    predicted = np.array([0.0, 0.0, 1.0])
    assert on_track(predicted + [0.02, 0.0, 0.0], predicted + [0.0, 0.06, 0.0], predicted)
    assert not on_track(predicted + [0.04, 0.0, 0.0], predicted + [0.0, 0.06, 0.0], predicted)
    assert not on_track(predicted, predicted + [0.0, 0.04, 0.0], predicted)
    assert on_track(predicted, predicted + [0.0, 0.05, 0.0], predicted)
    assert not on_track(predicted, predicted + [0.0, 0.06, 0.0], None)
    assert not on_track(predicted, predicted + [0.0, 0.06, 0.0], np.full(3, np.nan))


def test_a_tracker_is_centre_like_once_enough_gaps_are_small_across_the_arm():
    # Along the arm (the first axis) the gap may be large: a hand resting on a desk.
    assert tracker_centre_like(10, np.array([0.03, 0.006, 0.006]))
    assert not tracker_centre_like(9, np.array([0.03, 0.006, 0.006]))
    assert not tracker_centre_like(60, np.array([0.0, 0.008, 0.008]))   # 1.13 cm across
    assert not tracker_centre_like(60, None)


def test_a_guess_the_depth_does_not_bear_out_is_not_used():
    found = HAND + [0.02, -0.01, 0.03]
    assert agreed_hand(region(1.48), INTRINSICS, HAND, found, WRIST, fits(False)[0]) is None
    # A guess 5 cm from the depth's hand on one axis: not checked any further.
    wrist_fits_arm, calls = fits()
    assert agreed_hand(region(1.48), INTRINSICS, HAND, HAND + [0.05, 0.0, 0.0], WRIST,
                       wrist_fits_arm) is None
    assert calls == []
    # Inside the body: the arm's points are never gathered.
    assert agreed_hand(region(1.40), INTRINSICS, HAND, found, WRIST, wrist_fits_arm) is None
    assert calls == []
    assert agreed_hand(region(1.48), INTRINSICS, HAND, np.full(3, np.nan), WRIST,
                       wrist_fits_arm) is None


def _state(track_at):
    """The parts of an arm's state ``borne_out_guess`` reads: no TRACKED gaps, a still track."""
    track = HandTrack()
    track.update(track_at, 0.0)
    return SimpleNamespace(tracker_gaps=RecentValues(60, 3), track=track)


def _segment(position):
    return HandSegment(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), (0.0, 0.0),
                       np.asarray(position, dtype=np.float64))


def test_a_frozen_guess_is_not_on_the_track():
    jumped = HAND + [0.0, 0.12, 0.0]
    state = _state(HAND)
    first = borne_out_guess(state, 0.033, region(1.48), INTRINSICS, HAND, _segment(jumped),
                            WRIST - [0.0, 0.2, 0.0], WRIST, fits()[0], elbow_tracked=True)
    assert first.reason == 'tracker_hand_on_track'
    np.testing.assert_allclose(first.position, HAND)
    # The same guess to the last bit the next frame: a frozen tracker, the depth's hand stays.
    assert borne_out_guess(state, 0.066, region(1.48), INTRINSICS, HAND.copy(),
                           _segment(jumped), WRIST - [0.0, 0.2, 0.0], WRIST,
                           fits()[0], elbow_tracked=True) is None


def test_a_lost_hand_beside_a_tracked_wrist_is_cut_along_the_forearm():
    # A forearm along x at 1.8 m, its hand a disc 9 cm beyond the wrist, a torso at 2 m.
    elbow, wrist = np.array([-0.15, 0.05, 1.8]), np.array([0.10, 0.05, 1.8])
    hand = wrist + [0.09, 0.0, 0.0]
    depth = render((plane(2.0), bar(elbow, wrist, 0.03), disc(hand, 0.04)))
    points = arm_points(depth, depth > 0, (0, 0), KINECT, elbow, 0.6)
    settings = (0.20, 0.08, 0.06, 0.03, np.zeros((0, 8)), 20)
    cut = hand_at_tracked_wrist(points, elbow, wrist, settings)
    np.testing.assert_allclose(cut.position, hand, atol=0.004)
    # Cut the other way (the wrist taken for the elbow) it finds the forearm, not the hand.
    back = hand_at_tracked_wrist(points, wrist, elbow, settings)
    assert back is None or np.linalg.norm(back.position - hand) > 0.1
    assert hand_at_tracked_wrist(points, wrist, wrist, settings) is None


def test_a_hand_is_lost_at_a_tracked_wrist_only_when_the_wrist_is_tracked():
    chain = ARMS[Side.LEFT]
    states = np.full(25, int(TrackingState.TRACKED))
    usable = np.ones(25, bool)
    assert not hand_lost_at_tracked_wrist(states, usable, chain)
    states[chain.hand] = int(TrackingState.INFERRED)
    assert hand_lost_at_tracked_wrist(states, usable, chain)
    usable[chain.elbow] = False
    assert not hand_lost_at_tracked_wrist(states, usable, chain)
    usable[chain.elbow] = True
    states[chain.wrist] = int(TrackingState.INFERRED)
    assert not hand_lost_at_tracked_wrist(states, usable, chain)


# A forearm along x: elbow at the origin's left, the corrected wrist 25 cm on.
FOREARM_ELBOW = np.array([-0.15, 0.05, 1.8])
TAKEN_BACK = np.array([0.10, 0.05, 1.8])
# A search wrist at the forearm length from the elbow (the swing table's), 7 cm away.
AT_LENGTH = FOREARM_ELBOW + 0.25 * np.array([0.96, 0.28, 0.0])


def taken_back(reason: str = UNPULLED) -> JointEstimate:
    return JointEstimate(TAKEN_BACK.copy(), Method.KINEMATICS, reason)


def test_a_hand_beside_a_taken_back_wrist_contradicts_it():
    search = AT_LENGTH
    beside = TAKEN_BACK + [0.02, 0.07, 0.0]
    assert hand_beside_wrist(taken_back(), beside, FOREARM_ELBOW, search)
    # Beyond the wrist along the forearm (a bent wrist's hand too) it does not.
    assert not hand_beside_wrist(taken_back(), TAKEN_BACK + [0.09, 0.0, 0.0],
                                 FOREARM_ELBOW, search)
    assert not hand_beside_wrist(taken_back(), TAKEN_BACK + [0.07, 0.07, 0.0],
                                 FOREARM_ELBOW, search)
    # Near the forearm's line (on the forearm), it does not either.
    assert not hand_beside_wrist(taken_back(), TAKEN_BACK + [0.02, 0.03, 0.0],
                                 FOREARM_ELBOW, search)
    # A wrist not taken back from a pull, or taken back too far, is not trusted.
    assert not hand_beside_wrist(taken_back('frozen_guess'), beside, FOREARM_ELBOW, search)
    assert not hand_beside_wrist(taken_back(), beside, FOREARM_ELBOW,
                                 TAKEN_BACK + [-0.25, 0.0, 0.0])
    assert not hand_beside_wrist(taken_back(), np.full(3, np.nan), FOREARM_ELBOW, search)


def test_a_search_seeded_by_the_pulled_guess_inside_the_forearm_is_cut_at_the_wrist():
    beyond = TAKEN_BACK + [0.09, 0.0, 0.0]
    # The search wrist 3 cm nearer the elbow (the pulled guess): even a hand beyond the
    # corrected wrist is cut there.
    inside = FOREARM_ELBOW + 0.22 * np.array([0.9, 0.436, 0.0])
    assert hand_beside_wrist(taken_back(), beyond, FOREARM_ELBOW, inside)
    # A search wrist at the forearm length is not.
    assert not hand_beside_wrist(taken_back(), beyond, FOREARM_ELBOW, AT_LENGTH)
    assert not hand_beside_wrist(taken_back('tracker_wrist_on_arm'), beyond, FOREARM_ELBOW,
                                 inside)


def test_a_lost_hand_is_cut_at_a_tracked_or_a_trusted_corrected_wrist():
    chain = ARMS[Side.LEFT]
    positions = np.zeros((25, 3))
    positions[chain.elbow], positions[chain.wrist] = FOREARM_ELBOW, AT_LENGTH
    states = np.full(25, int(TrackingState.TRACKED))
    usable = np.ones(25, bool)
    beside = TAKEN_BACK + [0.02, 0.07, 0.0]
    args = (positions, taken_back(), beside, positions[chain.wrist])
    states[chain.hand] = int(TrackingState.INFERRED)
    wrist, reason = cut_wrist(states, usable, chain, *args)
    assert reason == 'hand_at_tracked_wrist'
    np.testing.assert_allclose(wrist, positions[chain.wrist])
    states[chain.wrist] = int(TrackingState.INFERRED)
    wrist, reason = cut_wrist(states, usable, chain, *args)
    assert reason == 'hand_at_corrected_wrist'
    np.testing.assert_allclose(wrist, TAKEN_BACK)
    assert cut_wrist(states, usable, chain, positions, taken_back(),
                     TAKEN_BACK + [0.09, 0.0, 0.0], positions[chain.wrist]) is None
    states[chain.hand] = int(TrackingState.TRACKED)
    assert cut_wrist(states, usable, chain, *args) is None


def test_a_hand_the_search_found_too_few_pixels_of_is_cut_at_any_corrected_wrist():
    chain = ARMS[Side.LEFT]
    positions = np.zeros((25, 3))
    positions[chain.elbow], positions[chain.wrist] = FOREARM_ELBOW, AT_LENGTH
    states = np.full(25, int(TrackingState.INFERRED))
    states[chain.elbow] = int(TrackingState.TRACKED)
    usable = np.ones(25, bool)
    beyond = TAKEN_BACK + [0.09, 0.0, 0.0]
    frozen = taken_back('frozen_guess')
    # A hand beyond a frozen guess's wrist is left to the search where it found one...
    assert cut_wrist(states, usable, chain, positions, frozen, beyond, AT_LENGTH, '') is None
    # ...and cut at that wrist where it found too few pixels.
    wrist, reason = cut_wrist(states, usable, chain, positions, frozen, beyond, AT_LENGTH,
                              'hand_too_few_pixels')
    assert reason == 'hand_at_corrected_wrist'
    np.testing.assert_allclose(wrist, TAKEN_BACK)
    # Not without a finite wrist, nor for a TRACKED hand.
    lost = JointEstimate(np.full(3, np.nan), Method.KINEMATICS, 'frozen_guess')
    assert cut_wrist(states, usable, chain, positions, lost, beyond, AT_LENGTH,
                     'hand_too_few_pixels') is None
    states[chain.hand] = int(TrackingState.TRACKED)
    assert cut_wrist(states, usable, chain, positions, frozen, beyond, AT_LENGTH,
                     'hand_too_few_pixels') is None
