"""The tracker's own INFERRED hand, where the depth bears it out.

A tracker that marks a hand INFERRED still often puts it on the hand (at a desk, a hand
held still in front of the body), and there the paper's hand beyond the wrist is often 2-3
cm off: the hand rests against the desk or the body. Such a guess is borne out by the depth
when around its pixel the body's own surface lies just in front of it (as in front of a
joint inside the hand), near its wrist, with the tracker's own wrist on the arm, and when it
lies within a few centimetres of the hand found in the depth: then the two are averaged, or
the guess is kept as it is where that hand touches another surface (the desk, the body: its
segment may hold part of it) and the tracker's TRACKED hands have sat on the visible hand
centre (their steady gap across the arm from the hand cut is small).
A guess that froze where the hand was, or drifted toward the hip, fails one of these.

A hand lost beside a TRACKED wrist is the paper's hand cut at that wrist along the forearm
(``hand_at_tracked_wrist``): a drifted or frozen guess says nothing of the hand's direction,
and the wrist places the cut. On real depth (subjects 1-4) that cut is right for 64% of the
200 such INFERRED hands, against 53% for the arm's end or the search around the guess; the
direction toward the last corrected hand (the track) gets 40%, a re-cut along the first
cut's direction 52%.

A borne-out guess is also kept where the depth's hand jumped away from the hand's own track
(``hand_track``: the search took another body part or the desk) while the guess stays on it.
"""

import math
from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.arm_state import ArmState, estimate
from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.hand_centroid import HandSegment
from kinhand_ros.core.hand_cut import ArmPoints, HandCut, cut_hand
from kinhand_ros.core.hand_fusion import touches
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.narrow_hand import guess_on_narrow_hand
from kinhand_ros.core.occlusion import depth_around, surface_count
from kinhand_ros.core.pulled_hand_direction import cut_along_guess
from kinhand_ros.core.pulled_wrist import UNPULLED
from kinhand_ros.core.types import ArmResult, BodySkeleton, Intrinsics, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, largest_difference, norm

