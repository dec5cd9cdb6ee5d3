"""Tests of core/misplaced_search.py: searched hands placed by another pose or behind the arm."""

import numpy as np
import pytest

from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.misplaced_search import (BEHIND_REASON, MISPLACED_M, ON_TRACK_REASON,
                                               REASON, end_over_search_behind,
                                               guess_over_misplaced_search, off_track)
from kinhand_ros.core.types import ArmResult, BodySkeleton, Intrinsics, JointEstimate, Method

INTRINSICS = Intrinsics(365.0, 365.0, 256.0, 212.0, 512, 424)
ROI = Roi(150, 200, 270, 320)
CHAIN = ARMS[Side.LEFT]
GUESS = np.array([0.05, 0.02, 1.5])
GUESS_WRIST = GUESS + [0.0, -0.08, 0.0]
# The search was placed by a table wrist 20 cm off the tracker's (another pose's).
FAR_WRIST = GUESS_WRIST + [0.2, 0.0, 0.0]
FOUND = np.array([0.25, 0.1, 1.45])


def region(surface_m: float = 1.48) -> BodyRegion:
    """A body whose surface lies at ``surface_m`` over its whole region of interest."""
    shape = (ROI.bottom - ROI.top, ROI.right - ROI.left)
    raw = np.full(shape, surface_m, dtype=np.float32)
    return BodyRegion(ROI, raw > 0, raw.copy(), 'body_index', raw)


def skeleton(hand_state: int = TrackingState.INFERRED,
             wrist_state: int = TrackingState.INFERRED) -> BodySkeleton:
    positions = np.zeros((JOINT_COUNT, 3))
    positions[:, 2] = 2.0
    positions[CHAIN.hand] = GUESS
    positions[CHAIN.wrist] = GUESS_WRIST
    positions[CHAIN.elbow] = GUESS_WRIST + [0.0, -0.25, 0.0]
    states = np.full(JOINT_COUNT, TrackingState.TRACKED, dtype=np.uint8)
    states[CHAIN.hand], states[CHAIN.wrist] = hand_state, wrist_state
    return BodySkeleton(1, positions, states)


def found_result(method: Method = Method.DEPTH_CENTROID, reason: str = '') -> ArmResult:
    wrist = JointEstimate(GUESS_WRIST + [0.01, 0.0, 0.0], Method.KINEMATICS, 'unpulled')
    return ArmResult(Side.LEFT, wrist, JointEstimate(FOUND.copy(), method, reason), 3, 120)


def run(result=None, search_wrist=FAR_WRIST, body=None, surface_m=1.48, fits=True):
    calls = []

    def wrist_fits_arm() -> bool:
        calls.append(1)
        return fits
    out = guess_over_misplaced_search(
        result or found_result(), search_wrist, body or skeleton(),
        CHAIN, np.ones(JOINT_COUNT, dtype=bool), region(surface_m), INTRINSICS, wrist_fits_arm)
    return out, calls


def test_a_search_placed_far_from_the_trackers_wrist_gives_way_to_a_borne_out_guess():
    result = found_result()
    out, calls = run(result)
    np.testing.assert_array_equal(out.hand.position, GUESS)
    assert out.hand.method == Method.DEPTH_REFINED and out.hand.reason == REASON
    assert out.wrist is result.wrist           # the wrist is left as it is
    assert (out.swing_table_size, out.hand_pixel_count) == (3, 120)
    assert calls == [1]


def test_a_search_placed_near_the_trackers_wrist_keeps_its_hand():
    near = GUESS_WRIST + [0.9 * MISPLACED_M, 0.0, 0.0]
    result = found_result()
    out, calls = run(result, search_wrist=near)
    assert out is result and calls == []


@pytest.mark.parametrize('surface_m', [0.0, 1.40, 1.53])
def test_a_guess_the_depth_does_not_bear_out_is_not_taken(surface_m):
    result = found_result()
    out, calls = run(result, surface_m=surface_m)
    assert out is result and calls == []


def test_a_guess_whose_wrist_is_off_the_arm_is_not_taken():
    result = found_result()
    out, calls = run(result, fits=False)
    assert out is result and calls == [1]


