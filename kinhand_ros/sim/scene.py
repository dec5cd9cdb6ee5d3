"""The scene generator: rendered Kinect v2 frames, tracker skeletons and ground truth.

``generate(config)`` yields one ``SimFrame`` per depth frame: the ``Frame`` the corrector
consumes (depth 16UC1 millimetres, body index map, the Kinect-like tracker's skeletons)
and the ``FrameTruth`` it is scored against.
"""

from dataclasses import dataclass
from typing import Iterator, Optional

import numpy as np

from kinhand_ros.core.joints import ARMS, Joint, Side
from kinhand_ros.core.types import BodySkeleton, Frame, Intrinsics
from kinhand_ros.sim.config import SceneConfig
from kinhand_ros.sim.person import CORE_PARTS, HAND_PART, BodyPlan, Part, pose
from kinhand_ros.sim.render import Primitive, RayGrid, Render, render
from kinhand_ros.sim.sensor import apply_sensor
from kinhand_ros.sim.tracker import BodyView, HandView, KinectTracker

NO_BODY = 255
# A body is reported once this many of its pixels are visible and its spine is in view,
# and stays reported (through a passer-by's occlusion) while KEEP_BODY_PIXELS remain.
MIN_BODY_PIXELS = 400
KEEP_BODY_PIXELS = 60
# A hand pixel is "in front of the body" when the torso or legs lie this far behind it.
IN_FRONT_MARGIN_M = 0.03
KINECT_ID_BASE = 72057594037927936
# The settings only the tracker reads, and those only the sensor effects read: variants of
# a scene that differ in nothing else share its rendering.
TRACKER_FIELDS = ('tracker_noise', 'tracker_pull', 'hand_noise_m', 'joint_noise_m',
                  'noise_time_constant_s', 'tracker_hand_model', 'tracker_inferred_model')
SENSOR_FIELDS = ('depth_noise', 'flying_pixels', 'holes', 'flying_model', 'flying_side',
                 'flying_width_px', 'flying_share')
PARTS_PER_BODY = 32


@dataclass(frozen=True)
class HandTruth:
    """Ground truth of one hand.

    Attributes:
        visible_centre: (3,) mean of the visible hand pixels' noise-free surface points
            (the paper's ground truth); the true hand centre when ``hidden``.
        visible_pixels: number of pixels where the hand is the nearest surface.
        hidden: True when no pixel of the hand is visible.
        hand: (3,) true hand joint centre.
        wrist: (3,) true wrist joint centre.
        front_overlap: share of the hand's pixels in front of its body's torso or legs.
    """

    visible_centre: np.ndarray
    visible_pixels: int
    hidden: bool
    hand: np.ndarray
    wrist: np.ndarray
    front_overlap: float


@dataclass(frozen=True)
class BodyTruth:
    """Ground truth of one body in one frame.

    Attributes:
        body_id: the tracker's id.
        slot: the body index value of the body's pixels.
        joints: (25, 3) true joint centres, optical frame.
        hands: per side, the hand's ground truth.
        reported: the tracker reports the body in this frame (enough of it is in view).
    """

    body_id: int
    slot: int
    joints: np.ndarray
    hands: dict[Side, HandTruth]
    reported: bool


@dataclass(frozen=True)
class FrameTruth:
    """Ground truth of one frame: every body in the scene, reported or not."""

    stamp_ns: int
    index: int
    warmup: bool
    bodies: dict[int, BodyTruth]


@dataclass(frozen=True)
class SimFrame:
    """A rendered frame and its ground truth.

    Attributes:
        frame: what the corrector consumes.
        truth: what it is scored against.
        labels: with ``generate(..., labels=True)``, (H, W) int16 ``part_label(slot, part)``
            of each pixel's nearest surface (noise-free), -1 for the floor and wall.
        variants: with ``generate(..., variants=...)``, the same frame as each variant's
            tracker and sensor give it (same scene, other skeletons or depth).
    """

    frame: Frame
    truth: FrameTruth
    labels: Optional[np.ndarray] = None
    variants: tuple[Frame, ...] = ()


def part_label(slot: int, part: Part) -> int:
    """Return the ``SimFrame.labels`` value of a body's part."""
    return slot * PARTS_PER_BODY + int(part)


