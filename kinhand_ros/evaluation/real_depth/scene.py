"""A live-Kinect-like stream around the real person: a wall, a floor, the body index, and
INFERRED hands and wrists made the way a Kinect makes them.

Background (everything here is seeded, the same seed gives the same frames):

- The camera stands ``CAMERA_HEIGHT_M`` (1.05 m) above the floor and looks level; the
  wall is the plane z = ``WALL_M`` (4.0 m), the floor the plane y = 1.05 m (optical frame,
  y down), drawn where it is nearer than the wall. They fill every pixel that is not the
  person's (the person's own real depth is never changed).
- Kinect v1 noise on them: the depth is a quantised disparity. Measured on these files,
  the person's depths come in steps of about z^2 / 345 m, so the background's depth is
  345 / z plus Gaussian noise of ``DISPARITY_NOISE`` (0.5) steps, rounded to a whole step
  (about 1.425e-3 z^2 m of noise, the figure of Khoshelham and Elberink 2012).
- The IR projector's shadow: ``SHADOW_PX`` (2) background pixels at the image left of
  the person (the projector-camera baseline of 75 mm at 2.9 m against 4.0 m) read 0.
- The body index map is 0 on the person's (non-zero) pixels and 255 elsewhere.

The tracker (``tracker_output``): the SDK skeleton is reported as it is (TRACKED), except
after the warm-up (``WARMUP_S``, 1.5 s, everything TRACKED) a hand goes INFERRED

- while it is in front of the torso: its projection lies inside the torso's outline
  (shoulders and hips, grown by ``TORSO_GROW_PX``) and the SDK hand is ``FRONT_ENTER_M``
  (0.10 m) nearer than the torso's depth (the median person depth around SPINE_MID);
  it leaves that state once outside the outline or less than ``FRONT_LEAVE_M`` in front;
- and in short random drop-outs: each frame a drop-out starts with probability
  ``DROPOUT_RATE`` and lasts ``DROPOUT_FRAMES`` (4-15) frames.

Each INFERRED episode (a run of INFERRED frames) draws: whether the wrist goes INFERRED
with the hand (probability ``WRIST_WITH_HAND``, 0.8), and whether the reported joints
freeze where they were last tracked (probability ``FREEZE_SHARE``, 0.5) or drift toward the
same side's hip: the reported joint is the SDK's joint of that frame moved toward the SDK
hip by a share that grows from 0 toward ``DRIFT_SHARE`` (drawn in 0.3-0.8) of the way, with
the time constant ``DRIFT_TIME_CONSTANT_S`` (0.3 s), as the simulator's tracker pulls its
INFERRED hands toward the body. An INFERRED wrist does the same as its hand; a TRACKED
wrist stays the SDK's.

That is the ``pulled`` model (the default): hand and wrist pulled by one share toward one
point, so the guesses keep the hand's direction. The ``loose`` model (``INFERRED_MODELS``)
draws each INFERRED joint its own share and adds ``LOOSE_JITTER_M`` (5 mm) of Gaussian noise
per axis and frame to every INFERRED joint, frozen or drifting: a tracker whose guesses are
not so neat. The rules were made on ``pulled``; ``loose`` shows what leans on its neatness.
"""

from dataclasses import dataclass
from typing import Optional

import cv2
import numpy as np

from kinhand_ros.core.joints import ARMS, Joint, TrackingState
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.evaluation.real_depth.source import base_states
from kinhand_ros.sim.truth import SIDES

CAMERA_HEIGHT_M = 1.05
WALL_M = 4.0
DISPARITY_M = 345.0  # depth steps of z^2 / DISPARITY_M
DISPARITY_NOISE = 0.5
SHADOW_PX = 2
BACKGROUND_INDEX = 255
WARMUP_S = 1.5
TORSO_GROW_PX = 3
TORSO_WINDOW_PX = 4
FRONT_ENTER_M = 0.10
FRONT_LEAVE_M = 0.06
DROPOUT_RATE = 1.0 / 90.0
DROPOUT_FRAMES = (4, 15)
WRIST_WITH_HAND = 0.8
FREEZE_SHARE = 0.5
DRIFT_SHARE = (0.3, 0.8)
DRIFT_TIME_CONSTANT_S = 0.3
HIPS = {SIDES[0]: Joint.HIP_LEFT, SIDES[1]: Joint.HIP_RIGHT}
# Why a hand is INFERRED (stored per frame and side).
CAUSE_NONE, CAUSE_FRONT, CAUSE_DROPOUT = 0, 1, 2
MODE_NONE, MODE_FREEZE, MODE_DRIFT = 0, 1, 2
INFERRED_MODELS = ('pulled', 'loose')
LOOSE_JITTER_M = 0.005


