"""Motions that are not walking: keyframed arm poses of a person standing or sitting still.

A motion is, per arm, a loop of keyframes: the upper arm's and the forearm's directions,
the direction the palm faces and the wrist's flexion. Between keyframes every angle is
eased with a half cosine, so each arm moves smoothly and comes to rest at a keyframe.
Directions are (elevation from straight down, azimuth) in degrees in the body's frame:
azimuth 0 points forward (toward the camera for a person facing it), +90 outward and
-90 across the body. The wrist bends the hand toward the palm (negative: back).

``desk_scene(motion)`` is a person 0.8-1.5 m from the camera, torso still.
"""

from dataclasses import dataclass, replace

import numpy as np

from kinhand_ros.core.joints import Side
from kinhand_ros.sim.config import SceneConfig
from kinhand_ros.sim.person import (ANKLE_HEIGHT, FOREARM, SHANK, UP, UPPER_ARM, BodyPlan,
                                    Pose, add_arm, add_core_parts, body_frame,
                                    root_position, shoulder_point, standing_pelvis,
                                    trunk_and_legs, walk_legs)

Angles = tuple[float, float]


@dataclass(frozen=True)
class ArmKey:
    """One keyframe of one arm (angles in degrees).

    Attributes:
        time_s: when the arm is in this pose, within the motion's loop.
        upper: direction of the upper arm (elevation from down, azimuth).
        fore: direction of the forearm.
        palm: direction the palm faces (made perpendicular to the forearm).
        wrist_deg: the hand's flexion at the wrist, toward the palm.
    """

    time_s: float
    upper: Angles
    fore: Angles
    palm: Angles = (0.0, 0.0)
    wrist_deg: float = 0.0


@dataclass(frozen=True)
class Motion:
    """A loop of keyframes per arm; the first keyframe of each arm is at 0 s."""

    period_s: float
    left: tuple[ArmKey, ...]
    right: tuple[ArmKey, ...]

    def arm(self, side: Side) -> tuple[ArmKey, ...]:
        """Return the keyframes of one arm."""
        return self.left if side is Side.LEFT else self.right


# Forearms forward onto a desk or the lap, palms down. Sitting, the hands rest on the thighs:
# at 77 degrees the hand's centre lies its half-thickness above the thigh's surface (at 70 it
# lay 1.7 cm inside the thigh, the hand sunk 4 cm into the leg, a pose no one can take).
REST = ArmKey(0.0, (12.0, 5.0), (77.0, -15.0))


def _at(key: ArmKey, time_s: float) -> ArmKey:
    return replace(key, time_s=time_s)


def _still(key: ArmKey = REST) -> tuple[ArmKey, ...]:
    return (_at(key, 0.0),)


def _wave_keys() -> tuple[ArmKey, ...]:
    up = ArmKey(0.0, (60.0, 45.0), (130.0, 45.0), (90.0, 0.0))
    keys = [_at(REST, 0.0), _at(up, 1.2)]
    for index in range(5):
        azimuth = -35.0 if index % 2 == 0 else 45.0
        keys.append(replace(up, time_s=1.55 + 0.35 * index, fore=(130.0, azimuth)))
    keys.append(_at(up, 3.3))
    return tuple(keys)


_POINT_A = ArmKey(0.0, (60.0, -5.0), (70.0, -5.0))
_POINT_B = ArmKey(0.0, (60.0, 20.0), (62.0, 20.0))
_REACH = ArmKey(0.0, (55.0, 0.0), (80.0, 0.0))
_CHEST_A = ArmKey(0.0, (25.0, 10.0), (105.0, -40.0), (90.0, 180.0))
_CHEST_B = ArmKey(0.0, (38.0, 20.0), (85.0, -15.0), (90.0, 180.0), 15.0)
_CROSS_LEFT = ArmKey(0.0, (20.0, 20.0), (95.0, -80.0), (90.0, 180.0))
_CROSS_RIGHT = ArmKey(0.0, (22.0, 20.0), (102.0, -80.0), (90.0, 180.0))
_FACE = ArmKey(0.0, (30.0, -25.0), (160.0, -60.0), (90.0, 180.0), 20.0)
_CHIN = ArmKey(0.0, (25.0, -20.0), (150.0, -70.0), (90.0, 180.0), 30.0)
_BENT = ArmKey(0.0, (15.0, 5.0), (85.0, -10.0))