@pytest.mark.parametrize('method, reason', [
    (Method.DEPTH_CENTROID, 'arm_end'), (Method.DEPTH_CENTROID, 'hand_at_corrected_wrist'),
    (Method.DEPTH_REFINED, 'tracker_hand_agrees'),
    (Method.TRACKER_FALLBACK, 'hand_too_few_pixels')])
def test_only_the_searchs_own_hand_is_replaced(method, reason):
    result = found_result(method, reason)
    out, _ = run(result)
    assert out is result


@pytest.mark.parametrize('hand_state, wrist_state', [
    (TrackingState.TRACKED, TrackingState.INFERRED),
    (TrackingState.INFERRED, TrackingState.TRACKED)])
def test_a_tracked_hand_or_wrist_is_left_alone(hand_state, wrist_state):
    result = found_result()
    out, calls = run(result, body=skeleton(hand_state, wrist_state))
    assert out is result and calls == []


def test_an_unusable_guess_is_left_alone():
    result = found_result()
    usable = np.ones(JOINT_COUNT, dtype=bool)
    usable[CHAIN.hand] = False
    out = guess_over_misplaced_search(result, FAR_WRIST, skeleton(), CHAIN, usable, region(),
                                      INTRINSICS, lambda: True)
    assert out is result


def test_the_arm_corrector_passes_every_searched_hand_through_it(monkeypatch):
    # The arm step's last say on the hand (the arm of test_arm_correction: its INFERRED hand
    # found by the search, placed by the tracker's own wrist), with the wrist it was placed by.
    from test_arm_correction import WRIST, _correct, _scene, _skeleton

    from kinhand_ros.core import lost_hand_review
    seen = []

    def spy(result, search_wrist, *args):
        seen.append((result.hand.reason, np.asarray(search_wrist).copy()))
        return guess_over_misplaced_search(result, search_wrist, *args)
    def behind_spy(result, *args):
        seen_behind.append(result.hand.reason)
        return end_over_search_behind(result, *args)
    seen_behind = []
    monkeypatch.setattr(lost_hand_review, 'guess_over_misplaced_search', spy)
    monkeypatch.setattr(lost_hand_review, 'end_over_search_behind', behind_spy)
    region, _ = _scene()
    result = _correct(region, _skeleton())
    assert len(seen) == 1 and result.hand.reason == 'tracker_hand_agrees'
    assert seen_behind == ['tracker_hand_agrees']
    assert np.linalg.norm(seen[0][1] - WRIST) < 0.03


class _End:
    """A followed arm's end as ``ArmCorrector._depth_hand`` gives it (its cut is the hand)."""

    def __init__(self, position: np.ndarray, count: int) -> None:
        self.cut = type('Cut', (), {'position': position, 'count': count})()


def behind_result(behind_m: float, reason: str = '') -> ArmResult:
    """A searched hand ``behind_m`` farther from the camera than its (corrected) wrist."""
    wrist = JointEstimate(GUESS_WRIST.copy(), Method.KINEMATICS, 'unpulled')
    hand = GUESS_WRIST + [0.02, 0.03, behind_m]
    return ArmResult(Side.LEFT, wrist, JointEstimate(hand, Method.DEPTH_CENTROID, reason), 3, 90)


def follow(end=None):
    calls = []

    def lost_end():
        calls.append(1)
        return end
    return lost_end, calls


def test_a_searched_hand_behind_its_wrist_gives_way_to_the_followed_arms_end():
    # The torso 12 cm behind a forearm folded across the chest.
    end = _End(GUESS.copy(), 140)
    lost_end, calls = follow(end)
    result = behind_result(0.12)
    out = end_over_search_behind(result, skeleton(), CHAIN, lost_end)
    np.testing.assert_array_equal(out.hand.position, GUESS)
    assert out.hand.method == Method.DEPTH_CENTROID and out.hand.reason == BEHIND_REASON
    assert out.wrist is result.wrist and out.hand_pixel_count == 140 and calls == [1]


def test_a_searched_hand_beside_or_in_front_of_its_wrist_is_kept():
    for behind_m in (0.08, 0.0, -0.15):
        lost_end, calls = follow(_End(GUESS.copy(), 140))
        result = behind_result(behind_m)
        assert end_over_search_behind(result, skeleton(), CHAIN, lost_end) is result
        assert calls == []