def background(camera: Intrinsics, rng: np.random.Generator) -> np.ndarray:
    """Return a (H, W) float64 wall-and-floor depth in metres, with Kinect v1 noise."""
    v = np.arange(camera.height, dtype=np.float64)[:, None]
    ray_down = np.broadcast_to((v - camera.cy) / camera.fy, (camera.height, camera.width))
    with np.errstate(divide='ignore'):
        floor = np.where(ray_down > 0, CAMERA_HEIGHT_M / ray_down, np.inf)
    depth = np.minimum(floor, WALL_M)
    disparity = DISPARITY_M / depth + DISPARITY_NOISE * rng.standard_normal(depth.shape)
    return DISPARITY_M / np.maximum(np.rint(disparity), 1.0)


def live_frame(person_mm: np.ndarray, camera: Intrinsics,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Return the (depth uint16 mm, body index uint8) of one frame around the person."""
    person = person_mm > 0
    wall = np.rint(background(camera, rng) * 1000.0).astype(np.uint16)
    shadow = np.zeros_like(person)
    for shift in range(1, SHADOW_PX + 1):
        shadow[:, :-shift] |= person[:, shift:]
    wall[shadow & ~person] = 0
    depth = np.where(person, person_mm, wall).astype(np.uint16)
    body_index = np.where(person, 0, BACKGROUND_INDEX).astype(np.uint8)
    return depth, body_index


def torso_depth(person_mm: np.ndarray, joints: np.ndarray, camera: Intrinsics) -> float:
    """Return the median person depth (m) around SPINE_MID's projection (NaN when none)."""
    u, v = np.rint(camera.project(joints[Joint.SPINE_MID])).astype(int)
    r = TORSO_WINDOW_PX
    window = person_mm[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1]
    values = window[window > 0]
    return float(np.median(values)) * 0.001 if values.size else float('nan')


def in_front(person_mm: np.ndarray, joints: np.ndarray, camera: Intrinsics) -> np.ndarray:
    """Return (2, 2) bool, per side: [enters, stays] in front of the torso.

    A hand enters when its projection lies inside the torso outline and it is at least
    ``FRONT_ENTER_M`` nearer than the torso; it stays while inside and ``FRONT_LEAVE_M``.
    """
    outline = camera.project(joints[[Joint.SHOULDER_LEFT, Joint.SHOULDER_RIGHT,
                                     Joint.HIP_RIGHT, Joint.HIP_LEFT]]).astype(np.float32)
    torso_z = torso_depth(person_mm, joints, camera)
    out = np.zeros((2, 2), bool)
    for s, side in enumerate(SIDES):
        hand = joints[ARMS[side].hand]
        u, v = camera.project(hand)
        if not np.isfinite(torso_z) or not np.isfinite(u):
            continue
        inside = cv2.pointPolygonTest(outline.reshape(-1, 1, 2), (float(u), float(v)),
                                      True) >= -TORSO_GROW_PX
        margin = torso_z - hand[2]
        out[s] = (inside and margin >= FRONT_ENTER_M, inside and margin >= FRONT_LEAVE_M)
    return out


@dataclass(frozen=True)
class TrackerOutput:
    """The reported skeletons of a stream.

    Attributes:
        positions: (F, 25, 3) the reported joints.
        states: (F, 25) uint8.
        cause: (F, 2) why each hand is INFERRED (CAUSE_*).
        mode: (F, 2) how its reported position moves (MODE_*).
    """

    positions: np.ndarray
    states: np.ndarray
    cause: np.ndarray
    mode: np.ndarray


def inferred_causes(front: np.ndarray, warmup: int, rng: np.random.Generator) -> np.ndarray:
    """Return (F, 2) CAUSE_* per frame and side from the (F, 2, 2) ``in_front`` flags."""
    n_frames = len(front)
    cause = np.zeros((n_frames, 2), np.uint8)
    starts = rng.random((n_frames, 2))
    lengths = rng.integers(DROPOUT_FRAMES[0], DROPOUT_FRAMES[1] + 1, (n_frames, 2))
    for s in range(2):
        in_front_now, dropout_left = False, 0
        for f in range(warmup, n_frames):
            in_front_now = front[f, s, 1] if in_front_now else front[f, s, 0]
            if dropout_left == 0 and starts[f, s] < DROPOUT_RATE:
                dropout_left = int(lengths[f, s])
            if in_front_now:
                cause[f, s] = CAUSE_FRONT
            elif dropout_left:
                cause[f, s] = CAUSE_DROPOUT
            dropout_left = max(dropout_left - 1, 0)
    return cause


def _episode(positions: np.ndarray, joints: np.ndarray, frames: tuple[int, int], joint: int,
             hip: int, drift: Optional[tuple[float, float]]) -> None:
    """Report ``joint`` over ``frames`` (first, end): frozen (``drift`` None) or pulled.

    ``drift`` is (the share of the way to ``hip`` approached, the approach per frame).
    """
    first, end = frames
    if drift is None:
        positions[first:end, joint] = joints[first - 1, joint]
        return
    share, approach = drift
    pull = 0.0
    for k in range(first, end):
        pull += approach * (share - pull)
        positions[k, joint] = joints[k, joint] + pull * (joints[k, hip] - joints[k, joint])


def tracker_output(joints: np.ndarray, front: Optional[np.ndarray], fps: float, seed: int,
                   model: str = 'pulled') -> TrackerOutput:
    """Return the reported skeletons (see the module docstring) of a whole stream.

    Args:
        joints: (F, 25, 3) the SDK skeleton, paired with the depth.
        front: (F, 2, 2) the ``in_front`` flags of every frame; None to make no joint
            INFERRED (every joint as the SDK gave it).
        fps: frame rate.
        seed: seed of the drop-outs and the episodes' draws.
        model: an ``INFERRED_MODELS`` name (see the module docstring).
    """
    if model not in INFERRED_MODELS:
        raise ValueError(f'unknown INFERRED model {model!r}: one of {INFERRED_MODELS}')
    rng = np.random.default_rng(seed)
    warmup = int(round(WARMUP_S * fps))
    cause = (inferred_causes(front, warmup, rng) if front is not None
             else np.zeros((len(joints), 2), np.uint8))
    positions = joints.copy()
    states = np.tile(base_states(), (len(joints), 1))
    mode = np.zeros(cause.shape, np.uint8)
    approach = 1.0 - np.exp(-1.0 / (fps * DRIFT_TIME_CONSTANT_S))
    for s, side in enumerate(SIDES):
        arm = ARMS[side]
        f = 0
        while f < len(joints):
            if not cause[f, s] or f == 0:
                f += 1
                continue
            end = f
            while end < len(joints) and cause[end, s]:
                end += 1
            with_wrist = rng.random() < WRIST_WITH_HAND
            freeze = rng.random() < FREEZE_SHARE
            share = rng.uniform(*DRIFT_SHARE)
            mode[f:end, s] = MODE_FREEZE if freeze else MODE_DRIFT
            chain = [arm.hand, arm.wrist] if with_wrist else [arm.hand]
            states[f:end, chain] = TrackingState.INFERRED
            for joint in chain:
                share = rng.uniform(*DRIFT_SHARE) if model == 'loose' else share
                _episode(positions, joints, (f, end), joint, HIPS[side],
                         None if freeze else (share, approach))
                if model == 'loose':
                    positions[f:end, joint] += rng.normal(0.0, LOOSE_JITTER_M, (end - f, 3))
            f = end
    for tip, hand in ((Joint.HAND_TIP_LEFT, Joint.HAND_LEFT),
                      (Joint.HAND_TIP_RIGHT, Joint.HAND_RIGHT)):
        positions[:, tip] = positions[:, hand]
        positions[:, tip + 1] = positions[:, hand]
    return TrackerOutput(positions, states, cause, mode)