# The visible surface lies this far in front of the hand joint at most (a hand is 3-5 cm
# thick) and not behind it by more than the depth noise.
_SURFACE_IN_FRONT_M = 0.04
_SURFACE_BEHIND_M = 0.015
# The share of the pixel window (``occlusion.depth_around``) that must show that surface.
_SURFACE_SHARE = 0.6
# A hand joint lies at most this far from its wrist.
_HAND_REACH_M = 0.2
# The guess and the depth's hand agree within this, on every axis. The matrix's desk
# cells: 0.03-0.04 m bring a tracker whose INFERRED hands are right from 67% back to
# 82-91% and change no other cell for the worse; real depth loses 0.3 points (40.3 -> 40.0).
_AGREE_M = 0.04
# An agreeing guess is kept as it is (not averaged with a depth hand that touches a surface)
# only within these of the depth's hand and of the track's prediction: in the matrix's
# desk cells a right guess lies 1.6-2.6 cm from such a depth hand and a drifted one 2.7-3.3
# cm; without the track condition the out_of_plane scene's left INFERRED hands fall from
# 98.4 to 95.1%.
_KEEP_AGREE_M = 0.025
_KEEP_ON_TRACK_M = 0.02
# A tracker whose TRACKED hands' steady gap from the hand cut (``hand_fusion``) is below this
# across the arm, over at least _CENTRE_SAMPLES cuts, reports the visible hand centre. The
# simulator's visible-centre trackers stay below 0.6 cm, its palm and knuckle ones are at
# 1.3-3.5 cm and the Kinect v1 SDK at 1.6-4.7 cm (hand_fusion.py).
_CENTRE_ACROSS_M = 0.01
_CENTRE_SAMPLES = 10
# A guess within this of the track's prediction (every axis) is on the hand's track, and a
# depth hand beyond _OFF_TRACK_M of it (on some axis) left it. The matrix's desk cells: at
# 0.10 m a tracker whose INFERRED hands are right goes from 91.3 to 96.8% (desk_reach/close)
# and stays at 85.7% (desk_point/sitting, whose depth hands are 4-6 cm off); at 0.045 m both
# are at 100% and no other cell changes for the worse.
_ON_TRACK_M = 0.03
_OFF_TRACK_M = 0.045
_TRACKED = int(TrackingState.TRACKED)
# The cut's depth is seeded this far beyond the wrist along the forearm (mid-palm).
_SEED_BEYOND_WRIST_M = 0.07
# The reasons of corrected INFERRED wrists a lost hand may be cut at: a wrist taken back from
# the body's pull (real depth, subjects 1-4: 12-18 mm off the SDK wrist).
_CUT_AT_REASONS = frozenset((UNPULLED,))
# A hand the paper's search found too few pixels of is cut at the corrected wrist, whatever
# that wrist's reason: the tracker's guess it falls back to lies 15-50 cm off. Real depth,
# subjects 1-4: 12 more of about 60 such INFERRED hands right; no matrix cell has one
# that goes the wrong way (cutting the search's own hands there instead moves 250 of the
# desk cells' right hands away: the simulator's hand is the visible centre, 8-12 cm beyond).
_UNFOUND_REASONS = frozenset(('hand_too_few_pixels',))
# A hand found less than _BEYOND_M beyond such a wrist along the forearm and more than
# _BESIDE_M off the forearm's line lies beside it, not beyond: the cut at the wrist is then
# right more often. Real depth, subjects 1-4: 84 such hands, 33 more right; the simulator's
# hands lie 8-12 cm beyond (there the search is right and the cut wrong: 6 cm moves one
# out_of_plane hand and one in each desk_reach cell the wrong way). A wrist taken back by
# more than _MAX_TAKEN_BACK_M (the matrix's desk_chest: 28 cm, 26 cm off the true wrist) is
# not trusted.
_BEYOND_M = 0.05
_BESIDE_M = 0.05
_MAX_TAKEN_BACK_M = 0.2
# A search wrist more than this nearer the elbow than the corrected wrist was the pulled
# guess itself: the search then looked around the pulled wrist. Real depth, subjects 1-4:
# 225 such hands, 83 more right cut at the corrected wrist; the simulator's searches around
# such arms use the swing table's or a kinematic wrist at the forearm length (no such hand).
_SHORT_M = 0.01


def hand_lost_at_tracked_wrist(states: np.ndarray, usable: np.ndarray, chain: ArmChain) -> bool:
    """Whether the arm's hand is not TRACKED while its wrist is, with a usable elbow.

    Args:
        states: (25,) the tracker's joint states.
        usable: (25,) which joints are usable (finite, in front of the camera).
        chain: the arm's joints.
    """
    return bool(states[chain.hand] != _TRACKED and states[chain.wrist] == _TRACKED
                and usable[chain.wrist] and usable[chain.elbow])


def cut_wrist(states: np.ndarray, usable: np.ndarray, chain: ArmChain, positions: np.ndarray,
              wrist: JointEstimate, hand: np.ndarray, search_wrist: np.ndarray,
              hand_reason: str = '') -> Optional[tuple[np.ndarray, str]]:
    """The wrist a lost hand is cut at (``hand_at_tracked_wrist``), and the hand's reason.

    Args:
        states: (25,) the tracker's joint states.
        usable: (25,) which joints are usable (finite, in front of the camera).
        chain: the arm's joints.
        positions: (25, 3) the tracker's joints.
        wrist: the arm's corrected wrist estimate.
        hand: (3,) the arm's corrected hand so far.
        search_wrist: (3,) the wrist the paper's hand search used.
        hand_reason: the reason of the arm's corrected hand so far.

    Returns:
        The TRACKED wrist (reason ``hand_at_tracked_wrist``); for a hand and wrist both not
        TRACKED, the corrected wrist where ``hand_beside_wrist``, or where the paper's
        search found too few hand pixels (_UNFOUND_REASONS) and the corrected wrist is
        finite (reason ``hand_at_corrected_wrist``); else None.
    """
    if hand_lost_at_tracked_wrist(states, usable, chain):
        return positions[chain.wrist], 'hand_at_tracked_wrist'
    if (states[chain.hand] == _TRACKED or states[chain.wrist] == _TRACKED
            or not usable[chain.elbow]):
        return None
    unfound = hand_reason in _UNFOUND_REASONS and all_finite(wrist.position)
    if not unfound and not hand_beside_wrist(wrist, hand, positions[chain.elbow],
                                             search_wrist):
        return None
    return wrist.position, 'hand_at_corrected_wrist'