def body_plans(cfg: SceneConfig, rng: np.random.Generator) -> list[BodyPlan]:
    """Return the people of a scene: the walkers toward the camera, then the crossing one."""
    intrinsics = cfg.intrinsics
    ids = KINECT_ID_BASE + rng.choice(np.arange(1, 5000), size=cfg.n_bodies, replace=False)
    plans = []
    for index, offset in enumerate(cfg.lateral_offsets_m):
        height = cfg.height_m if index == 0 else float(rng.uniform(1.60, 1.95))
        start_z = cfg.start_distance_m + 0.25 * index  # the others a step behind
        speed = cfg.walking_speed_mps * (1.0 if index == 0 else float(rng.uniform(0.8, 1.1)))
        phase = 0.0 if index == 0 else float(rng.uniform(0.0, 2.0 * np.pi))
        plans.append(BodyPlan(int(ids[index]), index, height, float(offset), start_z,
                              (0.0, -speed), 0.0, cfg.min_distance_m, phase))
    if cfg.crossing:
        depth = cfg.crossing_distance_m
        left_edge = -intrinsics.cx / intrinsics.fx * depth - 0.4
        start_x = left_edge - cfg.crossing_speed_mps * cfg.crossing_start_s
        plans.append(BodyPlan(int(ids[-1]), len(plans), float(rng.uniform(1.60, 1.95)),
                              start_x, depth, (cfg.crossing_speed_mps, 0.0), 90.0, depth,
                              float(rng.uniform(0.0, 2.0 * np.pi))))
    return plans


def _visible_centre(mask: np.ndarray, scene: Render, grid: RayGrid) -> np.ndarray:
    rows, cols = np.nonzero(mask)
    points = grid.intrinsics.back_project(cols, rows, scene.depth[rows, cols])
    return points.mean(axis=0)


def _hand_view(scene: Render, grid: RayGrid, hand_index: int, core_indices: list[int],
               hand_centre: np.ndarray) -> HandView:
    """Measure one hand in the rendered image."""
    window = scene.windows[hand_index]
    uv = grid.intrinsics.project(hand_centre)
    in_image = bool(np.all(np.isfinite(uv)) and 0 <= uv[0] < grid.shape[1]
                    and 0 <= uv[1] < grid.shape[0])
    if window is None:
        return HandView(hand_centre.copy(), 0, 0, 0.0, in_image)
    rows, cols = window.depth.shape
    own = np.isfinite(window.depth)
    core_depth = np.full(window.depth.shape, np.inf)
    for index in core_indices:
        other = scene.windows[index]
        if other is not None:
            core_depth = np.minimum(core_depth, other.crop(window.v0, window.u0, rows, cols))
    in_front = own & (core_depth > window.depth + IN_FRONT_MARGIN_M) & np.isfinite(core_depth)
    visible = scene.owner == hand_index
    count = int(visible.sum())
    centre = _visible_centre(visible, scene, grid) if count else hand_centre.copy()
    own_pixels = int(own.sum())
    overlap = float(in_front.sum() / own_pixels) if own_pixels else 0.0
    return HandView(centre, count, own_pixels, overlap, in_image)


def _joint_visible(joints: np.ndarray, slot: int, scene: Render, slots: np.ndarray,
                   grid: RayGrid) -> np.ndarray:
    """A joint is visible when its pixel shows its own body (not another one, not off-image)."""
    uv = np.rint(grid.intrinsics.project(joints))
    inside = (np.isfinite(uv).all(axis=1) & (uv[:, 0] >= 0) & (uv[:, 0] < grid.shape[1])
              & (uv[:, 1] >= 0) & (uv[:, 1] < grid.shape[0]))
    cols = np.where(inside, uv[:, 0], 0).astype(int)
    rows = np.where(inside, uv[:, 1], 0).astype(int)
    owner = scene.owner[rows, cols]
    own = (owner >= 0) & (slots[np.maximum(owner, 0)] == slot)
    visible = inside & own
    for arm in ARMS.values():
        # The hand logic decides the hand's state; here only leaving the image counts.
        chain = [arm.wrist, arm.hand, arm.hand_tip, arm.thumb]
        visible[chain] = inside[chain]
    return visible


def _radial(intrinsics: Intrinsics) -> np.ndarray:
    u = np.arange(intrinsics.width) - intrinsics.cx
    v = np.arange(intrinsics.height)[:, None] - intrinsics.cy
    half_diagonal = 0.5 * np.hypot(intrinsics.width, intrinsics.height)
    return np.hypot(u, v) / half_diagonal


