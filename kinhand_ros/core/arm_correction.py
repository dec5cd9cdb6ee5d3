"""Steps 3 and 4 for one arm of one body: the wrist and the hand, and what the arm learns.

``ArmCorrector`` takes one arm of a body region through the swing table and the wrist (step
3) and the hand (step 4): the paper's hand search beyond the wrist, or, where the tracker lost
the hand and the swing table has not shown that it predicts this arm, the arm followed from
its TRACKED elbow through the depth (``arm_following``): its end is the hand in front of the
body; beside the body it places the hidden wrist, and its end is the hand only where the
paper's search finds none (or another body part). ``ArmState`` is what the arm remembers.
"""

from functools import partial
from typing import Optional

import numpy as np

from kinhand_ros.core import kinematics
from kinhand_ros.core.arm_following import ArmGeometry, wrist_fits_arm
from kinhand_ros.core.arm_segmentation import ArmSplit
from kinhand_ros.core.arm_work import ArmWork, DepthHand
from kinhand_ros.core.arm_state import (HAND_OFFSET_RANGE_M, ArmState, estimate, norm,
                                        tracker_estimate)
from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.hand_contact import contact_share
from kinhand_ros.core.hand_centroid import (ArmHand, find_arm_hand, search_settings,
                                            segment_problem)
from kinhand_ros.core.hand_cut import (DOUBTED_TABLE_WRIST_M, ArmPoints, HandCut, cut_hand,
                                       cut_reach, near_guess, points_around_arm)
from kinhand_ros.core.hand_fusion import TRACKED_CUT_RADIUS_M, fuse, off_centre, wants_cut
from kinhand_ros.core.hanging_end import follow_beside_hip
from kinhand_ros.core.inferred_hand import borne_out_guess, hand_at_tracked_wrist
from kinhand_ros.core.inferred_wrist import final_wrist
from kinhand_ros.core.joints import ARMS, ArmChain, Joint, TrackingState
from kinhand_ros.core.lost_hand_review import review_lost_hand
from kinhand_ros.core.occlusion import behind_body, hidden_guess
from kinhand_ros.core.other_arm import follow_without_other, other_forearm
from kinhand_ros.core.swing_wrist import (choose_wrist, kinematic_wrist_off_arm, learn_swing,
                                          table_trusted)
from kinhand_ros.core.torso_front import follow_off_thighs
from kinhand_ros.core.types import ArmResult, BodySkeleton, Intrinsics, JointEstimate, Method

# Region B's seeds, between the elbow (0) and the kinematic hand (1).
_SEED_FRACTIONS = np.linspace(0.35, 1.0, 8)
# Margin of the hand's crop around the capsule and the guesses, in final kernel radii.
_KERNEL_REACH = 3.5
# The paper's hand on real hands: the box beyond the wrist and the hand's depth band.
_CUT_LENGTH_M = 0.20
_CUT_RADIUS_M = 0.10
_CUT_DEPTH_BAND_M = 0.06
# In front of a sitting body's chest, a tracker's wrist this much deeper than the wrist on the
# followed arm lies behind the forearm (on the chest); a nearer one may be kept where it fits
# the arm (the matrix's desk_face/sitting: 88 such wrists, 16 -> 11 mm).
_WRIST_BEHIND_END_M = 0.02
# A hand direction shorter than this (wrist and hand joints on top of each other) is unknown.
_MIN_HAND_DIRECTION_M = 0.015

# Enum members as plain constants (a lookup on the class costs more than per-arm arithmetic).
_TRACKED = int(TrackingState.TRACKED)
_FAILED = Method.FAILED
_PASSED_THROUGH = Method.PASSED_THROUGH
_KINEMATICS = Method.KINEMATICS
_DEPTH_CENTROID = Method.DEPTH_CENTROID
_TRACKER_FALLBACK = Method.TRACKER_FALLBACK