def hand_at_wrist(skeleton: BodySkeleton, usable: np.ndarray, chain: ArmChain,
                  search_wrist: np.ndarray, result: ArmResult,
                  cut_along: Callable[[np.ndarray, Optional[np.ndarray]], Optional[HandCut]],
                  steady: bool) -> ArmResult:
    """The arm's result with a lost hand beside a TRACKED or trusted corrected wrist cut there.

    Args:
        skeleton: the body's skeleton.
        usable: (25,) which joints are usable.
        chain: the arm's joints.
        search_wrist: (3,) the wrist the paper's hand search used.
        result: the arm's result so far (its wrist is the corrected one).
        cut_along: the paper's hand cut beyond a wrist along a unit direction (None: along
            the forearm).
        steady: whether the tracker's guesses moved as one pair (``cut_along_guess``).

    Returns:
        ``result``, its hand the cut (``cut_wrist``'s wrist and reason) where there is one;
        at an unpulled wrist along the pulled guess's direction (``cut_along_guess``).
    """
    at = cut_wrist(skeleton.states, usable, chain, skeleton.positions, result.wrist,
                   result.hand.position, search_wrist, result.hand.reason)
    cut, reason = (None, '') if at is None else cut_along_guess(at, skeleton, usable, chain,
                                                                result.wrist, cut_along, steady)
    return result if cut is None else replace(
        result, hand=estimate(cut.position, Method.DEPTH_CENTROID, reason),
        hand_pixel_count=cut.count)


def hand_beside_wrist(wrist: JointEstimate, hand: np.ndarray, elbow: np.ndarray,
                      search_wrist: np.ndarray) -> bool:
    """Whether a hand found around an INFERRED wrist is to be cut at the corrected wrist.

    It is where the corrected wrist was taken back from the body's pull (its reason in
    _CUT_AT_REASONS) by less than _MAX_TAKEN_BACK_M from the wrist the search used, and
    either that search wrist lay more than _SHORT_M nearer the elbow than the corrected one
    (the search was seeded by the pulled guess, inside the forearm), or the hand lies beside
    the corrected wrist rather than beyond it: less than _BEYOND_M beyond it along the
    forearm (elbow to corrected wrist) and more than _BESIDE_M off the forearm's line.

    Args:
        wrist: the corrected wrist estimate.
        hand: (3,) the hand found so far.
        elbow: (3,) the elbow.
        search_wrist: (3,) the wrist the hand search used.
    """
    position = wrist.position
    if wrist.reason not in _CUT_AT_REASONS or not (
            all_finite(position) and all_finite(hand)
            and all_finite(elbow) and all_finite(search_wrist)):
        return False
    if norm(position - search_wrist) >= _MAX_TAKEN_BACK_M:
        return False
    forearm = position - elbow
    length = norm(forearm)
    if length < 1e-6:
        return False
    if length - norm(search_wrist - elbow) > _SHORT_M:
        return True
    offset = hand - position
    along = float(offset @ forearm) / length
    across = norm(offset - along * forearm / length)
    return along < _BEYOND_M and across > _BESIDE_M


def hand_at_tracked_wrist(points: ArmPoints, elbow: np.ndarray, wrist: np.ndarray,
                          settings: tuple, direction: Optional[np.ndarray] = None
                          ) -> Optional[HandCut]:
    """The hand cut beyond a TRACKED wrist along the forearm, for a hand the tracker lost.

    Args:
        points: the body's points around the arm.
        elbow: (3,) the elbow.
        wrist: (3,) the TRACKED wrist.
        settings: ``cut_hand``'s length, radius, depth band, cut, exclusion and minimum
            pixel count, in that order (and optionally its ``behind_m``).
        direction: (3,) the unit direction to cut along instead of the forearm, or None.

    Returns:
        The cut, or None (elbow and wrist on top of each other, or too few points).
    """
    if direction is None:
        forearm = np.asarray(wrist, np.float64) - np.asarray(elbow, np.float64)
        length = float(np.sqrt(forearm @ forearm))
        if not np.isfinite(length) or length < 1e-6:
            return None
        direction = forearm / length
    return cut_hand(points, wrist, direction, wrist + _SEED_BEYOND_WRIST_M * direction,
                    *settings)


