"""Benchmark inputs: simulator frames, resized to other depth sizes and re-stamped."""

import dataclasses
from typing import Iterator, Sequence

import cv2

from kinhand_ros.core.types import Frame, Intrinsics
from kinhand_ros.sim import SCENES, SceneConfig, generate
from kinhand_ros.sim.bag import cached_scene, read_frames

FRAME_PERIOD_NS = 33_333_333
# A standing scene's clip: one arm-swing period (1.2 s) at 30 Hz, so it loops.
LOOP_FRAMES = 36
# People side by side for the body-count scaling; the first n walk in every n-body scene, so
# the one-body reference sees the same person as the six-body scene.
LATERAL_OFFSETS_M = (0.0, -0.65, 0.65, -1.3, 1.3, -1.95)
# The bench's depth sizes (issue 14), each as the simulator's camera that has it.
CAMERA_SIZES = {'320x240': 'kinect_v1', '512x424': 'kinect_v2', '640x576': 'azure_kinect_nfov'}
# The distances one standing person is measured at (at a desk, at a table, across a room).
RANGES_M = (0.8, 1.2, 2.0, 4.0)
# The six-body mix: the nearest at 1.5 m in the middle, the others a step (0.25 m) further
# each and further out to the sides, so every one is in view of all three cameras.
MIXED_CROWD_NEAREST_M = 1.5
MIXED_CROWD_OFFSETS_M = (0.0, -0.45, 0.5, -0.95, 1.05, -1.45)
# The camera on a desk or a robot's table top, so a person's hands stay in view at 0.8 m
# (the shoulders leave the Kinect v1's view there).
STANDING_CAMERA_HEIGHT_M = 1.0


def paper_frames(n_frames: int) -> list[Frame]:
    """Frames of the paper's scene: one person walking toward the camera, both arms swinging.

    Args:
        n_frames: frames to render (the first 1.5 s are the tracker's all-TRACKED warm-up).
    """
    return [sim.frame for sim in generate(SCENES['paper'].replace(n_frames=n_frames))]


def crowd_scene(n_bodies: int, n_frames: int) -> SceneConfig:
    """A scene of ``n_bodies`` people side by side, walking slowly from 3.4 m to 2.9 m.

    The walk is short so all six stay in view and are reported by the simulated tracker.
    """
    if not 1 <= n_bodies <= len(LATERAL_OFFSETS_M):
        raise ValueError(f'n_bodies must be 1-{len(LATERAL_OFFSETS_M)}, got {n_bodies}')
    return SceneConfig(seed=11, n_frames=n_frames, lateral_offsets_m=LATERAL_OFFSETS_M[:n_bodies],
                       start_distance_m=3.4, min_distance_m=2.9, walking_speed_mps=0.15,
                       height_m=1.75)


def crowd_frames(n_bodies: int, n_frames: int) -> list[Frame]:
    """Frames of ``crowd_scene(n_bodies, n_frames)``."""
    return [sim.frame for sim in generate(crowd_scene(n_bodies, n_frames))]


def standing_scene(distance_m: float, camera: str, n_frames: int = LOOP_FRAMES,
                   offsets_m: Sequence[float] = (0.0,)) -> SceneConfig:
    """People standing still (the first at ``distance_m``), swinging both arms.

    There is no all-TRACKED warm-up: the tracker reports what it sees from the first frame,
    so a clip of ``LOOP_FRAMES`` can be played again and again.

    Args:
        distance_m: the first person's depth; each further one stands 0.25 m behind.
        camera: a ``kinhand_ros.sim.CAMERAS`` key (the depth size).
        n_frames: frames to render.
        offsets_m: each person's lateral position.
    """
    return SceneConfig(seed=12, n_frames=n_frames, lateral_offsets_m=tuple(offsets_m),
                       start_distance_m=distance_m, min_distance_m=distance_m,
                       walking_speed_mps=0.0, height_m=1.75, camera=camera,
                       camera_height_m=STANDING_CAMERA_HEIGHT_M, warmup_s=0.0)


def standing_frames(distance_m: float, camera: str, n_frames: int = LOOP_FRAMES,
                    offsets_m: Sequence[float] = (0.0,)) -> list[Frame]:
    """Frames of ``standing_scene(distance_m, camera, n_frames, offsets_m)``.

    Rendered once into the simulator's fixture cache (``.cache/kinhand``) and read back
    from its bag, as a recording is (so the body index comes without its id mapping).
    """
    config = standing_scene(distance_m, camera, n_frames, offsets_m)
    name = f'bench_{camera}_{len(offsets_m)}x{distance_m:g}m_{n_frames}'
    return list(read_frames(cached_scene(config, name)))


def mixed_crowd_frames(camera: str, n_frames: int = LOOP_FRAMES) -> list[Frame]:
    """Six people standing at 1.5-2.75 m (``MIXED_CROWD_OFFSETS_M``), seen by ``camera``."""
    return standing_frames(MIXED_CROWD_NEAREST_M, camera, n_frames, MIXED_CROWD_OFFSETS_M)


def scale_intrinsics(intrinsics: Intrinsics, width: int, height: int) -> Intrinsics:
    """The intrinsics of the same camera imaged at ``width`` x ``height`` pixels.

    Pixel centres map onto pixel centres: u' + 0.5 = (u + 0.5) * width / old_width.
    """
    scale_x = width / intrinsics.width
    scale_y = height / intrinsics.height
    return Intrinsics(intrinsics.fx * scale_x, intrinsics.fy * scale_y,
                      (intrinsics.cx + 0.5) * scale_x - 0.5, (intrinsics.cy + 0.5) * scale_y - 0.5,
                      width, height)


def resize_frame(frame: Frame, width: int, height: int) -> Frame:
    """The frame at another depth size (nearest neighbour, so no depth is invented).

    The skeletons are metres in the camera frame and stay as they are; the intrinsics are
    scaled, so every joint projects onto the same scene point as before.
    """
    if (width, height) == (frame.intrinsics.width, frame.intrinsics.height):
        return frame
    size = (width, height)
    depth = cv2.resize(frame.depth, size, interpolation=cv2.INTER_NEAREST)
    body_index = None
    if frame.body_index is not None:
        body_index = cv2.resize(frame.body_index, size, interpolation=cv2.INTER_NEAREST)
    return dataclasses.replace(frame, depth=depth, body_index=body_index,
                               intrinsics=scale_intrinsics(frame.intrinsics, width, height))


def restamped(frames: Sequence[Frame], count: int, start_ns: int,
              period_ns: int = FRAME_PERIOD_NS) -> Iterator[Frame]:
    """``count`` frames cycling through ``frames`` with stamps that keep advancing.

    A long run is made of a short rendered clip played again and again, so its stamps never
    go back (the corrector would take that for a new recording and reset).
    """
    for index in range(count):
        yield dataclasses.replace(frames[index % len(frames)],
                                  stamp_ns=start_ns + index * period_ns)
