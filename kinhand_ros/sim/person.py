"""An articulated walking person: joint centres and the body's solid parts at a given time.

Proportions follow Winter's anthropometric table (segment lengths as fractions of the
height). The arms swing in anti-phase with the legs; the swing plane can be yawed toward
the midline (``out_of_plane_deg``). Everything is in the depth camera's optical frame
(x right, y down, z forward); the floor is the plane y = camera height.
"""

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from kinhand_ros.core.joints import JOINT_COUNT, Joint, Side
from kinhand_ros.sim.config import SceneConfig

UP = np.array([0.0, -1.0, 0.0])

# Segment lengths and offsets, as fractions of the height.
UPPER_ARM = 0.186
FOREARM = 0.146
HAND = 0.108
THIGH = 0.245
SHANK = 0.246
ANKLE_HEIGHT = 0.039
HIP_HALF_WIDTH = 0.05
SHOULDER_HALF_WIDTH = 0.09
SHOULDER_RISE = 0.28  # shoulder joints above the hip joints
LEG_SWING_DEG = 18.0


class Part(IntEnum):
    """The solid parts of a person."""

    HEAD = 0
    NECK = 1
    TORSO = 2
    SHOULDERS = 3
    PELVIS = 4
    UPPER_ARM_LEFT = 5
    FOREARM_LEFT = 6
    HAND_LEFT = 7
    UPPER_ARM_RIGHT = 8
    FOREARM_RIGHT = 9
    HAND_RIGHT = 10
    THIGH_LEFT = 11
    SHANK_LEFT = 12
    FOOT_LEFT = 13
    THIGH_RIGHT = 14
    SHANK_RIGHT = 15
    FOOT_RIGHT = 16


HAND_PART = {Side.LEFT: Part.HAND_LEFT, Side.RIGHT: Part.HAND_RIGHT}
ARM_PARTS = frozenset({Part.UPPER_ARM_LEFT, Part.FOREARM_LEFT, Part.HAND_LEFT,
                       Part.UPPER_ARM_RIGHT, Part.FOREARM_RIGHT, Part.HAND_RIGHT})
# The parts a hand is "in front of the body" against.
CORE_PARTS = frozenset(Part) - ARM_PARTS


@dataclass(frozen=True)
class Capsule:
    """The points within ``radius`` of the segment ``start``-``end``."""

    start: np.ndarray
    end: np.ndarray
    radius: float


@dataclass(frozen=True)
class Ellipsoid:
    """An ellipsoid: ``axes`` (3, 3) has the unit axes as rows, ``semi`` their half-lengths."""

    centre: np.ndarray
    axes: np.ndarray
    semi: np.ndarray


@dataclass(frozen=True)
class BodyPlan:
    """How one person moves through the scene.

    Attributes:
        body_id: the tracker's id of the person.
        slot: the body index value (0-5) of the person's pixels.
        height_m: the person's height.
        start_x_m: lateral position of the pelvis at t = 0.
        start_z_m: depth of the pelvis at t = 0.
        velocity: (vx, vz) in metres per second.
        heading_deg: yaw of the facing direction; 0 faces the camera, 90 walks toward +x.
        stop_z_m: the person stops walking toward the camera at this depth.
        phase: gait phase at t = 0, radians.
    """

    body_id: int
    slot: int
    height_m: float
    start_x_m: float
    start_z_m: float
    velocity: tuple[float, float]
    heading_deg: float
    stop_z_m: float
    phase: float


@dataclass(frozen=True)
class Pose:
    """A person at one instant: joint centres and solid parts, optical frame."""

    joints: np.ndarray
    parts: dict[Part, Capsule | Ellipsoid]


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def _planar(down: np.ndarray, forward: np.ndarray, angle_rad: float) -> np.ndarray:
    """Return the direction ``angle_rad`` from straight down toward ``forward``."""
    return down * np.cos(angle_rad) + forward * np.sin(angle_rad)