MOTIONS: dict[str, Motion] = {
    # The right arm points at one spot ahead, then at another out to the side.
    'point': Motion(4.0, _still(), (_at(REST, 0.0), _at(_POINT_A, 0.8), _at(_POINT_A, 1.8),
                                    _at(_POINT_B, 2.4), _at(_POINT_B, 3.2))),
    # The right hand is raised beside the head and waves from side to side.
    'wave': Motion(4.4, _still(), _wave_keys()),
    # Each arm in turn reaches forward toward the camera.
    'reach': Motion(4.0, (_at(REST, 0.0), _at(REST, 2.0), _at(_REACH, 3.0), _at(_REACH, 3.5)),
                    (_at(REST, 0.0), _at(_REACH, 1.0), _at(_REACH, 1.6), _at(REST, 2.4))),
    # Both hands gesture in front of the chest, out of step.
    'chest': Motion(3.0, (_at(_CHEST_A, 0.0), _at(_CHEST_B, 1.5)),
                    (_at(_CHEST_B, 0.0), _at(_CHEST_A, 1.5))),
    # The arms fold across the chest, hold, and unfold.
    'cross': Motion(4.0, (_at(REST, 0.0), _at(_CROSS_LEFT, 1.0), _at(_CROSS_LEFT, 3.0)),
                    (_at(REST, 0.0), _at(_CROSS_RIGHT, 1.1), _at(_CROSS_RIGHT, 3.0))),
    # The right hand goes to the face, then the left to the chin.
    'face': Motion(4.4, (_at(REST, 0.0), _at(REST, 1.8), _at(_CHIN, 2.7), _at(_CHIN, 3.4)),
                   (_at(REST, 0.0), _at(_FACE, 1.0), _at(replace(_FACE, fore=(155.0, -50.0)),
                                                        1.6), _at(_FACE, 2.2),
                    _at(REST, 3.2))),
    # Forearms forward, the hands bend up and down at the wrist by up to 70 degrees.
    'wrist': Motion(3.0, (_at(_BENT, 0.0), replace(_BENT, time_s=0.75, wrist_deg=70.0),
                          _at(_BENT, 1.5), replace(_BENT, time_s=2.25, wrist_deg=-70.0)),
                    (replace(_BENT, wrist_deg=-70.0), _at(_BENT, 0.75),
                     replace(_BENT, time_s=1.5, wrist_deg=70.0), _at(_BENT, 2.25))),
}
WRIST_BEND_MAX_DEG = 70.0
# Where a desk person is: (camera height, pelvis depth) per posture.
DESK_PLACE = {'sitting': (0.8, 1.35), 'standing': (1.1, 1.5)}


def _ease(first: float, second: float, weight: float) -> float:
    return first + weight * (second - first)


def _span(motion: Motion, side: Side, t: float) -> tuple[ArmKey, ArmKey, float]:
    """Return the keyframes around ``t`` and the eased weight of the second one."""
    keys = motion.arm(side)
    loop_t = t % motion.period_s
    index = max(i for i, key in enumerate(keys) if key.time_s <= loop_t)
    start = keys[index]
    end = keys[(index + 1) % len(keys)]
    end_t = end.time_s if index + 1 < len(keys) else motion.period_s
    span = end_t - start.time_s
    share = (loop_t - start.time_s) / span if span > 0 else 0.0
    return start, end, 0.5 - 0.5 * np.cos(np.pi * share)


def arm_key(motion: Motion, side: Side, t: float) -> ArmKey:
    """Return the arm's angles at time ``t``, eased between the keyframes around it."""
    start, end, weight = _span(motion, side, t)
    return ArmKey(t % motion.period_s,
                  tuple(_ease(a, b, weight) for a, b in zip(start.upper, end.upper)),
                  tuple(_ease(a, b, weight) for a, b in zip(start.fore, end.fore)),
                  tuple(_ease(a, b, weight) for a, b in zip(start.palm, end.palm)),
                  _ease(start.wrist_deg, end.wrist_deg, weight))


