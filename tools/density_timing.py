"""Core time and hand accuracy of one still person at several distances and depth sizes.

One person stands at each distance (walking_speed_mps=0, swinging both arms) in front of the
simulated Kinect v2; the clip is resized (nearest neighbour, intrinsics scaled) to each depth
size. The core is timed frame by frame beside one 5x5 ``cv2.medianBlur`` of the same frame
(``kinhand_ros.bench.core.time_core``: interleaved, so a busy host slows both alike), and
the hands are scored by the paper's criterion (0.02 m on every axis) against the truth.

Usage::

    python tools/density_timing.py [--frames 120] [--density N] [--sizes 512x424,...]
        [--distances 0.8,1.2,2,4] [--no-accuracy]

Full resolution (``pixel_density_px_per_m`` 0) and ``--density`` (default: the shipped
value) are timed side by side, frame by frame, in the same run.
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


def time_core(frames: list, configs: list, width: int, height: int) -> list:
    """Median core ms per frame for each config, and their ratios to a 5x5 medianBlur.

    The correctors (one per config) and the medianBlur are run one after the other on every
    frame, so a busy host slows all alike; the clip is played twice (restamped, so time
    never goes back) and its first WARMUP_FRAMES frames are not timed. Wall time and the
    process's CPU time are both kept.

    Returns:
        Per config: ``core`` and ``core_cpu`` (ms), ``ratio`` and ``cpu_ratio`` (to the
        medianBlur's median, wall and CPU), and ``low_ratio``, the same of the 10th
        percentiles of wall time (on a shared host, the frames no other process disturbed).
    """
    correctors = [HandCorrector(config) for config in configs]
    clip = [resize_frame(frame, width, height)
            for frame in restamped(frames, 2 * len(frames), frames[0].stamp_ns)]
    wall = [[] for _ in range(len(configs) + 1)]
    cpu = [[] for _ in range(len(configs) + 1)]
    for index, frame in enumerate(clip):
        calls = [corrector.process for corrector in correctors]
        calls.append(lambda item: cv2.medianBlur(item.depth, 5))
        for slot, call in enumerate(calls):
            cpu_started, started = time.process_time(), time.perf_counter()
            call(frame)
            if index >= WARMUP_FRAMES:
                wall[slot].append(time.perf_counter() - started)
                cpu[slot].append(time.process_time() - cpu_started)
    blur, blur_cpu = np.median(wall[-1]), max(np.median(cpu[-1]), 1e-9)
    blur_low = np.percentile(wall[-1], 10)
    return [{'core': float(np.median(wall[slot]) * 1e3),
             'core_cpu': float(np.median(cpu[slot]) * 1e3), 'blur': float(blur * 1e3),
             'ratio': float(np.median(wall[slot]) / blur),
             'cpu_ratio': float(np.median(cpu[slot]) / blur_cpu),
             'low_ratio': float(np.percentile(wall[slot], 10) / blur_low)}
            for slot in range(len(configs))]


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
    """Print one row per distance and size: core against medianBlur, off and on, and accuracy."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=120)
    parser.add_argument('--density', type=float, default=CorrectorConfig().pixel_density_px_per_m,
                        help='pixel_density_px_per_m timed against 0 (full resolution)')
    parser.add_argument('--sizes', default='512x424,320x240,640x576')
    parser.add_argument('--distances', default='0.8,1.2,2,4')
    parser.add_argument('--no-accuracy', action='store_true')
    args = parser.parse_args()
    configs = [CorrectorConfig(pixel_density_px_per_m=0.0),
               CorrectorConfig(pixel_density_px_per_m=args.density)]
    sizes = [tuple(int(v) for v in size.split('x')) for size in args.sizes.split(',')]
    print(f'core over one 5x5 medianBlur, full resolution -> {args.density:g} px/m: medians of '
          f'wall and CPU time, 10th percentiles of wall time; hands within 0.02 m, raw tracker / '
          f'full / {args.density:g} px/m, % (n)')
    print(f'{"dist":>4s} {"size":>7s} {"blur ms":>7s} {"core ms":>12s} {"ratio":>11s} '
          f'{"cpu ratio":>11s} {"p10 ratio":>11s}  {"TRACKED":>20s}  {"INFERRED":>20s}')
    for distance in (float(v) for v in args.distances.split(',')):
        sims = list(generate(still_scene(distance, args.frames)))
        frames = [sim.frame for sim in sims]
        for width, height in sizes:
            off, on = time_core(frames, configs, width, height)
            cells = ''
            if not args.no_accuracy:
                full, ours = (score(sims, config, width, height) for config in configs)
                cells = '  '.join(f'{full[name][0]:5.1f}/{full[name][1]:5.1f}/{ours[name][1]:5.1f}'
                                  f' ({full[name][2]:3d})' for name in ('TRACKED', 'INFERRED'))
            print(f'{distance:4.1f} {width:3d}x{height:<3d} {off["blur"]:7.3f} '
                  f'{off["core"]:5.2f}->{on["core"]:5.2f} {off["ratio"]:5.2f}->{on["ratio"]:5.2f} '
                  f'{off["cpu_ratio"]:5.2f}->{on["cpu_ratio"]:5.2f} '
                  f'{off["low_ratio"]:5.2f}->{on["low_ratio"]:5.2f}  {cells}', flush=True)


if __name__ == '__main__':
    main()
