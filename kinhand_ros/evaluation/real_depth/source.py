"""UTD-MHAD subjects read into the contract's optical frame and joint order.

The files (``utd_mhad_s{S}.npz``, see the data's README.md) hold per action ``A`` (1-21,
trial 1) ``depth_aA_sS_t1`` (N, 240, 320) uint16 millimetres, background removed, and
``skel_aA_sS_t1`` (N, 20, 3) the Kinect v1 SDK skeleton in metres. Both are mirrored as the
SDK delivers them. Here:

- the depth is flipped left to right (``depth[:, ::-1]``) and the skeleton taken as
  (-x, -y, z): the optical frame (x right, y down), fx = fy = 285.63 px, cx = 159, cy = 120.
  The person's left stays their left (only the image sides swap);
- the 20 Kinect v1 joints go onto the 25 Kinect v2 joints: SPINE_BASE = hip centre,
  SPINE_MID = spine, SPINE_SHOULDER = shoulder centre, NECK = a third of the way from the
  shoulder centre to the head (derived), HEAD, arms and legs at the same indices (the two
  layouts agree on 4-19). HAND_TIP and THUMB do not exist in v1: they are NOT_TRACKED, at
  the hand joint's position (never used by the core);
- the skeleton's lag is measured per sequence (``measure_lag``): for each candidate lag L
  (0-3), the elbows, wrists and hands of skeleton frame f - L are put beside depth frame
  f, and each joint's 3D distance to the nearest back-projected person pixel (searched
  within ``LAG_WINDOW_PX`` of its projection, capped at ``LAG_CAP_M``) is averaged over the
  frames every candidate can pair; the lag with the smallest mean wins (the README: f - 2
  in most sequences, f - 1 in the rest). Depth frame f is then paired with skeleton frame
  f - L and the first L depth frames (which have no skeleton) are dropped.
"""

import pathlib
from dataclasses import dataclass
from typing import Iterator, Optional, Sequence

import numpy as np

from kinhand_ros.core.joints import JOINT_COUNT, Joint, TrackingState
from kinhand_ros.core.types import Intrinsics

ACTIONS = ('swipe left', 'swipe right', 'wave', 'clap', 'throw', 'arm cross',
           'basketball shoot', 'draw x', 'draw circle (cw)', 'draw circle (ccw)',
           'draw triangle', 'bowling', 'boxing', 'baseball swing', 'tennis swing', 'arm curl',
           'tennis serve', 'push', 'knock', 'catch', 'pickup and throw')
SUBJECTS = (1, 2, 3, 4)
FX = FY = 285.63
# The mirrored image's cx is 160; flipped left to right, pixel u becomes 319 - u.
CX, CY = 159.0, 120.0
WIDTH, HEIGHT = 320, 240
# Skeleton lags tried (skeleton frame f - lag pairs with depth frame f).
LAG_CANDIDATES = (0, 1, 2, 3)
# Kinect v1 joint (0-based) of each Kinect v2 joint that has one.
V1_OF_V2 = {
    Joint.SPINE_BASE: 3, Joint.SPINE_MID: 2, Joint.SPINE_SHOULDER: 1, Joint.HEAD: 0,
    **{Joint(index): index for index in range(4, 20)},
}
NECK_SHARE = 1.0 / 3.0  # NECK: this share of the way from the shoulder centre to the head
LAG_WINDOW_PX = 16  # search radius around a projected joint
LAG_CAP_M = 0.3  # a joint farther than this from the person counts as this far
LAG_JOINTS = (Joint.ELBOW_LEFT, Joint.WRIST_LEFT, Joint.HAND_LEFT, Joint.ELBOW_RIGHT,
              Joint.WRIST_RIGHT, Joint.HAND_RIGHT)


def intrinsics() -> Intrinsics:
    """Return the un-mirrored 320x240 intrinsics."""
    return Intrinsics(FX, FY, CX, CY, WIDTH, HEIGHT)


def subject_file(data_dir: pathlib.Path, subject: int) -> pathlib.Path:
    """Return the path of a subject's ``.npz``."""
    return pathlib.Path(data_dir) / f'utd_mhad_s{subject}.npz'


def to_optical(skeleton_v1: np.ndarray) -> np.ndarray:
    """Map (N, 20, 3) mirrored Kinect v1 SDK joints onto (N, 25, 3) optical Kinect v2 joints."""
    flipped = np.asarray(skeleton_v1, np.float64) * np.array([-1.0, -1.0, 1.0])
    out = np.empty((len(flipped), JOINT_COUNT, 3))
    for v2, v1 in V1_OF_V2.items():
        out[:, v2] = flipped[:, v1]
    out[:, Joint.NECK] = flipped[:, 1] + NECK_SHARE * (flipped[:, 0] - flipped[:, 1])
    for tip, thumb, hand in ((Joint.HAND_TIP_LEFT, Joint.THUMB_LEFT, Joint.HAND_LEFT),
                             (Joint.HAND_TIP_RIGHT, Joint.THUMB_RIGHT, Joint.HAND_RIGHT)):
        out[:, tip] = out[:, hand]
        out[:, thumb] = out[:, hand]
    return out


