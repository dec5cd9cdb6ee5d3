"""The correction core: a frame in, corrected wrists and hands of every body out.

``HandCorrector`` runs each body of a frame through the paper's four steps (body region,
arm segmentation, wrist by forward kinematics, hand centroid), for both arms, and keeps
each body's state (arm-swing tables, forearm lengths, swing direction) between frames.
"""

import copy
import functools
import math
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from kinhand_ros.core import (arm_segmentation, body_region, hand_centroid, hand_cut,
                              kinematics, swing_table)
from kinhand_ros.core.arm_following import ArmEnd, ArmGeometry, follow_arm
from kinhand_ros.core.hand_cut import HandCut, arm_points, cut_hand
from kinhand_ros.core.hand_track import HandTrack
from kinhand_ros.core.arm_segmentation import ArmSplit, split_arm_depth
from kinhand_ros.core.body_region import BodyRegion, body_roi, extract_body_region, usable_joints
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.capsules import Capsule, capsule_table
from kinhand_ros.core.hand_centroid import ArmHand, HandSegment, find_arm_hand, search_settings
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, ArmChain, Joint, Side, TrackingState
from kinhand_ros.core.medians import RecentValues
from kinhand_ros.core.swing_table import SwingHalf, SwingTable
from kinhand_ros.core.types import (ArmResult, BodyResult, BodySkeleton, Frame, FrameResult,
                                    Intrinsics, JointEstimate, Method)

STATE_VERSION = 1
# Smoothing of the upper-arm angle's rate, which says which half of the swing the arm is in.
_ALPHA_RATE_SMOOTHING = 0.5
_ALPHA_RATE_DEADBAND = np.radians(0.3)
_HAND_OFFSET_RANGE_M = (0.0, 0.25)
# Region B's seeds, between the elbow (0) and the kinematic hand (1).
_SEED_FRACTIONS = np.linspace(0.35, 1.0, 8)
# Margin of the hand's crop around the capsule and the guesses, in final kernel radii.
_KERNEL_REACH = 3.5
_TRACKER_OFFSETS = 60
_TABLE_ERRORS = 60
# The swing table's wrist is used only while its error on TRACKED frames is below this.
_TABLE_TRUST_M = 0.06
# A swing-table bin is tested only against TRACKED frames at least this long after it learnt.
_TABLE_TEST_AGE_S = 0.3
# The paper's hand on real hands: the box beyond the wrist and the hand's depth band.
_CUT_LENGTH_M = 0.20
_CUT_RADIUS_M = 0.10
_CUT_DEPTH_BAND_M = 0.06
# A hand direction shorter than this (wrist and hand joints on top of each other) is unknown.
_MIN_HAND_DIRECTION_M = 0.015
# Along the forearm, the depth must disagree this many times the agreement tolerance.
_ALONG_FACTOR = 2.0
# A segment smaller than this share of the learned hand size shows only part of the hand.
_PARTIAL_HAND = 0.5
# A learned tracker offset larger than this (any axis, metres) is not believed.
_TRACKER_OFFSET_LIMIT_M = 0.03
# Joints farther than this from the camera (any axis) are tracking garbage, not a thigh.
_PLAUSIBLE_RANGE_M = 50.0
# However stamps and ids behave (a stuck clock, id churn), no more bodies than this are kept.
MAX_REMEMBERED_BODIES = 64
# Time going back by more than this is a jump; this many jumps in a row are a restart.
_TIME_JUMP_S = 1.0
_RESTART_AFTER_JUMPS = 3
# Enum members as plain constants: looking a member up on its class costs more than the
# arithmetic around it in the per-arm code.
_TRACKED = int(TrackingState.TRACKED)
_FAILED = Method.FAILED
_PASSED_THROUGH = Method.PASSED_THROUGH
_KINEMATICS = Method.KINEMATICS
_DEPTH_CENTROID = Method.DEPTH_CENTROID
_DEPTH_REFINED = Method.DEPTH_REFINED
_TRACKER_FALLBACK = Method.TRACKER_FALLBACK