def borne_out_guess(state: ArmState, stamp_s: float, region: BodyRegion,
                    intrinsics: Intrinsics, guess: np.ndarray, segment: HandSegment,
                    elbow: np.ndarray, wrist: np.ndarray,
                    wrist_fits_arm: Callable[[], bool], *,
                    elbow_tracked: bool) -> Optional[JointEstimate]:
    """The INFERRED hand from the tracker's guess, where the depth bears it out (``agreed_hand``).

    Args:
        state: the arm's state (the tracker's gaps from the hand cut, the hand's track).
        stamp_s: this frame's time.
        region: the body's region.
        intrinsics: the intrinsics of the grid ``region`` lies on.
        guess: (3,) the tracker's INFERRED hand.
        segment: the hand found in the depth beyond the wrist.
        elbow: (3,) the arm's elbow.
        wrist: (3,) the wrist used for this arm.
        wrist_fits_arm: see ``agreed_hand``.
        elbow_tracked: whether the elbow is TRACKED (its motion tells a frozen guess).

    Returns:
        A DEPTH_REFINED estimate with ``agreed_hand``'s reason, or None.
    """
    gaps = state.tracker_gaps
    centre_like = tracker_centre_like(len(gaps), gaps.medians() if len(gaps) else None)

    def touching() -> bool:
        return centre_like and touches(segment, region, intrinsics, elbow, wrist)

    # Where the window is blind (a narrow hand), only a moving guess of a tracker shown to
    # report the visible centre is borne out by the hand's own pixels.
    def on_narrow_hand() -> bool:
        return (moved and centre_like
                and guess_on_narrow_hand(segment, intrinsics, guess, elbow, wrist))
    found = segment.position
    # A guess frozen or standing within the jitter (``frozen_guess``) is off the hand's track.
    state.track.guess_frozen(guess, False, elbow if elbow_tracked else None, stamp_s)
    moved = state.track.guess_moved(guess) and not state.track.guess_test.standing
    predicted = state.track.predict(stamp_s) if moved else None
    agreed = agreed_hand(region, intrinsics, guess, found, wrist, wrist_fits_arm,
                         predicted, touching, on_narrow_hand)
    return None if agreed is None else estimate(agreed[0], Method.DEPTH_REFINED, agreed[1])


def agreed_hand(region: BodyRegion, intrinsics: Intrinsics, guess: np.ndarray,
                found: np.ndarray, wrist: np.ndarray, wrist_fits_arm: Callable[[], bool],
                predicted: Optional[np.ndarray] = None,
                touching: Callable[[], bool] = lambda: False,
                on_narrow_hand: Callable[[], bool] = lambda: False
                ) -> Optional[tuple[np.ndarray, str]]:
    """The tracker's INFERRED hand (or its mean with the depth's), where the depth bears it out.

    Args:
        region: the body's region.
        intrinsics: the intrinsics of the grid ``region`` lies on.
        guess: (3,) the tracker's INFERRED hand.
        found: (3,) the hand found in the depth (the paper's hand beyond the wrist).
        wrist: (3,) the wrist used for this arm.
        wrist_fits_arm: whether the tracker's own wrist lies on the arm at the forearm
            length (called last: it gathers the arm's points).
        predicted: (3,) where the hand's track expects the hand, or None.
        touching: whether the depth's hand touches another surface at its depth, with a
            tracker shown to report the visible hand centre (called only for an agreeing,
            borne-out guess): the segment may hold part of that surface, and the guess is
            kept as it is.
        on_narrow_hand: whether the guess lies on the depth's hand where that hand is
            narrower than ``guess_on_hand``'s window (``narrow_hand``; called only where
            the window does not bear the guess out).

    Returns:
        The hand and its reason (``tracker_hand_agrees``: the mean of the two, or the guess
        of a centre-like tracker; ``tracker_hand_on_track``: the guess, the depth's hand
        having jumped off the track), or None where the guess is not borne out.
    """
    if not (all_finite(found) and all_finite(guess)):
        return None
    if on_track(guess, found, predicted):
        hand, reason = guess.copy(), 'tracker_hand_on_track'
    elif largest_difference(found, guess) <= _AGREE_M:
        hand, reason = None, 'tracker_hand_agrees'
    else:
        return None
    if not (guess_on_hand(region, intrinsics, guess, wrist) or on_narrow_hand()):
        return None
    if not wrist_fits_arm():
        return None
    if hand is None:
        hand = (guess.copy() if kept_as_is(guess, found, predicted, touching)
                else 0.5 * (guess + found))
    return hand, reason