class ArmCorrector:
    """Steps 3 and 4 of one arm of one body, with the settings they take."""

    def __init__(self, config: CorrectorConfig) -> None:
        """Use ``config`` (already validated)."""
        self.set_config(config)

    def set_config(self, config: CorrectorConfig) -> None:
        """Use ``config`` from now on."""
        self._config = config
        self._search = search_settings(
            config.hand_length_m, config.hand_radius_m, config.hand_kernel_m, config.wrist_cut_m,
            config.hand_refine_radius_m, config.hand_depth_m, True,
            float(config.hand_kernel_m * _KERNEL_REACH), _SEED_FRACTIONS)

    def process(self, state: ArmState, chain: ArmChain, skeleton: BodySkeleton,
                usable: np.ndarray, axes: np.ndarray, region: BodyRegion, split: ArmSplit,
                intrinsics: Intrinsics, stamp_s: float, exclude: np.ndarray) -> ArmResult:
        """Steps 3 and 4 of one arm."""
        work = self._begin_arm(state, chain, skeleton, usable, axes, region, split, intrinsics,
                               stamp_s, exclude)
        if work.result is not None:
            return work.result
        work.view = (region, intrinsics, exclude)
        work.chest_front_m = split.front_m
        return self._end_arm(work)

    def _begin_arm(self, state: ArmState, chain: ArmChain, skeleton: BodySkeleton,
                   usable: np.ndarray, axes: np.ndarray, region: BodyRegion, split: ArmSplit,
                   intrinsics: Intrinsics, stamp_s: float, exclude: np.ndarray) -> ArmWork:
        """Step 3 (the swing table, the wrist) and the arm's hand search (steps 2 and 4)."""
        config = self._config
        positions = skeleton.positions
        shoulder, elbow = positions[chain.shoulder], positions[chain.elbow]
        upper_frame = alpha = None
        if usable[chain.shoulder] and usable[chain.elbow]:
            upper_frame, alpha = kinematics.upper_arm(shoulder, elbow, axes)
        if upper_frame is None:
            reason = 'no_elbow' if not usable[chain.elbow] else 'no_shoulder'
            return ArmWork(state, chain, skeleton, usable, result=ArmResult(
                chain.side, tracker_estimate(skeleton, chain.wrist, usable, reason),
                tracker_estimate(skeleton, chain.hand, usable, reason)))
        all_tracked = learn_swing(state, config, chain, skeleton, usable, upper_frame, alpha,
                                  stamp_s)
        forearm_length = state.forearm.length() or config.default_forearm_m

        wrist, wrist_method, wrist_reason = choose_wrist(
            state, config, chain, skeleton, usable, upper_frame, alpha, forearm_length, stamp_s)
        axis = kinematics.unit(wrist - elbow)
        if axis is None:
            axis = upper_frame[0]
        hand_offset = (state.hand_offsets.median()
                       if len(state.hand_offsets) >= config.forearm_min_samples
                       else config.hand_offset_m)
        kinematic_hand = wrist + hand_offset * axis
        follow = partial(self._depth_hand, state, chain, skeleton, usable, region, split,
                         intrinsics, stamp_s, exclude, forearm_length)
        depth_hand = follow(usable[chain.wrist] and not near_guess(    # a table of another pose
            wrist, positions[chain.wrist], DOUBTED_TABLE_WRIST_M))
        if depth_hand is not None and depth_hand.hand_usable:
            return ArmWork(state, chain, skeleton, usable, wrist, wrist_method, wrist_reason,
                            depth_hand.end.direction, kinematic_hand, False, all_tracked,
                            stamp_s=stamp_s, depth_hand=depth_hand, upper_frame=upper_frame)

        hand_tracked = bool(skeleton.states[chain.hand] == _TRACKED and usable[chain.hand])
        work = ArmWork(state, chain, skeleton, usable, wrist, wrist_method, wrist_reason, axis,
                        kinematic_hand, hand_tracked, all_tracked, stamp_s=stamp_s,
                        upper_frame=upper_frame, beside_end=depth_hand,
                        arm_points=None if depth_hand is None else depth_hand.points,
                        lost_end=None if depth_hand is not None or hand_tracked else partial(
                            follow, True), trackless_end=partial(follow, True, True))
        return self._search_hand(work, region, split, intrinsics, exclude, forearm_length)

    def _search_hand(self, work: ArmWork, region: BodyRegion, split: ArmSplit,
                     intrinsics: Intrinsics, exclude: np.ndarray,
                     forearm_length: float) -> ArmWork:
        """The paper's hand search beyond the wrist (and the cut of a TRACKED hand)."""
        config, chain, usable = self._config, work.chain, work.usable
        positions = work.skeleton.positions
        elbow, wrist, axis = positions[chain.elbow], work.wrist, work.axis
        kinematic_hand = work.kinematic_hand
        # Look beside the body at the tracker's hand, TRACKED and plausible, else the kinematic.
        expected = kinematic_hand
        tracked_hand = positions[chain.hand]
        if work.hand_tracked and norm(tracked_hand - kinematic_hand) <= config.max_correction_m:
            expected = tracked_hand
        # A TRACKED hand only moves onto the depth evidence around it; else every guess is tried.
        starts = [expected]
        if expected is kinematic_hand and usable[chain.hand]:
            starts.append(tracked_hand)
        arm = ArmHand(elbow, wrist, axis, kinematic_hand, np.array(starts, dtype=np.float64),
                      exclude, self._search)
        work.segment = find_arm_hand(arm, region.mask, region.depth, region.raw_depth,
                                     (region.roi.top, region.roi.left), intrinsics,
                                     split.threshold_m)
        work.reason = '' if work.segment is not None else 'hand_outside_image'
        if (work.segment is not None and not work.hand_tracked and usable[chain.hand]
                and usable[chain.wrist]):
            work.agreed_hand = borne_out_guess(
                work.state, work.stamp_s, region, intrinsics, tracked_hand, work.segment,
                elbow, wrist, partial(self._guess_wrist_fits, work, region, intrinsics,
                                      forearm_length),
                elbow_tracked=work.skeleton.states[chain.elbow] == _TRACKED)
        if work.hand_tracked and work.segment is not None:
            work.contact = partial(contact_share, work.segment, region, intrinsics, elbow, wrist)
        if work.wrist_method == _KINEMATICS and work.arm_points is None:
            work.arm_points = points_around_arm(region, intrinsics, elbow, forearm_length)
        if (work.hand_tracked and work.wrist_method == _PASSED_THROUGH
                and wants_cut(work.state, config)):
            work.tracked_cut = self._tracked_cut(region, intrinsics, elbow, wrist, tracked_hand,
                                                 axis, forearm_length, exclude)
        return work

    def _guess_wrist_fits(self, work: ArmWork, region: BodyRegion, intrinsics: Intrinsics,
                          forearm_length: float) -> bool:
        """Whether the tracker's own wrist lies on the arm at the forearm length."""
        if work.arm_points is None:   # gathered once per arm and frame, kept for the wrist
            work.arm_points = points_around_arm(
                region, intrinsics, work.skeleton.positions[work.chain.elbow], forearm_length)
        return self._wrist_kept(work, work.arm_points) is not None

    def _tracked_cut(self, region: BodyRegion, intrinsics: Intrinsics, elbow: np.ndarray,
                     wrist: np.ndarray, hand: np.ndarray, axis: np.ndarray,
                     forearm_length: float, exclude: np.ndarray) -> Optional[HandCut]:
        """The paper's hand beyond a TRACKED wrist, along the hand's own direction."""
        direction = axis
        if norm(hand - wrist) > _MIN_HAND_DIRECTION_M:
            bent = kinematics.unit(hand - wrist)
            direction = bent if bent is not None else axis
        points = points_around_arm(region, intrinsics, elbow, forearm_length, near=(
            wrist, cut_reach(_CUT_LENGTH_M, TRACKED_CUT_RADIUS_M, self._config.wrist_cut_m)))
        return cut_hand(points, wrist, direction, hand, _CUT_LENGTH_M, TRACKED_CUT_RADIUS_M,
                        _CUT_DEPTH_BAND_M, self._config.wrist_cut_m, exclude,
                        self._config.min_hand_pixels)

    def _depth_hand(self, state: ArmState, chain: ArmChain, skeleton: BodySkeleton,
                    usable: np.ndarray, region: BodyRegion, split: ArmSplit,
                    intrinsics: Intrinsics, stamp_s: float, exclude: np.ndarray,
                    forearm_length: float, despite_table: bool = False,
                    trackless: bool = False) -> Optional[DepthHand]:
        """A hand the tracker lost, found at the end of the arm (None: no clear evidence).

        Where the hand is not TRACKED but the elbow is, and the swing table has not shown
        that it predicts this arm's wrist (or ``despite_table``), the arm is followed from
        the elbow to its end through the depth, the wrist put on it at the forearm length,
        and the hand cut beyond that wrist along the hand's own direction. ``trackless``: the
        arm is followed without the hand's track's prediction (``frozen_guess_end``).
        """
        config = self._config
        positions, states = skeleton.positions, skeleton.states
        elbow = positions[chain.elbow]
        settings = (_CUT_LENGTH_M, _CUT_RADIUS_M, _CUT_DEPTH_BAND_M, config.wrist_cut_m,
                    exclude, config.min_hand_pixels)
        hand_tracked = bool(states[chain.hand] == _TRACKED and usable[chain.hand])
        if (hand_tracked or states[chain.elbow] != _TRACKED or not usable[chain.shoulder]
                or (not despite_table and table_trusted(state, self._config))):
            return None
        other = ARMS[chain.side.other]
        other_upper = None
        if usable[other.shoulder] and usable[other.elbow]:
            other_upper = positions[[other.shoulder, other.elbow]]
        front = split.front_m if split.front_m is not None else split.threshold_m
        front = front if front is not None else np.nan
        geometry = ArmGeometry(positions[chain.shoulder], elbow, forearm_length, front,
                               other_upper)
        points = points_around_arm(region, intrinsics, elbow, forearm_length)
        forearm = other_forearm(skeleton, usable, other)
        prediction = None if trackless else state.track.predict(stamp_s)
        gate, least = state.track.gate(stamp_s), config.min_hand_pixels
        end, points = follow_off_thighs(points, geometry, forearm, prediction, gate, least,
                                        None if split.front_m is None else exclude)
        end, points = follow_beside_hip(
            end, points, positions[chain.shoulder], elbow, positions[Joint.SPINE_BASE],
            kinematics.body_axes(positions), partial(
                follow_without_other, geometry=geometry, forearm=forearm,
                prediction=prediction, gate_m=gate, min_pixels=least))
        if end is None:
            return None
        cut = cut_hand(points, end.wrist, end.direction, end.hand, *settings)
        hidden = bool(states[chain.wrist] != _TRACKED and usable[chain.wrist]
                      and behind_body(region, intrinsics, positions[chain.wrist]))
        # An end beside the body (not in front of it) still places a hidden wrist on the arm,
        # but its hand is left to the paper's search, right more often there (real depth, s1-4,
        # the same 267 samples: 32% against 7%); the end is the hand only where it finds none.
        # An end in front of the chest (not of the split) is only an end beside the body.
        usable_end = end.in_front and split.front_m is None
        return None if cut is None else DepthHand(cut, end, points, usable_end, hidden)

    def _end_arm(self, work: ArmWork) -> ArmResult:
        """Step 4's outcome for one arm, the INFERRED wrist's last say, the lost hand's review."""
        forearm = work.state.forearm.length() or self._config.default_forearm_m
        predicted = work.state.track.predict(work.stamp_s)     # before the track takes this hand
        result = (self._end_depth_arm(work) if work.depth_hand is not None
                  else self._end_segment_arm(work))
        (region, intrinsics, _), skeleton, chain = work.view, work.skeleton, work.chain
        wrist = final_wrist(result.wrist, skeleton, chain, work.usable, work.state,
                            work.upper_frame, result.hand, region, intrinsics, work.stamp_s)
        if wrist is not result.wrist:     # replace(result, wrist=wrist), built directly
            result = ArmResult(result.side, wrist, result.hand, result.swing_table_size,
                               result.hand_pixel_count)
        cut_along = partial(self.cut_at, skeleton, chain, *work.view)
        return review_lost_hand(
            result, work, cut_along,
            partial(self._guess_wrist_fits, work, region, intrinsics, forearm),
            forearm + self._config.hand_length_m, predicted)

    def cut_at(self, skeleton: BodySkeleton, chain: ArmChain, region: BodyRegion,
               intrinsics: Intrinsics, exclude: np.ndarray, wrist: np.ndarray,
               direction: Optional[np.ndarray] = None,
               behind_m: Optional[float] = None) -> Optional[HandCut]:
        """The paper's hand cut beyond ``wrist`` along ``direction`` (None: the forearm),
        keeping points up to ``behind_m`` behind the hand's depth (None: the even band)."""
        config, elbow = self._config, skeleton.positions[chain.elbow]
        return hand_at_tracked_wrist(
            points_around_arm(region, intrinsics, elbow, norm(wrist - elbow)), elbow, wrist,
            (_CUT_LENGTH_M, TRACKED_CUT_RADIUS_M, _CUT_DEPTH_BAND_M, config.wrist_cut_m,
             exclude, config.min_hand_pixels, behind_m), direction)

    def _end_depth_arm(self, work: ArmWork) -> ArmResult:
        """The hand (and a hidden wrist) at the end of the followed arm."""
        state, chain = work.state, work.chain
        cut, end = work.depth_hand.cut, work.depth_hand.end
        hand = estimate(cut.position, _DEPTH_CENTROID,
                        'arm_end_in_front' if end.in_front else 'arm_end')
        wrist = (self._arm_end_wrist(work, work.depth_hand)
                 or estimate(work.wrist, work.wrist_method, work.wrist_reason))
        return ArmResult(chain.side, wrist, hand, state.table.size(), cut.count)

    def _arm_end_wrist(self, work: ArmWork, depth_hand: DepthHand
                       ) -> Optional[JointEstimate]:
        """A hidden wrist on the followed arm (None: the wrist is TRACKED, or the arm's end
        was not where the hand's track expected it)."""
        if work.skeleton.states[work.chain.wrist] == _TRACKED or not depth_hand.end.tracked:
            return None
        on_arm = estimate(depth_hand.end.wrist, Method.DEPTH_REFINED, 'wrist_on_arm')
        if (work.chest_front_m is not None and depth_hand.end.in_front
                and work.skeleton.positions[work.chain.wrist][2]
                > depth_hand.end.wrist[2] + _WRIST_BEHIND_END_M):
            return on_arm     # the forearm in front of the chest: a guess behind it is not
        forearm = norm(work.wrist - work.skeleton.positions[work.chain.elbow])
        return ((depth_hand.wrist_hidden and hidden_guess(work.skeleton, work.chain, forearm))
                or self._wrist_kept(work, depth_hand.points) or on_arm)

    def _wrist_kept(self, work: ArmWork, points: Optional[ArmPoints]
                    ) -> Optional[JointEstimate]:
        """The tracker's own (INFERRED) wrist where it lies on the arm, at the forearm length
        from the elbow: it is then no worse than a wrist put there (None: it is not)."""
        chain, positions = work.chain, work.skeleton.positions
        elbow = positions[chain.elbow]
        if (points is None or not work.usable[chain.wrist] or not wrist_fits_arm(
                points, elbow, norm(work.wrist - elbow), positions[chain.wrist])):
            return None
        return estimate(positions[chain.wrist], _TRACKER_FALLBACK, 'tracker_wrist_on_arm')

    def _end_segment_arm(self, work: ArmWork) -> ArmResult:
        """Step 4's outcome for one arm: the hand from its segment, or a fallback."""
        state, chain, skeleton, usable = work.state, work.chain, work.skeleton, work.usable
        positions = skeleton.positions
        segment, seg_reason = work.segment, work.reason
        if segment is not None:
            seg_reason = segment_problem(segment, work.kinematic_hand, self._config, None
                                         if work.beside_end is None else work.beside_end.cut)
        count = segment.count if segment is not None else 0
        # An off-centre tracker's hand is the cut, whether or not the segment is usable.
        replaced = (off_centre(state, self._config, positions[chain.hand], work.axis,
                               work.tracked_cut)
                    if work.hand_tracked else None)
        if segment is not None and not seg_reason:
            found = segment.position
            if replaced is not None:
                hand = replaced
            elif work.hand_tracked:
                hand = fuse(state, self._config, positions[chain.hand], found, work.axis,
                            count * state.pixel_area, work.contact)
            elif work.agreed_hand is not None:
                hand = work.agreed_hand
            else:
                hand = estimate(found, _DEPTH_CENTROID)
            if work.all_tracked and work.wrist_method == _PASSED_THROUGH:
                offset = float((found - work.wrist) @ work.axis)
                if HAND_OFFSET_RANGE_M[0] <= offset <= HAND_OFFSET_RANGE_M[1]:
                    state.hand_offsets.append(offset)
        elif replaced is not None:
            hand = replaced
        elif work.beside_end is not None or (seg_reason == 'hand_too_few_pixels' and (
                lost := work.lost_end and work.lost_end()) is not None
                and near_guess(lost.cut.position, positions[chain.hand])):
            # The search found no hand beyond the wrist, or one far from the followed arm's
            # end: that end still is a hand (followed even where the swing table is trusted).
            hand = estimate((work.beside_end or lost).cut.position, _DEPTH_CENTROID, 'arm_end')
        elif usable[chain.hand]:
            # Without a usable segment (the hand hidden or cut off) the tracker's own guess,
            # which sees the whole image, beats the kinematic hand.
            hand = estimate(positions[chain.hand], _TRACKER_FALLBACK, seg_reason)
        else:
            hand = estimate(work.kinematic_hand, _KINEMATICS, seg_reason)
        wrist_estimate = (self._arm_end_wrist(work, work.beside_end)
                          if work.beside_end is not None else None)
        if wrist_estimate is None and work.wrist_method == _KINEMATICS:
            wrist_estimate = (self._wrist_kept(work, work.arm_points)
                              or kinematic_wrist_off_arm(state, work.skeleton, chain, usable,
                                                         work.wrist, work.wrist_reason,
                                                         work.arm_points))
        wrist_estimate = wrist_estimate or estimate(work.wrist, work.wrist_method,
                                                    work.wrist_reason)
        if hand.method == _FAILED:
            hand = tracker_estimate(skeleton, chain.hand, usable, 'hand_not_finite')
        return ArmResult(chain.side, wrist_estimate, hand, state.table.size(), count)