@dataclass
class ArmState:
    """What the corrector remembers about one arm of one body."""

    table: SwingTable
    forearm: kinematics.ForearmLengthEstimator
    hand_offsets: RecentValues = field(default_factory=lambda: RecentValues(120))
    # Depth centroid minus TRACKED tracker hand: the tracker's hand joint lies inside the
    # hand, behind its visible surface, so the two differ by a steady offset.
    tracker_offsets: RecentValues = field(
        default_factory=lambda: RecentValues(_TRACKER_OFFSETS, 3))
    # Hand pixel count times depth squared (a size that does not change with distance) of
    # segments that agreed with a TRACKED hand: how much hand a full segment holds.
    hand_sizes: RecentValues = field(default_factory=lambda: RecentValues(_TRACKER_OFFSETS))
    previous_alpha: Optional[float] = None
    alpha_rate: float = 0.0
    half: SwingHalf = SwingHalf.FORWARD
    track: HandTrack = field(default_factory=HandTrack)
    # How far the swing table's wrist was from the TRACKED wrist, on TRACKED frames.
    table_errors: RecentValues = field(default_factory=lambda: RecentValues(_TABLE_ERRORS))


@dataclass
class BodyState:
    """What the corrector remembers about one body."""

    arms: dict[Side, ArmState]
    last_seen_s: float


def _estimate(position: Optional[np.ndarray], method: Method, reason: str = '') -> JointEstimate:
    if position is not None and method != _FAILED:
        position = np.array(position, dtype=np.float64)
        if np.isfinite(position).all():
            return JointEstimate(position, method, reason)
    return JointEstimate(np.full(3, np.nan), _FAILED, reason or 'not_finite')


@functools.cache
def warm_up() -> None:
    """Compile the core's kernels (or load them from numba's on-disk cache), once a process.

    A ``HandCorrector`` calls it when it is created, so no frame pays for it: about ten
    seconds the first time after installing, well under a second later.
    """
    body_region.warm_up()
    arm_segmentation.warm_up()
    hand_centroid.warm_up()
    hand_cut.warm_up()
    swing_table.warm_up()
    kinematics.warm_up()


