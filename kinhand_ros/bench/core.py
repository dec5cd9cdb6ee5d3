"""Core cost per frame against the medianBlur floor, and how it scales with bodies and pixels.

Every measurement warms a fresh ``HandCorrector`` up first (its swing tables are built from
the scene's all-TRACKED start), then times ``process`` frame by frame. Beside each frame it
times one 5x5 ``cv2.medianBlur`` of the same depth image: the floor every depth pipeline pays.
Both are timed interleaved, so a busy machine slows both alike. Wall time is the figure; the
process's CPU time (``time.process_time``, all threads) is kept beside it, since on a shared
machine it is far less disturbed by other processes.
"""

import time
from typing import Callable, Optional, Sequence

import cv2
import numpy as np

from kinhand_ros.bench.frames import resize_frame, restamped
from kinhand_ros.bench.stats import summarize
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.types import Frame, FrameResult, Method

FLOOR_KERNEL = 5
STEPS = ('region', 'split', 'arms')


def time_core(frames: Sequence[Frame], warmup: int,
              transform: Optional[Callable[[Frame], Frame]] = None,
              idle_s: float = 0.0) -> dict:
    """Time the core on ``frames[warmup:]`` after processing ``frames[:warmup]``.

    Args:
        frames: a clip of one scene, in order.
        warmup: frames processed before timing starts (tables built, caches warm).
        transform: applied to every frame before it is processed (outside the timing).
        idle_s: the process sleeps this long before each timed call (core and medianBlur
            alike), as between the frames of a camera; 0 times them back to back.

    Returns:
        ``core`` and ``median_blur`` wall-time summaries (ms), ``ratio`` (median core /
        median blur), the same as CPU time (``core_cpu``, ``median_blur_cpu``, ``cpu_ratio``),
        per-step medians ``steps_ms``, the mean ``bodies`` per timed frame, the median
        ``table_entries`` per arm at the end, ``pixels`` of the depth image, and what the
        core found: ``arms`` per body and frame, the share of those arms whose hand came from
        the depth (``hands_from_depth``) and the median ``hand_pixels`` of the arms whose hand
        the core segmented (how large the hands are in the image).
    """
    if not 0 <= warmup < len(frames):
        raise ValueError(f'warmup must leave frames to time: {warmup} of {len(frames)}')
    transform = transform or (lambda frame: frame)
    corrector = HandCorrector()
    stamp_ns = frames[0].stamp_ns
    clip = list(restamped(frames, len(frames), stamp_ns))
    for frame in clip[:warmup]:
        corrector.process(transform(frame))
    core_s, blur_s, core_cpu_s, blur_cpu_s, bodies = [], [], [], [], []
    steps = {name: [] for name in STEPS}
    results = []
    pixels = 0
    for frame in clip[warmup:]:
        frame = transform(frame)
        results.append(_timed(corrector.process, frame, idle_s, core_s, core_cpu_s))
        _timed(lambda item: cv2.medianBlur(item.depth, FLOOR_KERNEL), frame, idle_s, blur_s,
               blur_cpu_s)
        timings = corrector.timings()
        for name in STEPS:
            steps[name].append(timings.get(name, 0.0))
        bodies.append(len(frame.skeletons))
        pixels = int(frame.depth.size)
    core = summarize(core_s)
    blur = summarize(blur_s)
    sizes = list(corrector.table_sizes().values())
    core_cpu = summarize(core_cpu_s)
    blur_cpu = summarize(blur_cpu_s)
    return {
        'core': core, 'median_blur': blur, 'ratio': core['median_ms'] / blur['median_ms'],
        'core_cpu': core_cpu, 'median_blur_cpu': blur_cpu,
        'cpu_ratio': core_cpu['median_ms'] / max(blur_cpu['median_ms'], 1e-6),
        'steps_ms': {name: float(np.median(values) * 1e3) for name, values in steps.items()},
        'bodies': float(np.mean(bodies)), 'pixels': pixels,
        'table_entries': float(np.median(sizes)) if sizes else 0.0, **_hands(results)}


def _hands(results: Sequence[FrameResult]) -> dict:
    arms = [arm for result in results for body in result.bodies for arm in body.arms.values()]
    bodies = sum(len(result.bodies) for result in results)
    from_depth = sum(arm.hand.method == Method.DEPTH_CENTROID for arm in arms)
    segmented = [arm.hand_pixel_count for arm in arms if arm.hand_pixel_count > 0]
    return {'arms': len(arms) / max(bodies, 1),
            'hands_from_depth': from_depth / max(len(arms), 1),
            'hand_pixels': float(np.median(segmented)) if segmented else 0.0}