def _perpendicular(vector: np.ndarray, axis: np.ndarray) -> np.ndarray:
    normal = vector - (vector @ axis) * axis
    return normal / np.linalg.norm(normal)


def palm_normal(motion: Motion, side: Side, t: float, fore_dir: np.ndarray,
                forward: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """Return the palm's normal at ``t``: each keyframe's, made perpendicular to its own
    forearm, eased, then made perpendicular to the forearm at ``t`` (so the palm turns
    with the forearm instead of flipping through it)."""
    start, end, weight = _span(motion, side, t)
    normals = [_perpendicular(direction(key.palm, forward, outward),
                              direction(key.fore, forward, outward)) for key in (start, end)]
    return _perpendicular(normals[0] + weight * (normals[1] - normals[0]), fore_dir)


def direction(angles: Angles, forward: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """Return the unit direction of (elevation from down, azimuth) in degrees."""
    elevation, azimuth = np.radians(angles[0]), np.radians(angles[1])
    horizontal = forward * np.cos(azimuth) + outward * np.sin(azimuth)
    return -UP * np.cos(elevation) + horizontal * np.sin(elevation)


def hand_axes(fore_dir: np.ndarray, normal: np.ndarray, wrist_deg: float,
              sign: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the hand's (length, width) directions after bending toward the palm's normal."""
    bend = np.radians(wrist_deg)
    hand_dir = fore_dir * np.cos(bend) + normal * np.sin(bend)
    bent_normal = normal * np.cos(bend) - fore_dir * np.sin(bend)
    return hand_dir, sign * np.cross(bent_normal, hand_dir)


def _posture(cfg: SceneConfig, forward: np.ndarray, height: float, x: float,
             z: float) -> tuple[dict, np.ndarray]:
    """Return the still legs and the pelvis of a standing or sitting person."""
    legs = walk_legs(cfg, forward, 0.0, False)
    if cfg.posture == 'standing':
        return legs, standing_pelvis(legs, cfg, height, x, z)
    # Sitting: thighs forward and level, shanks straight down to the floor.
    legs = {side: (sign, forward.copy(), -UP) for side, (sign, _, _) in legs.items()}
    seat = (SHANK + ANKLE_HEIGHT) * height
    return legs, np.array([x, cfg.camera_height_m - seat, z])


def motion_pose(plan: BodyPlan, cfg: SceneConfig, t: float) -> Pose:
    """Return a still person's joints and parts at time ``t``, arms in ``cfg.motion``."""
    height = plan.height_m
    left, forward = body_frame(plan.heading_deg)
    x, z = root_position(plan, t)
    legs, pelvis = _posture(cfg, forward, height, x, z)
    joints, parts = trunk_and_legs(pelvis, left, forward, legs, height)
    motion = MOTIONS[cfg.motion]
    for side, sign in ((Side.LEFT, 1.0), (Side.RIGHT, -1.0)):
        key = arm_key(motion, side, t)
        outward = sign * left
        shoulder = shoulder_point(pelvis, left, sign, height)
        elbow = shoulder + UPPER_ARM * height * direction(key.upper, forward, outward)
        fore_dir = direction(key.fore, forward, outward)
        wrist = elbow + FOREARM * height * fore_dir
        normal = palm_normal(motion, side, t, fore_dir, forward, outward)
        axes = hand_axes(fore_dir, normal, key.wrist_deg, sign)
        add_arm(joints, parts, side, (shoulder, elbow, wrist), axes,
                wrist - 0.01 * height * fore_dir, height)
    add_core_parts(joints, parts, pelvis, left, forward, height)
    return Pose(joints, parts)


def desk_scene(motion: str, posture: str = 'sitting', seed: int = 20,
               n_frames: int = 180) -> SceneConfig:
    """Return a scene of one person at a desk, still, arms in ``motion``.

    Sitting, the camera is 0.8 m high and the pelvis 1.35 m away; standing, 1.1 m and
    1.5 m, so that the head and the hands stay in view (and 0.5 m or more away).
    """
    camera_height, distance = DESK_PLACE[posture]
    return SceneConfig(seed=seed, n_frames=n_frames, camera_height_m=camera_height,
                       wall_distance_m=3.5, start_distance_m=distance,
                       min_distance_m=distance, walking_speed_mps=0.0, motion=motion,
                       posture=posture)