class HandCorrector:
    """The stateful hand and wrist corrector (numpy, OpenCV and numba only)."""

    def __init__(self, config: CorrectorConfig = CorrectorConfig()) -> None:
        """Create a corrector.

        Args:
            config: the settings; raises ValueError when they are out of range.
        """
        reason = config.validate()
        if reason:
            raise ValueError(reason)
        self._config = config
        self._search = self._search_settings(config)
        self._pending: Optional[CorrectorConfig] = None
        self._bodies: dict[int, BodyState] = {}
        self._last_stamp_s: Optional[float] = None
        self._jumps_back = 0
        self._timings: dict[str, float] = {}
        warm_up()

    # The public API ----------------------------------------------------------------------

    @property
    def config(self) -> CorrectorConfig:
        """The settings in use (a pending ``set_config`` applies on the next frame)."""
        return self._config

    def set_config(self, config: CorrectorConfig) -> None:
        """Use ``config`` from the next frame on; raises ValueError when it is invalid."""
        reason = config.validate()
        if reason:
            raise ValueError(reason)
        self._pending = config

    def reset(self) -> None:
        """Forget every body (swing tables, forearm lengths)."""
        self._bodies.clear()
        self._last_stamp_s = None
        self._jumps_back = 0

    def table_sizes(self) -> dict[tuple[int, Side], int]:
        """The number of swing-table entries per (body_id, side)."""
        return {(body_id, side): arm.table.size()
                for body_id, body in self._bodies.items() for side, arm in body.arms.items()}

    def timings(self) -> dict[str, float]:
        """Seconds spent per step in the last frame ('region', 'split', 'arms', 'total')."""
        return dict(self._timings)

    def save_state(self) -> dict:
        """The learned state (swing tables, forearm lengths, hand offsets) as a plain dict."""
        bodies = {}
        for body_id, body in self._bodies.items():
            bodies[str(body_id)] = {
                side.value: {'table': arm.table.to_dict(), 'forearm': arm.forearm.to_dict(),
                             'hand_offsets': [float(v) for v in arm.hand_offsets],
                             'tracker_offsets': [[float(v) for v in offset]
                                                 for offset in arm.tracker_offsets]}
                for side, arm in body.arms.items()}
        return {'version': STATE_VERSION, 'bodies': bodies}

    def load_state(self, state: dict) -> None:
        """Restore a state saved by ``save_state``; malformed parts are skipped.

        Restored bodies count as just seen, so they are kept until they time out.
        """
        self._bodies.clear()
        if not isinstance(state, dict) or state.get('version') != STATE_VERSION:
            return
        for key, sides in (state.get('bodies') or {}).items():
            try:
                body_id = int(key)
            except (TypeError, ValueError):
                continue
            body = self._new_body(np.nan)
            for side in Side:
                saved = sides.get(side.value) if isinstance(sides, dict) else None
                if not isinstance(saved, dict):
                    continue
                arm = body.arms[side]
                arm.table.load_dict(saved.get('table') or {})
                arm.forearm.load_dict(saved.get('forearm') or {})
                for value in saved.get('hand_offsets') or []:
                    value = float(value)
                    if _HAND_OFFSET_RANGE_M[0] <= value <= _HAND_OFFSET_RANGE_M[1]:
                        arm.hand_offsets.append(value)
                for offset in saved.get('tracker_offsets') or []:
                    offset = np.asarray(offset, dtype=np.float64).reshape(-1)
                    if (offset.size == 3 and np.all(np.isfinite(offset))
                            and np.all(np.abs(offset) <= _TRACKER_OFFSET_LIMIT_M)):
                        arm.tracker_offsets.append(offset)
            self._bodies[body_id] = body

    def process(self, frame: Frame) -> FrameResult:
        """Correct the wrists and hands of every body of ``frame``.

        Args:
            frame: the depth image, intrinsics, optional body index and skeletons.

        Returns:
            One ``BodyResult`` per skeleton, in the order given. Every non-FAILED estimate
            is finite; a side is FAILED only when neither the elbow nor the tracker's
            joint can be used.
        """
        start = time.perf_counter()
        if self._pending is not None:
            self._apply_config(self._pending)
            self._pending = None
        self._timings = {'region': 0.0, 'split': 0.0, 'arms': 0.0}
        stamp_s = frame.stamp_ns * 1e-9
        stale = self._is_stale(stamp_s)
        # A lone stale frame (a late driver buffer, a bag cut) is corrected but learns
        # nothing: the state is put back as it was.
        saved = copy.deepcopy(self._bodies) if stale else None
        if not stale:
            self._forget(stamp_s)
        problem = _frame_problem(frame)
        index_of = {}
        if frame.body_index_ids:
            index_of = {body_id: index for index, body_id in frame.body_index_ids.items()}
        results = []
        for order, skeleton in enumerate(frame.skeletons):
            if problem or order >= self._config.max_bodies:
                results.append(self._passed_on(skeleton, problem or 'too_many_bodies'))
                continue
            results.append(self._process_body(frame, skeleton, stamp_s,
                                              index_of.get(skeleton.body_id)))
        if saved is not None:
            self._bodies = saved
        total = time.perf_counter() - start
        self._timings['total'] = total
        return FrameResult(frame.stamp_ns, tuple(results), total)

    # Per body ----------------------------------------------------------------------------

    @staticmethod
    def _search_settings(config: CorrectorConfig) -> np.ndarray:
        return search_settings(config.hand_length_m, config.hand_radius_m, config.hand_kernel_m,
                               config.wrist_cut_m, config.hand_refine_radius_m,
                               config.hand_depth_m, True,
                               float(config.hand_kernel_m * _KERNEL_REACH), _SEED_FRACTIONS)

    def _apply_config(self, config: CorrectorConfig) -> None:
        rebuild = (config.swing_table_bins != self._config.swing_table_bins)
        self._config = config
        self._search = self._search_settings(config)
        for body in self._bodies.values():
            for arm in body.arms.values():
                if rebuild:
                    arm.table = self._new_table()
                else:
                    arm.table.max_age_s = config.swing_table_max_age_s
                    arm.table.max_gap = np.radians(config.swing_max_gap_deg)
                    arm.table.max_extrapolation = np.radians(config.swing_max_extrapolation_deg)
                arm.forearm.min_samples = config.forearm_min_samples

    def _new_table(self) -> SwingTable:
        config = self._config
        return SwingTable(config.swing_table_bins, config.swing_table_max_age_s,
                          config.swing_max_gap_deg, config.swing_max_extrapolation_deg)

    def _new_body(self, stamp_s: float) -> BodyState:
        return BodyState({side: ArmState(self._new_table(), kinematics.ForearmLengthEstimator(
            self._config.forearm_min_samples)) for side in Side}, stamp_s)

    def _is_stale(self, stamp_s: float) -> bool:
        """True for a frame from well before the last one, unless time went back for good.

        Several such frames in a row are a real clock jump or a restarted bag: the old state
        belongs to another recording and is dropped.
        """
        if self._last_stamp_s is None or stamp_s >= self._last_stamp_s - _TIME_JUMP_S:
            self._jumps_back = 0
            return False
        self._jumps_back += 1
        if self._jumps_back < _RESTART_AFTER_JUMPS:
            return True
        self._bodies.clear()
        self._last_stamp_s = None
        self._jumps_back = 0
        return False

    def _forget(self, stamp_s: float) -> None:
        if self._last_stamp_s is None or stamp_s > self._last_stamp_s:
            self._last_stamp_s = stamp_s
        timeout = self._config.body_timeout_s
        for body_id in [b for b, body in self._bodies.items()
                        if stamp_s - body.last_seen_s > timeout]:
            del self._bodies[body_id]

    def _passed_on(self, skeleton: BodySkeleton, reason: str) -> BodyResult:
        arms = {}
        methods = np.full(JOINT_COUNT, Method.PASSED_THROUGH, dtype=np.uint8)
        usable = usable_joints(skeleton)
        for side, chain in ARMS.items():
            wrist = _tracker(skeleton, chain.wrist, usable, reason)
            hand = _tracker(skeleton, chain.hand, usable, reason)
            arms[side] = ArmResult(side, wrist, hand)
            methods[chain.wrist] = wrist.method
            methods[chain.hand] = hand.method
        return BodyResult(skeleton.body_id, skeleton.positions.copy(), skeleton.states.copy(),
                          methods, arms)

    def _process_body(self, frame: Frame, skeleton: BodySkeleton, stamp_s: float,
                      index_value: Optional[int]) -> BodyResult:
        config = self._config
        body = self._bodies.pop(skeleton.body_id, None) or self._new_body(stamp_s)
        # Re-inserted, so the dict runs from the least to the most recently seen body.
        self._bodies[skeleton.body_id] = body
        while len(self._bodies) > MAX_REMEMBERED_BODIES:
            del self._bodies[next(iter(self._bodies))]
        if np.isnan(body.last_seen_s) or stamp_s > body.last_seen_s:
            body.last_seen_s = stamp_s
        started = time.perf_counter()
        usable = usable_joints(skeleton)
        roi = body_roi(skeleton, frame.intrinsics, config.roi_margin_m, config.arm_reach_m,
                       usable)
        if roi is None:
            return self._passed_on(skeleton, 'no_usable_joint')
        region = extract_body_region(frame.depth, frame.depth_unit_m, skeleton,
                                     frame.intrinsics, roi, config.median_kernel,
                                     config.body_band_m, frame.body_index, index_value,
                                     usable)
        split_started = time.perf_counter()
        box = region.box
        split = split_arm_depth(region.depth, region.mask, config.block_size_px,
                                config.pyramid_levels, config.block_tolerance_m,
                                config.histogram_bin_m, config.torso_half_width_m,
                                (box.top, box.left, box.bottom, box.right) if box else None)
        arms_started = time.perf_counter()
        axes = kinematics.body_axes(skeleton.positions)
        thighs = capsule_table(_thigh_capsules(skeleton, usable, config.thigh_radius_m))
        positions = skeleton.positions.copy()
        methods = np.zeros(JOINT_COUNT, dtype=np.uint8)      # PASSED_THROUGH
        arms = {}
        for side, chain in ARMS.items():
            result = self._process_arm(body.arms[side], chain, skeleton, usable, axes, region,
                                       split, frame.intrinsics, stamp_s, thighs)
            arms[side] = result
            for joint, estimate in ((chain.wrist, result.wrist), (chain.hand, result.hand)):
                methods[joint] = estimate.method
                if estimate.method != _FAILED:
                    positions[joint] = estimate.position
        done = time.perf_counter()
        self._timings['region'] += split_started - started
        self._timings['split'] += arms_started - split_started
        self._timings['arms'] += done - arms_started
        return BodyResult(skeleton.body_id, positions, skeleton.states.copy(), methods, arms)

    def _process_arm(self, state: ArmState, chain: ArmChain, skeleton: BodySkeleton,
                     usable: np.ndarray, axes: np.ndarray, region: BodyRegion, split: ArmSplit,
                     intrinsics: Intrinsics, stamp_s: float, exclude: np.ndarray) -> ArmResult:
        """Steps 3 and 4 of one arm."""
        work = self._begin_arm(state, chain, skeleton, usable, axes, region, split, intrinsics,
                               stamp_s, exclude)
        if work.result is not None:
            return work.result
        return self._end_arm(work)

    def _begin_arm(self, state: ArmState, chain: ArmChain, skeleton: BodySkeleton,
                   usable: np.ndarray, axes: np.ndarray, region: BodyRegion, split: ArmSplit,
                   intrinsics: Intrinsics, stamp_s: float, exclude: np.ndarray) -> '_ArmWork':
        """Step 3 (the swing table, the wrist) and the arm's hand search (steps 2 and 4)."""
        config = self._config
        positions, states = skeleton.positions, skeleton.states
        shoulder, elbow = positions[chain.shoulder], positions[chain.elbow]
        upper_frame = None
        if usable[chain.shoulder] and usable[chain.elbow]:
            upper_frame = kinematics.upper_arm_frame(shoulder, elbow, axes)
        if upper_frame is None:
            reason = 'no_elbow' if not usable[chain.elbow] else 'no_shoulder'
            return _ArmWork(state, chain, skeleton, usable, result=ArmResult(
                chain.side, _tracker(skeleton, chain.wrist, usable, reason),
                _tracker(skeleton, chain.hand, usable, reason)))
        alpha = kinematics.upper_arm_angle(shoulder, elbow, axes)
        self._update_half(state, alpha)
        tracked_wrist = positions[chain.wrist]
        all_tracked = bool(usable[chain.wrist] and states[chain.shoulder] == _TRACKED
                           and states[chain.elbow] == _TRACKED
                           and states[chain.wrist] == _TRACKED)
        if all_tracked and state.forearm.add(elbow, tracked_wrist):
            local = kinematics.forearm_local(upper_frame, elbow, tracked_wrist)
            if local is not None:
                self._check_table(state, alpha, elbow, upper_frame, tracked_wrist, stamp_s)
                beta = kinematics.paper_forearm_angle(shoulder, elbow, tracked_wrist)
                state.table.update(alpha, state.half, beta, local, stamp_s)
        forearm_length = state.forearm.length() or config.default_forearm_m

        wrist, wrist_method, wrist_reason = self._wrist(
            state, chain, skeleton, usable, upper_frame, alpha, forearm_length, stamp_s)
        axis = kinematics.unit(wrist - elbow)
        if axis is None:
            axis = upper_frame[0]
        hand_offset = (state.hand_offsets.median()
                       if len(state.hand_offsets) >= config.forearm_min_samples
                       else config.hand_offset_m)
        kinematic_hand = wrist + hand_offset * axis
        depth_hand = self._depth_hand(state, chain, skeleton, usable, region, split, intrinsics,
                                      stamp_s, exclude, forearm_length)
        if depth_hand is not None:
            return _ArmWork(state, chain, skeleton, usable, wrist, wrist_method, wrist_reason,
                            depth_hand.end.direction, kinematic_hand, False, all_tracked,
                            stamp_s=stamp_s, depth_hand=depth_hand)

        # Where to look for the hand beside the body: the tracker's hand when it is TRACKED
        # and plausible, else the kinematic hand.
        expected = kinematic_hand
        tracked_hand = positions[chain.hand]
        hand_tracked = bool(states[chain.hand] == _TRACKED and usable[chain.hand])
        if hand_tracked and _norm(tracked_hand - kinematic_hand) <= config.max_correction_m:
            expected = tracked_hand
        # A TRACKED hand is only moved onto the depth evidence around it; otherwise every
        # guess is tried.
        starts = [expected]
        if expected is kinematic_hand and usable[chain.hand]:
            starts.append(tracked_hand)
        arm = ArmHand(elbow, wrist, axis, kinematic_hand, np.array(starts, dtype=np.float64),
                      exclude, self._search)
        segment = find_arm_hand(arm, region.mask, region.depth, region.raw_depth,
                                (region.roi.top, region.roi.left), intrinsics,
                                split.threshold_m)
        reason = '' if segment is not None else 'hand_outside_image'
        return _ArmWork(state, chain, skeleton, usable, wrist, wrist_method, wrist_reason,
                        axis, kinematic_hand, hand_tracked, all_tracked, reason, segment,
                        stamp_s=stamp_s)

    def _check_table(self, state: ArmState, alpha: float, elbow: np.ndarray,
                     upper_frame: np.ndarray, tracked_wrist: np.ndarray,
                     stamp_s: float) -> None:
        """Score the swing table's wrist against a TRACKED wrist before learning from it."""
        # Only a prediction from an earlier swing tests the table: the bin learned from the
        # last few frames repeats them.
        if stamp_s - state.table.updated_s(alpha, state.half) < _TABLE_TEST_AGE_S:
            return
        entry = state.table.lookup(alpha, state.half, stamp_s)
        if entry is None:
            return
        length = state.forearm.length() or self._config.default_forearm_m
        predicted = kinematics.wrist_from_local(elbow, upper_frame, entry.local, length)
        if predicted is not None:
            state.table_errors.append(_norm(predicted - tracked_wrist))

    def _table_trusted(self, state: ArmState) -> bool:
        """Whether the swing table's wrist beat the threshold on recent TRACKED frames."""
        return (len(state.table_errors) >= self._config.forearm_min_samples
                and state.table_errors.median() <= _TABLE_TRUST_M)

    def _depth_hand(self, state: ArmState, chain: ArmChain, skeleton: BodySkeleton,
                    usable: np.ndarray, region: BodyRegion, split: ArmSplit,
                    intrinsics: Intrinsics, stamp_s: float, exclude: np.ndarray,
                    forearm_length: float) -> Optional['_DepthHand']:
        """A hand the tracker lost, found at the end of the arm (None: no clear evidence).

        Where the hand is not TRACKED but the elbow is, and the swing table has not shown
        that it predicts this arm's wrist (its error on earlier TRACKED frames), the arm is
        followed from the elbow to its end through the depth, the wrist put on it at the
        forearm length, and the hand cut beyond that wrist along the hand's own direction.
        """
        config = self._config
        positions, states = skeleton.positions, skeleton.states
        elbow = positions[chain.elbow]
        settings = (_CUT_LENGTH_M, _CUT_RADIUS_M, _CUT_DEPTH_BAND_M, config.wrist_cut_m,
                    exclude, config.min_hand_pixels)
        hand_tracked = bool(states[chain.hand] == _TRACKED and usable[chain.hand])
        if (hand_tracked or states[chain.elbow] != _TRACKED or not usable[chain.shoulder]
                or self._table_trusted(state)):
            return None
        other = ARMS[Side.RIGHT if chain.side == Side.LEFT else Side.LEFT]
        other_upper = None
        if usable[other.shoulder] and usable[other.elbow]:
            other_upper = positions[[other.shoulder, other.elbow]]
        front = split.threshold_m if split.threshold_m is not None else np.nan
        geometry = ArmGeometry(positions[chain.shoulder], elbow, forearm_length, front,
                               other_upper)
        points = arm_points(region.raw_depth, region.mask, (region.roi.top, region.roi.left),
                            intrinsics, elbow, forearm_length + _CUT_LENGTH_M + 0.05)
        end = follow_arm(points, geometry, state.track.predict(stamp_s),
                         state.track.gate(stamp_s), config.min_hand_pixels)
        if end is None:
            return None
        cut = cut_hand(points, end.wrist, end.direction, end.hand, *settings)
        return None if cut is None else _DepthHand(cut, end)

    def _end_arm(self, work: '_ArmWork') -> ArmResult:
        """Step 4's outcome for one arm, and the hand's track."""
        result = (self._end_depth_arm(work) if work.depth_hand is not None
                  else self._end_segment_arm(work))
        if result.hand.method in (_PASSED_THROUGH, _DEPTH_CENTROID, _DEPTH_REFINED):
            work.state.track.update(result.hand.position, work.stamp_s)
        return result

    def _end_depth_arm(self, work: '_ArmWork') -> ArmResult:
        """The hand (and a hidden wrist) at the end of the followed arm."""
        state, chain, skeleton = work.state, work.chain, work.skeleton
        cut, end = work.depth_hand.cut, work.depth_hand.end
        wrist = _estimate(work.wrist, work.wrist_method, work.wrist_reason)
        hand = _estimate(cut.position, _DEPTH_CENTROID,
                         'arm_end_in_front' if end.in_front else 'arm_end')
        if skeleton.states[chain.wrist] != _TRACKED:
            wrist = _estimate(end.wrist, _DEPTH_REFINED, 'wrist_on_arm')
        return ArmResult(chain.side, wrist, hand, state.table.size(), cut.count)

    def _end_segment_arm(self, work: '_ArmWork') -> ArmResult:
        """Step 4's outcome for one arm: the hand from its segment, or a fallback."""
        state, chain, skeleton, usable = work.state, work.chain, work.skeleton, work.usable
        positions = skeleton.positions
        segment, seg_reason = work.segment, work.reason
        if segment is not None:
            seg_reason = self._segment_problem(segment, work.kinematic_hand)
        count = segment.count if segment is not None else 0
        if segment is not None and not seg_reason:
            found = segment.position
            if work.hand_tracked:
                hand = self._fuse(state, positions[chain.hand], found, work.axis, count)
            else:
                hand = _estimate(found, _DEPTH_CENTROID)
            if work.all_tracked and work.wrist_method == _PASSED_THROUGH:
                offset = float((found - work.wrist) @ work.axis)
                if _HAND_OFFSET_RANGE_M[0] <= offset <= _HAND_OFFSET_RANGE_M[1]:
                    state.hand_offsets.append(offset)
        elif usable[chain.hand]:
            # Without a usable segment (the hand hidden or cut off) the tracker's own guess,
            # which sees the whole image, beats the kinematic hand.
            hand = _estimate(positions[chain.hand], _TRACKER_FALLBACK, seg_reason)
        else:
            hand = _estimate(work.kinematic_hand, _KINEMATICS, seg_reason)
        wrist_estimate = _estimate(work.wrist, work.wrist_method, work.wrist_reason)
        if hand.method == _FAILED:
            hand = _tracker(skeleton, chain.hand, usable, 'hand_not_finite')
        return ArmResult(chain.side, wrist_estimate, hand, state.table.size(), count)

    def _fuse(self, state: ArmState, tracked_hand: np.ndarray, found: np.ndarray,
              axis: np.ndarray, count: int) -> JointEstimate:
        """A TRACKED hand and the depth centroid: the tracker unless the depth disagrees.

        The difference is compared after removing its learned steady part (the tracker's
        joint sits inside the hand, the centroid on its visible surface), so a good tracker
        is passed through and only a noisy or drifting one is replaced.
        """
        difference = found - tracked_hand
        steady = np.zeros(3)
        if len(state.tracker_offsets) >= self._config.forearm_min_samples:
            steady = state.tracker_offsets.medians()
        residual = difference - steady
        # A partly hidden hand moves the centroid along the hand, tracker noise moves it any
        # way: along the forearm, the depth must disagree more before it is believed.
        along = float(residual @ axis)
        across = residual - along * axis
        tolerance = self._config.agree_tolerance_m
        agrees = bool(abs(along) <= _ALONG_FACTOR * tolerance
                      and (np.abs(across) <= tolerance).all())
        if (np.abs(difference) <= _TRACKER_OFFSET_LIMIT_M).all():
            state.tracker_offsets.append(difference)
        size = count * float(found[2]) ** 2
        learned = len(state.hand_sizes) >= self._config.forearm_min_samples
        partial = learned and size < _PARTIAL_HAND * state.hand_sizes.median()
        if agrees:
            state.hand_sizes.append(size)
        # A segment showing only part of the hand has its centroid off along the hand.
        agrees = agrees or partial
        if agrees and len(state.tracker_offsets) >= self._config.forearm_min_samples:
            # Moved by the steady offset onto the visible surface the centroid measures.
            return _estimate(tracked_hand + steady, _DEPTH_REFINED, 'tracker_offset')
        if agrees:
            return _estimate(tracked_hand, _PASSED_THROUGH, 'agrees_with_depth')
        if _norm(difference - steady) > self._config.tracker_trust_m:
            # Far beyond the tracker's noise: the segment, not the TRACKED hand, is wrong.
            return _estimate(tracked_hand, _PASSED_THROUGH, 'depth_implausible')
        return _estimate(found, _DEPTH_CENTROID, 'tracker_disagrees')

    def _update_half(self, state: ArmState, alpha: float) -> None:
        if state.previous_alpha is not None:
            rate = alpha - state.previous_alpha
            state.alpha_rate += _ALPHA_RATE_SMOOTHING * (rate - state.alpha_rate)
            if state.alpha_rate > _ALPHA_RATE_DEADBAND:
                state.half = SwingHalf.FORWARD
            elif state.alpha_rate < -_ALPHA_RATE_DEADBAND:
                state.half = SwingHalf.BACKWARD
        state.previous_alpha = alpha

    def _wrist(self, state: ArmState, chain: ArmChain, skeleton: BodySkeleton,
               usable: np.ndarray, upper_frame: np.ndarray, alpha: float,
               forearm_length: float, stamp_s: float) -> tuple[np.ndarray, Method, str]:
        """The wrist: the TRACKED one when it is consistent, else forward kinematics."""
        positions, states = skeleton.positions, skeleton.states
        elbow, tracked = positions[chain.elbow], positions[chain.wrist]
        if usable[chain.wrist] and states[chain.wrist] == _TRACKED:
            length = _norm(tracked - elbow)
            if abs(length - forearm_length) <= self._config.wrist_tolerance_m:
                return tracked.copy(), _PASSED_THROUGH, ''
        entry = state.table.lookup(alpha, state.half, stamp_s)
        if entry is not None and not self._table_trusted(state) and usable[chain.wrist]:
            return tracked.copy(), _TRACKER_FALLBACK, 'swing_table_unproven'
        if entry is not None:
            wrist = kinematics.wrist_from_local(elbow, upper_frame, entry.local, forearm_length)
            if wrist is not None:
                reason = '' if entry.half == state.half else 'other_swing_half'
                return wrist, _KINEMATICS, reason
        direction = kinematics.unit(tracked - elbow) if usable[chain.wrist] else None
        if direction is not None:
            return elbow + forearm_length * direction, _KINEMATICS, 'no_swing_entry'
        return (elbow + forearm_length * upper_frame[0], _KINEMATICS,
                'no_swing_entry_straight_arm')

    def _segment_problem(self, segment: HandSegment, kinematic_hand: np.ndarray) -> str:
        """Why the hand segment cannot be used, or ''."""
        config = self._config
        if segment.count < config.min_hand_pixels:
            return 'hand_too_few_pixels'
        if not np.isfinite(segment.position).all():
            return 'hand_no_depth'
        if _norm(segment.position - kinematic_hand) > config.max_correction_m:
            return 'hand_correction_too_large'
        return ''