def kept_as_is(guess: np.ndarray, found: np.ndarray, predicted: Optional[np.ndarray],
               touching: Callable[[], bool]) -> bool:
    """Whether an agreeing, borne-out guess is kept as it is rather than averaged.

    It is where it lies nearer the depth's hand than a hand resting on a desk biases that
    hand (_KEEP_AGREE_M), on the hand's track (within _KEEP_ON_TRACK_M of its prediction),
    and the depth's hand touches another surface (``touching``, measured last).
    """
    if predicted is None or largest_difference(guess, found) > _KEEP_AGREE_M:
        return False
    return (largest_difference(guess, predicted) <= _KEEP_ON_TRACK_M) and touching()


def on_track(guess: np.ndarray, found: np.ndarray, predicted: Optional[np.ndarray]) -> bool:
    """Whether ``guess`` follows the hand's track where the depth's hand ``found`` left it.

    Args:
        guess: (3,) the tracker's INFERRED hand.
        found: (3,) the hand found in the depth.
        predicted: (3,) the track's prediction for this frame, or None (no recent track).
    """
    if predicted is None or not all_finite(predicted):
        return False
    return (largest_difference(guess, predicted) <= _ON_TRACK_M
            and largest_difference(found, predicted) > _OFF_TRACK_M)


def tracker_centre_like(count: int, median_gap: Optional[np.ndarray]) -> bool:
    """Whether the tracker's TRACKED hands sit on the visible hand centre.

    Args:
        count: how many TRACKED hands' gaps from the hand cut are known.
        median_gap: (3,) their median in the arm's frame (along, across in the image, the
            third axis), or None without any.

    Returns:
        True where at least _CENTRE_SAMPLES gaps are known and their median across the arm
        is below _CENTRE_ACROSS_M.
    """
    if count < _CENTRE_SAMPLES or median_gap is None:
        return False
    return math.hypot(float(median_gap[1]), float(median_gap[2])) < _CENTRE_ACROSS_M


def guess_on_hand(region: BodyRegion, intrinsics: Intrinsics, guess: np.ndarray,
                  wrist: np.ndarray, in_front_m: float = _SURFACE_IN_FRONT_M) -> bool:
    """True where the tracker's hand ``guess`` sits just behind the body's own surface.

    Args:
        region: the body's region (``raw_depth`` in metres, 0 off the body).
        intrinsics: the intrinsics of the grid ``region`` lies on.
        guess: (3,) the tracker's INFERRED hand, camera frame, metres.
        wrist: (3,) the wrist used for this arm.
        in_front_m: how far in front of the guess the surface may lie at most.

    Returns:
        Whether most of the window around the guess's pixel is this body's surface, at most
        a hand's thickness in front of the guess, and the guess is within reach of the wrist.
    """
    if not (all_finite(guess) and all_finite(wrist)) or guess[2] <= 0:
        return False
    if norm(guess - wrist) > _HAND_REACH_M:
        return False
    window = depth_around(region, intrinsics, guess)
    if window is None:
        return False
    low, high = float(guess[2] - in_front_m), float(guess[2] + _SURFACE_BEHIND_M)
    return surface_count(window, low, high) >= _SURFACE_SHARE * window.size