def variant_of(variant: SceneConfig, config: SceneConfig) -> bool:
    """Return True when ``variant`` differs from ``config`` only in tracker or sensor settings."""
    fields = TRACKER_FIELDS + SENSOR_FIELDS
    return variant.replace(**{name: getattr(config, name) for name in fields}) == config


class _Variant:
    """A variant's own tracker, and its own sensor when its sensor settings differ.

    Each draws from the stream its scene would have on its own, so a variant's frames are
    byte-identical to generating it alone.
    """

    def __init__(self, variant: SceneConfig, config: SceneConfig) -> None:
        seeds = np.random.SeedSequence(variant.seed).spawn(3)
        self.config = variant
        self.tracker = KinectTracker(variant, np.random.default_rng(seeds[1]))
        own_sensor = any(getattr(variant, name) != getattr(config, name)
                         for name in SENSOR_FIELDS)
        self.sensor_rng = np.random.default_rng(seeds[2]) if own_sensor else None
        self.skeletons: list[BodySkeleton] = []


def _frame(stamp_ns: int, depth: np.ndarray, owner_slot: np.ndarray, index_ids: dict,
           skeletons: list, intrinsics: Intrinsics) -> Frame:
    """Return the corrector's frame: the depth, the reported bodies' index map, skeletons."""
    reported_slots = np.array(sorted(index_ids), dtype=np.int64)
    body_index = np.where(np.isin(owner_slot, reported_slots) & (depth > 0), owner_slot,
                          NO_BODY).astype(np.uint8)
    return Frame(stamp_ns, depth, 0.001, intrinsics, tuple(skeletons), body_index, index_ids)


def generate(config: SceneConfig, labels: bool = False,
             variants: tuple[SceneConfig, ...] = ()) -> Iterator[SimFrame]:
    """Render a scene frame by frame.

    Args:
        config: the scene; the same config always yields byte-identical frames.
        labels: also return each pixel's body part (for tests and debugging).
        variants: scenes that differ from ``config`` only in the tracker's or the sensor's
            settings (``variant_of``); each frame's ``variants`` holds their frames,
            byte-identical to generating each on its own, from one rendering.

    Yields:
        One SimFrame per depth frame.

    Raises:
        ValueError: when the config is out of range.
    """
    config.validate()
    if not all(variant_of(variant, config) for variant in variants):
        raise ValueError('a variant may differ from its scene only in '
                         + ', '.join(TRACKER_FIELDS + SENSOR_FIELDS))
    seeds = np.random.SeedSequence(config.seed).spawn(3)
    plan_rng, tracker_rng, sensor_rng = (np.random.default_rng(s) for s in seeds)
    plans = body_plans(config, plan_rng)
    intrinsics = config.intrinsics
    grid = RayGrid(intrinsics)
    radial = _radial(intrinsics)
    tracker = KinectTracker(config, tracker_rng)
    others = [_Variant(variant, config) for variant in variants]
    period_ns = 1e9 / config.fps
    tracked: set[int] = set()
    for index in range(config.n_frames):
        t = index / config.fps
        stamp_ns = config.start_stamp_ns + int(round(index * period_ns))
        poses = [pose(plan, config, t) for plan in plans]
        primitives = tuple(Primitive(plan.slot, part, shape)
                           for plan, body in zip(plans, poses)
                           for part, shape in body.parts.items())
        scene = render(primitives, grid, config.camera_height_m, config.wall_distance_m)
        slots = np.array([p.slot for p in primitives])
        parts = np.array([int(p.part) for p in primitives])
        owner_slot = np.where(scene.owner >= 0, slots[np.maximum(scene.owner, 0)], NO_BODY)
        owner_part = np.where(scene.owner >= 0, parts[np.maximum(scene.owner, 0)], -1)
        warmup = t < config.warmup_s

        skeletons, truths, index_ids = _observe_bodies(
            plans, poses, scene, slots, parts, owner_slot, grid, tracker, others, tracked, warmup)

        body_mask = owner_slot != NO_BODY
        head_tops = _hair(owner_slot, owner_part, plans, poses, intrinsics)
        depth = apply_sensor(scene.depth, radial, body_mask, head_tops, scene.floor_incidence,
                             config, sensor_rng)
        frame = _frame(stamp_ns, depth, owner_slot, index_ids, skeletons, intrinsics)
        label_map = (np.where(scene.owner >= 0, owner_slot * PARTS_PER_BODY + owner_part,
                              -1).astype(np.int16) if labels else None)
        variant_frames = tuple(_variant_frame(other, stamp_ns, depth, scene, radial, body_mask,
                                              head_tops, owner_slot, index_ids, intrinsics)
                               for other in others)
        yield SimFrame(frame, FrameTruth(stamp_ns, index, warmup, truths), label_map,
                       variant_frames)