def base_states() -> np.ndarray:
    """Return the (25,) states of a converted skeleton: TRACKED, hand tips and thumbs not."""
    states = np.full(JOINT_COUNT, TrackingState.TRACKED, np.uint8)
    states[[Joint.HAND_TIP_LEFT, Joint.THUMB_LEFT, Joint.HAND_TIP_RIGHT,
            Joint.THUMB_RIGHT]] = TrackingState.NOT_TRACKED
    return states


def surface_distance(depth: np.ndarray, joints: np.ndarray, camera: Intrinsics,
                     radius_px: int = LAG_WINDOW_PX) -> np.ndarray:
    """Return each joint's 3D distance (m) to the nearest back-projected person pixel.

    Only pixels within ``radius_px`` of the joint's projection are searched; a joint with
    none there gets ``LAG_CAP_M``. Distances are capped at ``LAG_CAP_M``.
    """
    out = np.full(len(joints), LAG_CAP_M)
    uv = camera.project(joints)
    for index, (joint, (u, v)) in enumerate(zip(joints, uv)):
        if not (np.isfinite(u) and np.isfinite(v)):
            continue
        u0, v0 = max(int(u) - radius_px, 0), max(int(v) - radius_px, 0)
        u1 = min(int(u) + radius_px + 1, depth.shape[1])
        v1 = min(int(v) + radius_px + 1, depth.shape[0])
        if u0 >= u1 or v0 >= v1:
            continue
        window = depth[v0:v1, u0:u1]
        rows, cols = np.nonzero(window)
        if not len(rows):
            continue
        points = camera.back_project(cols + u0, rows + v0, window[rows, cols] * 0.001)
        out[index] = min(float(np.sqrt(((points - joint) ** 2).sum(axis=1)).min()),
                         LAG_CAP_M)
    return out


def lag_scores(depth: np.ndarray, skeleton: np.ndarray, camera: Intrinsics,
               candidates: Sequence[int] = LAG_CANDIDATES) -> dict[int, float]:
    """Return, per lag, the mean 3D distance (m) of the arm joints of skeleton f - lag to
    the person's surface in depth frame f (over the frames every candidate can pair)."""
    first = max(candidates)
    scores = {}
    for lag in candidates:
        values = [surface_distance(depth[f], skeleton[f - lag][list(LAG_JOINTS)], camera)
                  for f in range(first, len(depth))]
        scores[lag] = float(np.mean(values))
    return scores


def measure_lag(depth: np.ndarray, skeleton: np.ndarray,
                camera: Intrinsics) -> tuple[int, dict[int, float]]:
    """Return the best lag (fewest px between projected arm joints and the person) and all
    the scores."""
    scores = lag_scores(depth, skeleton, camera)
    return min(scores, key=lambda lag: (scores[lag], lag)), scores


@dataclass(frozen=True)
class Sequence_:
    """One action of one subject, un-mirrored and paired with its lag.

    Attributes:
        subject: 1-4.
        action: 1-21.
        depth: (N, 240, 320) uint16 mm, optical (un-mirrored), person pixels only.
        joints: (N, 25, 3) the SDK skeleton paired with ``depth`` frame by frame.
        lag: the measured lag (skeleton frames ahead of the depth).
        lag_scores: mean px distance of the projected arm joints per candidate lag.
    """

    subject: int
    action: int
    depth: np.ndarray
    joints: np.ndarray
    lag: int
    lag_scores: dict[int, float]


def read_subject(data_dir: pathlib.Path, subject: int,
                 actions: Sequence[int] = tuple(range(1, 22)),
                 lags: Optional[dict[int, int]] = None) -> Iterator[Sequence_]:
    """Yield a subject's actions, un-mirrored, mapped and lag-paired.

    Args:
        data_dir: the folder of ``utd_mhad_s{S}.npz``.
        subject: 1-4 (or any subject whose file is there).
        actions: the actions to read, in this order.
        lags: per action the lag measured before (then not measured again).

    Raises:
        FileNotFoundError: the subject's file is absent.
    """
    camera = intrinsics()
    with np.load(subject_file(data_dir, subject)) as data:
        for action in actions:
            depth = np.ascontiguousarray(data[f'depth_a{action}_s{subject}_t1'][:, :, ::-1])
            joints = to_optical(data[f'skel_a{action}_s{subject}_t1'])
            count = min(len(depth), len(joints))
            depth, joints = depth[:count], joints[:count]
            if lags is None:
                lag, scores = measure_lag(depth, joints, camera)
            else:
                lag, scores = lags[action], {}
            yield Sequence_(subject, action, depth[lag:], joints[:count - lag], lag, scores)
