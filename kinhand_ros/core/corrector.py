"""The correction core: a frame in, corrected wrists and hands of every body out.

``HandCorrector`` runs each body of a frame through the paper's four steps (body region,
arm segmentation, wrist by forward kinematics, hand centroid), for both arms, and keeps
each body's state (arm-swing tables, forearm lengths, swing direction) between frames.
"""

import copy
import functools
import math
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np

from kinhand_ros.core import (arm_following, arm_segmentation, body_pixels, body_region,
                              capsules, density, hand_assignment, hand_centroid, hand_contact,
                              hand_cut, kinematics, medians, occlusion, other_arm, other_forearm,
                              paired_hand_direction, point_buffers, pulled_wrist, swing_table,
                              torso_front)
from kinhand_ros.core.arm_correction import ArmCorrector
from kinhand_ros.core.arm_state import ArmState, tracker_estimate
from kinhand_ros.core.arm_segmentation import split_arm_depth
from kinhand_ros.core.body_region import (MAX_JOINT_M, BodyRegion, body_roi, extract_body_region,
                                          usable_joints)
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Joint, Side
from kinhand_ros.core.swing_table import SwingTable
from kinhand_ros.core.types import (ArmResult, BodyResult, BodySkeleton, Frame, FrameResult,
                                    Intrinsics, Method)

STATE_VERSION = 1
# The thighs (hip to knee), as capsules: a hand hanging beside one is not the thigh.
_THIGHS = np.array([[Joint.HIP_LEFT, Joint.KNEE_LEFT], [Joint.HIP_RIGHT, Joint.KNEE_RIGHT]],
                   dtype=np.int64)
# However stamps and ids behave (a stuck clock, id churn), no more bodies than this are kept.
MAX_REMEMBERED_BODIES = 64
# Time going back by more than this is a jump; this many jumps in a row are a restart.
_TIME_JUMP_S = 1.0
_RESTART_AFTER_JUMPS = 3
_FAILED = Method.FAILED