def _variant_frame(other: '_Variant', stamp_ns: int, depth: np.ndarray, scene: Render,
                   radial: np.ndarray, body_mask: np.ndarray, head_tops: np.ndarray,
                   owner_slot: np.ndarray, index_ids: dict, intrinsics: Intrinsics) -> Frame:
    """A variant's frame: its own skeletons, and its own sensor's depth where it has one."""
    if other.sensor_rng is not None:
        depth = apply_sensor(scene.depth, radial, body_mask, head_tops, scene.floor_incidence,
                             other.config, other.sensor_rng)
    return _frame(stamp_ns, depth, owner_slot, index_ids, other.skeletons, intrinsics)


def _observe_bodies(plans: list[BodyPlan], poses: list, scene: Render, slots: np.ndarray,
                    parts: np.ndarray, owner_slot: np.ndarray, grid: RayGrid,
                    tracker: KinectTracker, others: list['_Variant'], tracked: set[int],
                    warmup: bool) -> tuple[list[BodySkeleton], dict, dict]:
    """Each body's hands as seen, the tracker's skeletons of the bodies it reports, the truth.

    Updates ``tracked`` (the bodies reported last frame) and each variant's ``skeletons``.

    Returns:
        (skeletons, truths by body id, body index value -> body id).
    """
    intrinsics = grid.intrinsics
    skeletons, truths, index_ids = [], {}, {}
    for other in others:
        other.skeletons = []
    for plan, body in zip(plans, poses):
        mine = np.nonzero(slots == plan.slot)[0]
        core = [int(i) for i in mine if Part(parts[i]) in CORE_PARTS]
        hands = {}
        for side in Side:
            hand_index = int(mine[parts[mine] == HAND_PART[side]][0])
            hands[side] = _hand_view(scene, grid, hand_index, core,
                                     body.joints[ARMS[side].hand])
        pixels = int((owner_slot == plan.slot).sum())
        spine_uv = intrinsics.project(body.joints[Joint.SPINE_MID])
        needed = KEEP_BODY_PIXELS if plan.body_id in tracked else MIN_BODY_PIXELS
        reported = bool(pixels >= needed and 0 <= spine_uv[0] < intrinsics.width
                        and 0 <= spine_uv[1] < intrinsics.height)
        if reported:
            view = BodyView(body.joints, _joint_visible(body.joints, plan.slot, scene, slots,
                                                        grid), hands)
            positions, states = tracker.observe(plan.body_id, view, warmup)
            skeletons.append(BodySkeleton(plan.body_id, positions, states))
            for other in others:
                other.skeletons.append(BodySkeleton(plan.body_id, *other.tracker.observe(
                    plan.body_id, view, warmup)))
            index_ids[plan.slot] = plan.body_id
            tracked.add(plan.body_id)
        else:
            for forgetting in (tracker, *(other.tracker for other in others)):
                forgetting.forget(plan.body_id)
            tracked.discard(plan.body_id)
        truths[plan.body_id] = BodyTruth(plan.body_id, plan.slot, body.joints, {
            side: HandTruth(view.visible_centre, view.visible_pixels,
                            view.visible_pixels == 0, body.joints[ARMS[side].hand].copy(),
                            body.joints[ARMS[side].wrist].copy(), view.front_overlap)
            for side, view in hands.items()}, reported)
    return skeletons, truths, index_ids


def _hair(owner_slot: np.ndarray, owner_part: np.ndarray, plans: list[BodyPlan],
          poses: list, intrinsics: Intrinsics) -> np.ndarray:
    """Head pixels above each body's head joint (dark hair reads poorly)."""
    rows = np.arange(owner_slot.shape[0])[:, None]
    mask = np.zeros(owner_slot.shape, bool)
    for plan, body in zip(plans, poses):
        head_v = intrinsics.project(body.joints[Joint.HEAD])[1]
        if np.isfinite(head_v):
            mask |= (owner_slot == plan.slot) & (owner_part == Part.HEAD) & (rows < head_v - 2)
    return mask