def _timed(call: Callable, frame: Frame, idle_s: float, wall_s: list, cpu_s: list):
    """``call(frame)`` after ``idle_s`` of sleep; its wall and CPU times are appended."""
    _idle(idle_s)
    cpu, started = time.process_time(), time.perf_counter()
    result = call(frame)
    wall_s.append(time.perf_counter() - started)
    cpu_s.append(time.process_time() - cpu)
    return result


def _idle(seconds: float) -> None:
    if seconds > 0:
        time.sleep(seconds)


def idle_slowdown(idle_s: float, repeats: int) -> dict:
    """The machine's wake-up cost: one tiny numpy call after ``idle_s`` of sleep and warm.

    An idle CPU comes back slow (lower clock, caches and TLBs emptied by whatever ran
    meanwhile; on a virtual machine, the host): the first instructions after a sleep cost
    many times their warm price. The call is ``np.isfinite`` of a skeleton-sized array.

    Returns:
        ``warm_us`` and ``after_idle_us`` (medians) and their ``ratio``.
    """
    skeleton = np.ones((25, 3))
    warm, after_idle = [], []
    for _ in range(repeats):
        _idle(idle_s)
        started = time.perf_counter()
        np.isfinite(skeleton)
        middle = time.perf_counter()
        np.isfinite(skeleton)
        after_idle.append(middle - started)
        warm.append(time.perf_counter() - middle)
    figures = {'warm_us': float(np.median(warm) * 1e6),
               'after_idle_us': float(np.median(after_idle) * 1e6)}
    figures['ratio'] = figures['after_idle_us'] / figures['warm_us']
    return figures


def body_scaling(clips: dict[int, Sequence[Frame]], warmup: int, idle_s: float = 0.0) -> dict:
    """Core time per frame for each body count, and its ratio to one body.

    Args:
        clips: body count -> a clip of a scene with that many people (must include 1).
        warmup: frames processed before timing.
        idle_s: idle before each timed call (see ``time_core``).

    Returns:
        body count (as a string key) -> ``time_core`` figures plus ``vs_one_body``, and for
        more bodies than the reference, ``per_extra_body_ms`` (the median's growth per body
        added) and ``frame_part_ms`` (the reference's median less one such body: the part
        paid once per frame, however many bodies).
    """
    results = {str(count): time_core(frames, warmup, idle_s=idle_s)
               for count, frames in sorted(clips.items())}
    fewest = min(clips)
    reference = results[str(fewest)]['core']['median_ms']
    for count, figures in results.items():
        figures['vs_one_body'] = figures['core']['median_ms'] / reference
        if int(count) > fewest:
            extra = (figures['core']['median_ms'] - reference) / (int(count) - fewest)
            figures['per_extra_body_ms'] = extra
            figures['frame_part_ms'] = reference - extra
    return results


def range_grid(clips: dict[str, dict[str, Sequence[Frame]]], warmup: int) -> dict:
    """Core time per frame over the medianBlur floor, for each depth size and distance.

    Args:
        clips: ``'WxH'`` -> distance (``'0.8'``, metres as text) or any other name of a
            scene -> its clip.
        warmup: frames processed before timing.

    Returns:
        The same keys -> ``time_core`` figures.
    """
    return {size: {name: time_core(frames, warmup) for name, frames in scenes.items()}
            for size, scenes in clips.items()}


def pixel_scaling(frames: Sequence[Frame], sizes: Sequence[tuple[int, int]],
                  warmup: int) -> dict:
    """Core time per frame for each depth size, the same scene resized (nearest neighbour).

    Args:
        frames: a clip at the first size of ``sizes`` (the reference).
        sizes: (width, height) depth sizes; the first is the reference.
        warmup: frames processed before timing.

    Returns:
        ``'WxH'`` -> ``time_core`` figures plus ``pixel_ratio`` and ``time_ratio`` against
        the reference, and ``linearity`` = time_ratio / pixel_ratio (1 = linear, below 1 =
        grows slower than the pixel count).
    """
    results = {}
    for width, height in sizes:
        results[f'{width}x{height}'] = time_core(
            frames, warmup, lambda frame, w=width, h=height: resize_frame(frame, w, h))
    reference = next(iter(results.values()))
    for figures in results.values():
        figures['pixel_ratio'] = figures['pixels'] / reference['pixels']
        figures['time_ratio'] = figures['core']['median_ms'] / reference['core']['median_ms']
        figures['linearity'] = figures['time_ratio'] / figures['pixel_ratio']
        figures['blur_ratio'] = (figures['median_blur']['median_ms']
                                 / reference['median_blur']['median_ms'])
    return results
