"""Core time and hand accuracy of one still person at several distances and depth sizes.

One person stands at each distance (walking_speed_mps=0, swinging both arms) in front of the
simulated Kinect v2; the clip is resized (nearest neighbour, intrinsics scaled) to each depth
size. The core is timed frame by frame beside one 5x5 ``cv2.medianBlur`` of the same frame
(``kinhand_ros.bench.core.time_core``: interleaved, so a busy host slows both alike), and
the hands are scored by the paper's criterion (0.02 m on every axis) against the truth.

Usage::

    python tools/density_timing.py [--frames 120] [--density 0|N] [--sizes 512x424,...]
        [--distances 0.8,1.2,2,4]

``--density`` overrides ``CorrectorConfig.pixel_density_px_per_m`` where the field exists (default:
the shipped value).
"""

import argparse
import dataclasses
import time

import cv2
import numpy as np

from kinhand_ros.bench.frames import resize_frame, restamped
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import Method
from kinhand_ros.evaluation.metrics import paper_correct
from kinhand_ros.sim import SceneConfig, generate

WARMUP_FRAMES = 50


def still_scene(distance_m: float, n_frames: int) -> SceneConfig:
    """One person standing ``distance_m`` from the camera, both arms swinging."""
    return SceneConfig(seed=21, n_frames=n_frames, start_distance_m=distance_m,
                       min_distance_m=distance_m, walking_speed_mps=0.0)


def time_core(frames: list, config: CorrectorConfig, width: int, height: int) -> tuple:
    """Median core and 5x5 medianBlur ms per frame, wall and process CPU time, interleaved.

    The first WARMUP_FRAMES frames are not timed.

    The clip is played twice over (restamped, so time never goes back) to time enough frames.
    """
    corrector = HandCorrector(config)
    clip = [resize_frame(frame, width, height)
            for frame in restamped(frames, 2 * len(frames), frames[0].stamp_ns)]
    times = {'core': [], 'blur': [], 'core_cpu': [], 'blur_cpu': []}
    for index, frame in enumerate(clip):
        cpu, started = time.process_time(), time.perf_counter()
        corrector.process(frame)
        core, core_cpu = time.perf_counter() - started, time.process_time() - cpu
        cpu, started = time.process_time(), time.perf_counter()
        cv2.medianBlur(frame.depth, 5)
        blur, blur_cpu = time.perf_counter() - started, time.process_time() - cpu
        if index >= WARMUP_FRAMES:
            for name, value in (('core', core), ('blur', blur), ('core_cpu', core_cpu),
                                ('blur_cpu', blur_cpu)):
                times[name].append(value)
    return {name: float(np.median(values) * 1e3) for name, values in times.items()}


def score(sims: list, config: CorrectorConfig, width: int, height: int) -> dict:
    """Per tracker state: percent of raw and corrected hands within 0.02 m, and the count.

    The warm-up is not scored.
    """
    corrector = HandCorrector(config)
    correct = {TrackingState.TRACKED: [], TrackingState.INFERRED: []}
    raw = {state: [] for state in correct}
    for sim in sims:
        result = corrector.process(resize_frame(sim.frame, width, height))
        if sim.truth.warmup:
            continue
        for skeleton, body in zip(sim.frame.skeletons, result.bodies):
            truth = sim.truth.bodies[skeleton.body_id]
            for side in Side:
                arm = body.arms.get(side)
                ours = (arm.hand.position if arm is not None and arm.hand.method != Method.FAILED
                        else np.full(3, np.nan))
                state = TrackingState(int(skeleton.states[ARMS[side].hand]))
                if state in correct:
                    centre = truth.hands[side].visible_centre[None]
                    correct[state].append(bool(paper_correct(ours[None], centre)[0]))
                    raw[state].append(bool(paper_correct(
                        skeleton.positions[ARMS[side].hand][None], centre)[0]))
    return {state.name: (100.0 * np.mean(raw[state]) if values else float('nan'),
                         100.0 * np.mean(values) if values else float('nan'), len(values))
            for state, values in correct.items()}


def main() -> None:
    """Print one row per distance and size: core, blur, their ratio and the accuracy."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=120)
    parser.add_argument('--density', type=float, default=None)
    parser.add_argument('--sizes', default='512x424,320x240,640x576')
    parser.add_argument('--distances', default='0.8,1.2,2,4')
    parser.add_argument('--no-accuracy', action='store_true')
    args = parser.parse_args()
    config = CorrectorConfig()
    if args.density is not None:
        config = dataclasses.replace(config, pixel_density_px_per_m=args.density)
    sizes = [tuple(int(v) for v in size.split('x')) for size in args.sizes.split(',')]
    print(f'{"dist":>5s} {"size":>8s} {"core ms":>8s} {"blur ms":>8s} {"ratio":>6s} {"cpu ratio":>8s} '
          f'{"TRACKED % raw->ours":>20s} {"INFERRED % raw->ours":>20s}')
    for distance in (float(v) for v in args.distances.split(',')):
        sims = list(generate(still_scene(distance, args.frames)))
        frames = [sim.frame for sim in sims]
        for width, height in sizes:
            times = time_core(frames, config, width, height)
            accuracy = ({} if args.no_accuracy else score(sims, config, width, height))
            cells = ' '.join(f'{accuracy[name][0]:5.1f}->{accuracy[name][1]:5.1f} '
                             f'({accuracy[name][2]:3d})'
                             for name in ('TRACKED', 'INFERRED') if name in accuracy)
            print(f'{distance:5.1f} {width:4d}x{height:<3d} {times["core"]:8.2f} '
                  f'{times["blur"]:8.3f} {times["core"] / times["blur"]:6.2f} '
                  f'{times["core_cpu"] / max(times["blur_cpu"], 1e-6):8.2f} {cells}',
                  flush=True)


if __name__ == '__main__':
    main()