@dataclass
class _ArmWork:
    """One arm after step 3 and its hand search: what ``_end_arm`` needs.

    ``result`` is set instead when the arm was settled without a hand search.
    """

    state: ArmState
    chain: ArmChain
    skeleton: BodySkeleton
    usable: np.ndarray
    wrist: Optional[np.ndarray] = None
    wrist_method: Method = _FAILED
    wrist_reason: str = ''
    axis: Optional[np.ndarray] = None
    kinematic_hand: Optional[np.ndarray] = None
    hand_tracked: bool = False
    all_tracked: bool = False
    reason: str = ''
    segment: Optional[HandSegment] = None
    result: Optional[ArmResult] = None
    stamp_s: float = 0.0
    depth_hand: Optional['_DepthHand'] = None


@dataclass(frozen=True)
class _DepthHand:
    """The hand cut beyond the wrist of the followed arm, and the arm's end."""

    cut: HandCut
    end: ArmEnd


def _tracker(skeleton: BodySkeleton, joint: int, usable: np.ndarray,
             reason: str) -> JointEstimate:
    if usable[joint]:
        return _estimate(skeleton.positions[joint], Method.TRACKER_FALLBACK, reason)
    return JointEstimate(np.full(3, np.nan), Method.FAILED, reason or 'joint_not_usable')