def body_frame(heading_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the person's (left, forward) unit vectors in the optical frame."""
    yaw = np.radians(heading_deg)
    forward = np.array([np.sin(yaw), 0.0, -np.cos(yaw)])
    left = np.array([np.cos(yaw), 0.0, np.sin(yaw)])
    return left, forward


def root_position(plan: BodyPlan, t: float) -> tuple[float, float]:
    """Return the pelvis (x, z) at time ``t``; walking toward the camera stops at stop_z."""
    vx, vz = plan.velocity
    x = plan.start_x_m + vx * t
    z = plan.start_z_m + vz * t
    if vz < 0.0:
        z = max(z, plan.stop_z_m)
    return x, z


def _arm(side_sign: float, shoulder: np.ndarray, left: np.ndarray, forward: np.ndarray,
         height: float, flexion: float, elbow_flex: float, cfg: SceneConfig
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return the elbow, wrist, hand direction and swing-plane forward of one arm."""
    outward = side_sign * left
    yaw = np.radians(cfg.out_of_plane_deg)
    # The swing plane is yawed so that the forward swing goes toward the midline.
    swing_forward = forward * np.cos(yaw) - outward * np.sin(yaw)
    down = -UP
    abduction = np.tan(np.radians(cfg.arm_abduction_deg))
    upper_dir = _unit(_planar(down, swing_forward, flexion) + outward * abduction)
    fore_dir = _unit(_planar(down, swing_forward, flexion + elbow_flex) + outward * abduction)
    hand_dir = _unit(_planar(down, swing_forward, flexion + elbow_flex + np.radians(8.0))
                     + outward * abduction)
    elbow = shoulder + UPPER_ARM * height * upper_dir
    wrist = elbow + FOREARM * height * fore_dir
    return elbow, wrist, hand_dir, swing_forward


def walk_legs(cfg: SceneConfig, forward: np.ndarray, phase: float, walking: bool
              ) -> dict[Side, tuple[float, np.ndarray, np.ndarray]]:
    """Return per side (sign, thigh direction, shank direction) of the walking gait."""
    leg_amp = np.radians(LEG_SWING_DEG if walking else 4.0)
    # Hip flexion in anti-phase with the same side's arm; the knee bends in the swing.
    legs = {}
    for side, sign in ((Side.LEFT, 1.0), (Side.RIGHT, -1.0)):
        hip_flex = -sign * leg_amp * np.sin(phase)
        swinging = max(0.0, -sign * np.cos(phase)) if walking else 0.0
        knee_flex = np.radians(5.0 + 45.0 * swinging ** 2)
        thigh_dir = _planar(-UP, forward, hip_flex)
        shank_dir = _planar(-UP, forward, hip_flex - knee_flex)
        legs[side] = (sign, thigh_dir, shank_dir)
    return legs


def standing_pelvis(legs: dict, cfg: SceneConfig, height: float, x: float,
                    z: float) -> np.ndarray:
    """Return the pelvis that puts the lower ankle at ankle height above the floor."""
    drop = max(-(THIGH * height * thigh @ UP + SHANK * height * shank @ UP)
               for _, thigh, shank in legs.values())
    floor = np.array([x, cfg.camera_height_m, z])
    return floor + UP * (drop + ANKLE_HEIGHT * height)


def trunk_and_legs(pelvis: np.ndarray, left: np.ndarray, forward: np.ndarray,
                   legs: dict, height: float) -> tuple[np.ndarray, dict]:
    """Return the joints of the spine, head and legs, and the legs' parts."""
    joints = np.zeros((JOINT_COUNT, 3))
    joints[Joint.SPINE_BASE] = pelvis + UP * 0.02 * height
    joints[Joint.SPINE_MID] = pelvis + UP * 0.17 * height
    joints[Joint.SPINE_SHOULDER] = pelvis + UP * 0.285 * height
    joints[Joint.NECK] = pelvis + UP * 0.325 * height
    joints[Joint.HEAD] = pelvis + UP * 0.39 * height
    parts: dict[Part, Capsule | Ellipsoid] = {}
    for side, (sign, thigh_dir, shank_dir) in legs.items():
        hip = pelvis + sign * left * HIP_HALF_WIDTH * height
        knee = hip + THIGH * height * thigh_dir
        ankle = knee + SHANK * height * shank_dir
        toe = ankle + forward * 0.11 * height - UP * 0.025 * height
        names = (Joint.HIP_LEFT, Joint.KNEE_LEFT, Joint.ANKLE_LEFT, Joint.FOOT_LEFT)
        if side is Side.RIGHT:
            names = (Joint.HIP_RIGHT, Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT, Joint.FOOT_RIGHT)
        for name, point in zip(names, (hip, knee, ankle, ankle + (toe - ankle) * 0.7)):
            joints[name] = point
        thigh_part, shank_part, foot_part = (
            (Part.THIGH_LEFT, Part.SHANK_LEFT, Part.FOOT_LEFT) if side is Side.LEFT
            else (Part.THIGH_RIGHT, Part.SHANK_RIGHT, Part.FOOT_RIGHT))
        parts[thigh_part] = Capsule(hip + UP * 0.02 * height, knee, 0.038 * height)
        parts[shank_part] = Capsule(knee, ankle, 0.027 * height)
        parts[foot_part] = Capsule(ankle - forward * 0.02 * height, toe, 0.02 * height)
    return joints, parts


def shoulder_point(pelvis: np.ndarray, left: np.ndarray, sign: float,
                   height: float) -> np.ndarray:
    """Return the shoulder joint of the side with ``sign`` (+1 left, -1 right)."""
    return pelvis + UP * SHOULDER_RISE * height + sign * left * SHOULDER_HALF_WIDTH * height


def add_arm(joints: np.ndarray, parts: dict, side: Side, chain_points: tuple,
            hand_axes: tuple[np.ndarray, np.ndarray], fore_end: np.ndarray,
            height: float) -> None:
    """Write one arm's joints and parts.

    Args:
        joints: (25, 3) joints, filled in place.
        parts: the body's parts, filled in place.
        side: which arm.
        chain_points: (shoulder, elbow, wrist).
        hand_axes: the hand's (length, width) unit directions.
        fore_end: where the forearm's capsule ends (just short of the wrist).
        height: the person's height.
    """
    shoulder, elbow, wrist = chain_points
    hand_dir, width_dir = hand_axes
    hand_centre = wrist + 0.5 * HAND * height * hand_dir
    thickness_dir = np.cross(hand_dir, width_dir)
    chain = (Joint.SHOULDER_LEFT, Joint.ELBOW_LEFT, Joint.WRIST_LEFT, Joint.HAND_LEFT,
             Joint.HAND_TIP_LEFT, Joint.THUMB_LEFT)
    if side is Side.RIGHT:
        chain = (Joint.SHOULDER_RIGHT, Joint.ELBOW_RIGHT, Joint.WRIST_RIGHT,
                 Joint.HAND_RIGHT, Joint.HAND_TIP_RIGHT, Joint.THUMB_RIGHT)
    tip = wrist + HAND * height * hand_dir
    thumb = wrist + 0.04 * height * hand_dir + 0.025 * height * width_dir
    for name, point in zip(chain, (shoulder, elbow, wrist, hand_centre, tip, thumb)):
        joints[name] = point
    upper, fore, hand = ((Part.UPPER_ARM_LEFT, Part.FOREARM_LEFT, Part.HAND_LEFT)
                         if side is Side.LEFT else
                         (Part.UPPER_ARM_RIGHT, Part.FOREARM_RIGHT, Part.HAND_RIGHT))
    parts[upper] = Capsule(shoulder, elbow, 0.022 * height)
    parts[fore] = Capsule(elbow, fore_end, 0.017 * height)
    parts[hand] = Ellipsoid(hand_centre, np.stack([hand_dir, width_dir, thickness_dir]),
                            np.array([0.5 * HAND, 0.025, 0.013]) * height)


def add_core_parts(joints: np.ndarray, parts: dict, pelvis: np.ndarray, left: np.ndarray,
                   forward: np.ndarray, height: float) -> None:
    """Write the torso, pelvis, shoulders, neck and head parts (after the arms)."""
    frame_axes = np.stack([left, UP, forward])
    parts[Part.TORSO] = Ellipsoid(pelvis + UP * 0.17 * height, frame_axes,
                                  np.array([0.092, 0.15, 0.058]) * height)
    parts[Part.PELVIS] = Ellipsoid(pelvis + UP * 0.01 * height, frame_axes,
                                   np.array([0.095, 0.07, 0.06]) * height)
    parts[Part.SHOULDERS] = Capsule(joints[Joint.SHOULDER_LEFT] + UP * 0.005 * height,
                                    joints[Joint.SHOULDER_RIGHT] + UP * 0.005 * height,
                                    0.032 * height)
    parts[Part.NECK] = Capsule(joints[Joint.SPINE_SHOULDER], joints[Joint.NECK] + UP * 0.02 *
                               height, 0.03 * height)
    parts[Part.HEAD] = Ellipsoid(joints[Joint.HEAD] + UP * 0.01 * height, frame_axes,
                                 np.array([0.044, 0.066, 0.056]) * height)


def pose(plan: BodyPlan, cfg: SceneConfig, t: float) -> Pose:
    """Return the person's joints and parts at time ``t``.

    Args:
        plan: the person's path and build.
        cfg: the scene (swing or motion, elbow flex, camera height).
        t: seconds since the start of the scene.

    Returns:
        The pose, in the depth camera's optical frame.
    """
    if cfg.motion != 'walk':
        from kinhand_ros.sim.motion import motion_pose  # motion builds on this module
        return motion_pose(plan, cfg, t)
    height = plan.height_m
    left, forward = body_frame(plan.heading_deg)
    phase = 2.0 * np.pi * t / cfg.swing_period_s + plan.phase
    x, z = root_position(plan, t)
    legs = walk_legs(cfg, forward, phase, plan.velocity != (0.0, 0.0))
    pelvis = standing_pelvis(legs, cfg, height, x, z)
    joints, parts = trunk_and_legs(pelvis, left, forward, legs, height)

    swing = np.radians(cfg.swing_amplitude_deg) * np.sin(phase)
    for side, sign in ((Side.LEFT, 1.0), (Side.RIGHT, -1.0)):
        flexion = sign * swing
        front = 0.5 * (1.0 + flexion / max(np.radians(cfg.swing_amplitude_deg), 1e-6))
        elbow_flex = np.radians(cfg.elbow_flex_deg + cfg.elbow_flex_gain_deg * front)
        shoulder = shoulder_point(pelvis, left, sign, height)
        elbow, wrist, hand_dir, swing_forward = _arm(
            sign, shoulder, left, forward, height, flexion, elbow_flex, cfg)
        width_dir = _unit(swing_forward - (swing_forward @ hand_dir) * hand_dir)
        add_arm(joints, parts, side, (shoulder, elbow, wrist), (hand_dir, width_dir),
                wrist - 0.01 * height * hand_dir, height)
    add_core_parts(joints, parts, pelvis, left, forward, height)
    return Pose(joints, parts)