def test_without_a_followed_end_the_searched_hand_is_kept():
    result = behind_result(0.12)
    assert end_over_search_behind(result, skeleton(), CHAIN, None) is result
    lost_end, calls = follow(None)
    assert end_over_search_behind(result, skeleton(), CHAIN, lost_end) is result
    assert calls == [1]


@pytest.mark.parametrize('reason', ['arm_end', 'tracker_hand_agrees', 'hand_at_tracked_wrist'])
def test_only_a_searched_hand_is_replaced_by_the_end(reason):
    lost_end, calls = follow(_End(GUESS.copy(), 140))
    result = behind_result(0.12, reason)
    assert end_over_search_behind(result, skeleton(), CHAIN, lost_end) is result
    tracked = behind_result(0.12)
    assert end_over_search_behind(tracked, skeleton(TrackingState.TRACKED), CHAIN,
                                  lost_end) is tracked
    assert calls == []


class _FrontEnd(_End):
    """A followed arm's end, found in front of the chest or not."""

    def __init__(self, position: np.ndarray, in_front: bool) -> None:
        super().__init__(position, 120)
        self.end = type('End', (), {'in_front': in_front})()


def test_a_searched_hand_on_a_sitting_chest_behind_the_arms_end_gives_way_to_it():
    # The search took the chest 3 cm behind the wrist; the end in front of it is 10 cm nearer.
    result = behind_result(0.03)
    hand_z = float(result.hand.position[2])
    chest_front = hand_z + 0.02
    end = GUESS_WRIST + [0.03, 0.03, -0.07]
    lost_end, calls = follow(_FrontEnd(end, True))
    out = end_over_search_behind(result, skeleton(), CHAIN, lost_end, chest_front)
    np.testing.assert_array_equal(out.hand.position, end)
    assert out.hand.reason == BEHIND_REASON and calls == [1]
    # Without the chest (a standing body), the rule of the wrist alone: kept, not followed.
    lost_end, calls = follow(_FrontEnd(end, True))
    assert end_over_search_behind(result, skeleton(), CHAIN, lost_end) is result
    assert calls == []


def test_a_searched_hand_off_the_chest_or_near_the_end_is_kept():
    result = behind_result(0.03)
    hand_z = float(result.hand.position[2])
    end = GUESS_WRIST + [0.03, 0.03, -0.07]
    # The searched hand well in front of the chest (on the lap), no track to tell them apart.
    lost_end, calls = follow(_FrontEnd(end, True))
    assert end_over_search_behind(result, skeleton(), CHAIN, lost_end, hand_z + 0.2) is result
    assert calls == [1]
    # An end not in front of the chest, or one less than 6 cm nearer than the hand.
    for found in (_FrontEnd(end, False), _FrontEnd(result.hand.position - [0, 0, 0.04], True)):
        lost_end, calls = follow(found)
        assert end_over_search_behind(result, skeleton(), CHAIN, lost_end, hand_z) is result
        assert calls == [1]



def test_a_searched_hand_off_the_end_and_off_the_track_gives_way_to_the_end():
    # A searched hand on the lap 12 cm from the end in front of the chest, where the track
    # expects the hand within 2 cm of the end.
    result = behind_result(0.0)
    end = result.hand.position + [0.06, -0.1, -0.02]
    predicted = end + [0.0, 0.02, 0.0]
    assert off_track(result.hand.position, end, predicted)
    lost_end, calls = follow(_FrontEnd(end, True))
    chest = float(result.hand.position[2]) + 0.2
    out = end_over_search_behind(result, skeleton(), CHAIN, lost_end, chest, predicted)
    np.testing.assert_array_equal(out.hand.position, end)
    assert out.hand.reason == ON_TRACK_REASON
    # The track nearer the searched hand, no track, an end near the hand, or one beside the
    # chest: kept.
    near_hand = result.hand.position + [0.0, 0.0, 0.01]
    assert not off_track(result.hand.position, end, near_hand)
    assert not off_track(result.hand.position, end, None)
    assert not off_track(result.hand.position, result.hand.position + [0.04, 0.0, 0.0], end)
    for found, expected in ((_FrontEnd(end, True), near_hand), (_FrontEnd(end, False), predicted)):
        lost_end, _ = follow(found)
        assert end_over_search_behind(result, skeleton(), CHAIN, lost_end, chest,
                                      expected) is result