def _thigh_capsules(skeleton: BodySkeleton, usable: np.ndarray,
                    radius_m: float) -> tuple[Capsule, ...]:
    """The thighs (hip to knee) as capsules: a hand hanging beside one is not the thigh."""
    capsules = []
    for hip, knee in ((Joint.HIP_LEFT, Joint.KNEE_LEFT), (Joint.HIP_RIGHT, Joint.KNEE_RIGHT)):
        if (radius_m > 0 and usable[hip] and usable[knee]
                and (np.abs(skeleton.positions[[hip, knee]]) < _PLAUSIBLE_RANGE_M).all()):
            capsules.append(Capsule(skeleton.positions[hip], skeleton.positions[knee],
                                    radius_m))
    return tuple(capsules)


def _frame_problem(frame: Frame) -> str:
    """Why a frame cannot be processed at all, or ''."""
    intrinsics = frame.intrinsics
    depth = frame.depth
    if not isinstance(depth, np.ndarray) or depth.ndim != 2:
        return 'depth_not_2d'
    if not intrinsics.is_valid():
        return 'bad_intrinsics'
    if depth.shape != (intrinsics.height, intrinsics.width):
        return 'depth_size_mismatch'
    unit_m = frame.depth_unit_m
    if not (np.isfinite(unit_m) and unit_m > 0):
        return 'bad_depth_unit'
    if frame.body_index is not None and frame.body_index.shape != depth.shape:
        return 'body_index_size_mismatch'
    return ''


def _norm(vector: np.ndarray) -> float:
    """``np.linalg.norm`` of a 3-vector (the same arithmetic, without its overhead)."""
    return math.sqrt(float(vector.dot(vector)))