@dataclass
class BodyState:
    """What the corrector remembers about one body."""

    arms: dict[Side, ArmState]
    last_seen_s: float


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
    hand_contact.warm_up()
    arm_following.warm_up()
    other_arm.warm_up()
    point_buffers.warm_up()
    swing_table.warm_up()
    kinematics.warm_up()
    medians.warm_up()
    pulled_wrist.warm_up()
    capsules.warm_up()
    density.warm_up()
    occlusion.warm_up()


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
        self._arm = ArmCorrector(config)
        self._pending: Optional[CorrectorConfig] = None
        self._bodies: dict[int, BodyState] = {}
        self._last_stamp_s: Optional[float] = None
        self._jumps_back = 0
        self._timings: dict[str, float] = {}
        # One body's region at a time: its arrays are reused by the next body.
        self._region_buffers = body_pixels.RegionBuffers()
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
        bodies = {str(body_id): {side.value: arm.to_dict() for side, arm in body.arms.items()}
                  for body_id, body in self._bodies.items()}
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
                body.arms[side].load_dict(saved)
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
        by_stride = {}      # the frame's decimations, shared by its bodies
        for order, skeleton in enumerate(frame.skeletons):
            if problem or order >= self._config.max_bodies:
                results.append(self._passed_on(skeleton, problem or 'too_many_bodies'))
                continue
            results.append(self._process_body(frame, skeleton, stamp_s,
                                              index_of.get(skeleton.body_id), by_stride))
        if saved is not None:
            self._bodies = saved
        total = time.perf_counter() - start
        self._timings['total'] = total
        return FrameResult(frame.stamp_ns, tuple(results), total)

    # Per body ----------------------------------------------------------------------------

    def _apply_config(self, config: CorrectorConfig) -> None:
        rebuild = (config.swing_table_bins != self._config.swing_table_bins)
        self._config = config
        self._arm.set_config(config)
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
            wrist = tracker_estimate(skeleton, chain.wrist, usable, reason)
            hand = tracker_estimate(skeleton, chain.hand, usable, reason)
            arms[side] = ArmResult(side, wrist, hand)
            methods[chain.wrist] = wrist.method
            methods[chain.hand] = hand.method
        return BodyResult(skeleton.body_id, skeleton.positions.copy(), skeleton.states.copy(),
                          methods, arms)

    def _process_body(self, frame: Frame, skeleton: BodySkeleton, stamp_s: float,
                      index_value: Optional[int],
                      by_stride: dict[int, Frame]) -> BodyResult:
        config = self._config
        body = self._bodies.pop(skeleton.body_id, None) or self._new_body(stamp_s)
        # Re-inserted, so the dict runs from the least to the most recently seen body.
        self._bodies[skeleton.body_id] = body
        while len(self._bodies) > MAX_REMEMBERED_BODIES:
            del self._bodies[next(iter(self._bodies))]
        if math.isnan(body.last_seen_s) or stamp_s > body.last_seen_s:
            body.last_seen_s = stamp_s
        started = time.perf_counter()
        usable = usable_joints(skeleton)
        frame, stride = density.body_frame(frame, skeleton, usable,
                                           config.pixel_density_px_per_m, by_stride)
        pixel_area = density.pixel_area(stride)
        for arm in body.arms.values():
            arm.pixel_area = pixel_area
        roi = body_roi(skeleton, frame.intrinsics, config.roi_margin_m, config.arm_reach_m,
                       usable)
        if roi is None:
            return self._passed_on(skeleton, 'no_usable_joint')
        region = extract_body_region(frame.depth, frame.depth_unit_m, skeleton,
                                     frame.intrinsics, roi, config.median_kernel,
                                     config.body_band_m, frame.body_index, index_value,
                                     usable, self._region_buffers)
        split_started, box = time.perf_counter(), region.box
        split = split_arm_depth(region.depth, region.mask, config.block_size_px,
                                config.pyramid_levels, config.block_tolerance_m,
                                config.histogram_bin_m, config.torso_half_width_m,
                                (box.top, box.left, box.bottom, box.right) if box else None)
        split = torso_front.with_chest_front(split, region, frame.intrinsics, skeleton, usable)
        arms_started = time.perf_counter()
        axes = kinematics.body_axes(skeleton.positions)
        thighs = capsules.joint_capsule_table(skeleton.positions, usable, _THIGHS,
                                              config.thigh_radius_m, MAX_JOINT_M)
        positions = skeleton.positions.copy()
        methods = np.zeros(JOINT_COUNT, dtype=np.uint8)      # PASSED_THROUGH
        arms = {}
        for side, chain in ARMS.items():
            arms[side] = self._arm.process(body.arms[side], chain, skeleton, usable, axes,
                                           region, split, frame.intrinsics, stamp_s, thighs)
        arms = self._assign_hands(arms, body, skeleton, region, frame.intrinsics, thighs,
                                  stamp_s)
        for side, chain in ARMS.items():
            result = arms[side]
            for joint, estimate in ((chain.wrist, result.wrist), (chain.hand, result.hand)):
                methods[joint] = estimate.method
                if estimate.method != _FAILED:
                    positions[joint] = estimate.position
        done = time.perf_counter()
        self._timings['region'] += split_started - started
        self._timings['split'] += arms_started - split_started
        self._timings['arms'] += done - arms_started
        return BodyResult(skeleton.body_id, positions, skeleton.states.copy(), methods, arms)


    def _assign_hands(self, arms: dict[Side, ArmResult], body: BodyState,
                      skeleton: BodySkeleton, region: BodyRegion, intrinsics: Intrinsics,
                      thighs: np.ndarray, stamp_s: float) -> dict[Side, ArmResult]:
        """Both arms' results after the steps that look at the two hands together."""
        cut_at = {side: functools.partial(self._arm.cut_at, skeleton, chain, region,
                                          intrinsics) for side, chain in ARMS.items()}
        arms = hand_assignment.assign(arms, skeleton, cut_at, thighs)
        arms = other_forearm.off_other_forearm(arms, skeleton.positions, skeleton.states,
                                               cut_at, thighs)
        return paired_hand_direction.paired_hands(
            arms, skeleton, cut_at, thighs, lambda side: paired_hand_direction.bent_direction(
                body.arms[side].track, skeleton.positions[ARMS[side].elbow],
                arms[side].wrist.position, stamp_s))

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
