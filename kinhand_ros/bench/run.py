"""One benchmark run: every measurement, at full or quick (smoke-test) sizes."""

import dataclasses
import datetime
import sys
import time
from dataclasses import dataclass
from typing import Callable, Optional

from kinhand_ros.bench import core, frames, messages, node, offline, stats, transport

PIXEL_SIZES = ((512, 424), (640, 576), (1024, 1024))
BODY_COUNTS = (1, 2, 6)
TRANSPORTS = ('default', 'large_shm')
SECTIONS = ('core', 'bodies', 'pixels', 'ranges', 'node', 'offline')
# The idle between two frames of a 30 Hz camera, for the paced core figure.
IDLE_S = frames.FRAME_PERIOD_NS * 1e-9


@dataclass(frozen=True)
class Plan:
    """How much of each measurement to run.

    Attributes:
        core_frames: rendered frames of the paper's scene for the core (warm-up included).
        core_warmup: frames processed before timing (the tracker's all-TRACKED start is 45).
        crowd_frames: rendered frames per body count.
        crowd_warmup: warm-up frames per body count.
        node_frames: rendered clip the node runs are cycled from.
        node_warmup: frames published at 30 Hz before measuring.
        node_sustained: frames of the 30 Hz latency measurement.
        ladder: rates above 30 Hz tried for the maximum rate.
        step_s: seconds per ladder step.
        min_step_frames: frames per ladder step at least.
        memory: RSS checkpoints (frames since the node started).
        transports: DDS transports the node runs over ('default', 'large_shm').
        offline_frames: frames of the offline bag.
        control_repeats: tiny numpy calls timed after idle and warm (the wake-up cost).
        range_frames: rendered frames of each standing scene (a clip that loops).
        range_plays: how often each standing clip is played: the first play is the
            warm-up, the others are timed.
        range_distances: distances (m) of the one standing person.
        share_distances: distances (m) of the node-share runs (corrector vs pass-through).
        share_frames: rendered frames of each node-share scene.
        share_rounds: alternating rounds of the corrector and the pass-through (each round
            starts, warms up and measures each node once; the samples are pooled).
    """

    core_frames: int = 330
    core_warmup: int = 60
    crowd_frames: int = 150
    crowd_warmup: int = 50
    node_frames: int = 300
    node_warmup: int = 60
    node_sustained: int = 300
    ladder: tuple[float, ...] = (60, 90, 120, 150, 180, 240, 300)
    step_s: float = 3.0
    min_step_frames: int = 90
    memory: tuple[int, ...] = tuple(range(1000, 10001, 1000))
    transports: tuple[str, ...] = TRANSPORTS
    offline_frames: int = 600
    control_repeats: int = 150
    range_frames: int = frames.LOOP_FRAMES
    range_plays: int = 5
    range_distances: tuple[float, ...] = frames.RANGES_M
    share_distances: tuple[float, ...] = (1.0, 4.0)
    share_frames: int = frames.LOOP_FRAMES
    share_rounds: int = 4


QUICK = Plan(core_frames=6, core_warmup=2, crowd_frames=4, crowd_warmup=1, node_frames=6,
             node_warmup=3, node_sustained=6, ladder=(60,), step_s=0.1, min_step_frames=6,
             memory=(8, 16), offline_frames=6,
             control_repeats=4, range_frames=3, range_plays=2, range_distances=(0.8,),
             share_distances=(1.0,), share_frames=3, share_rounds=2)


def _node_arguments(plan: Plan, large_shm: bool) -> list[str]:
    """The child's arguments: the shipped profile also gets the rate ladder, the memory run
    and the node's share; the default transport the reliable override."""
    arguments = ['--frames', str(plan.node_frames), '--warmup', str(plan.node_warmup),
                 '--sustained', str(plan.node_sustained), '--step-s', str(plan.step_s),
                 '--min-step-frames', str(plan.min_step_frames)]
    if large_shm:
        arguments += ['--ladder', ','.join(f'{rate:g}' for rate in plan.ladder),
                      '--memory', ','.join(str(c) for c in plan.memory),
                      '--share', ','.join(f'{d:g}' for d in plan.share_distances),
                      '--share-frames', str(plan.share_frames),
                      '--share-rounds', str(plan.share_rounds)]
    else:
        arguments.append('--reliable-override')
    return arguments


def _ranges(plan: Plan, log: Callable[[str], None]) -> dict:
    """One person standing at each distance, and six at a mix, at each depth size."""
    clips: dict[str, dict[str, list]] = {}
    for size, camera in frames.CAMERA_SIZES.items():
        log(f'standing scenes at {size} (rendered once into the fixture cache)')
        clips[size] = {f'{d:g}': frames.standing_frames(d, camera, plan.range_frames)
                       for d in plan.range_distances}
        clips[size]['mix6'] = frames.mixed_crowd_frames(camera, plan.range_frames)
    log('core per frame against the medianBlur floor at every distance and size')
    played = {size: {name: clip * plan.range_plays for name, clip in scenes.items()}
              for size, scenes in clips.items()}
    return core.range_grid(played, plan.range_frames)


def run(plan: Plan, sections: tuple[str, ...] = SECTIONS,
        log: Callable[[str], None] = lambda text: print(text, file=sys.stderr)) -> dict:
    """Run the benchmarks of ``sections`` and return every figure.

    Only the large shared-memory transport gets the rate ladder and the memory run; the
    default transport is measured at 30 Hz, to show what an untuned deployment loses.
    """
    figures: dict = {'machine': stats.machine(), 'plan': dataclasses.asdict(plan),
                     'date': datetime.datetime.now().astimezone().isoformat(timespec='seconds'),
                     'command': 'python -m kinhand_ros.bench ' + ' '.join(sys.argv[1:])}
    started = time.monotonic()
    paper: Optional[list] = None
    if {'core', 'pixels', 'offline'} & set(sections):
        log(f'rendering {plan.core_frames} frames of the paper scene')
        paper = frames.paper_frames(plan.core_frames)
    if 'core' in sections:
        log('core per frame against the medianBlur floor')
        figures['core'] = core.time_core(paper, plan.core_warmup)
        log('core per frame paced like a 30 Hz camera (each call after 1/30 s idle)')
        figures['core_paced'] = core.time_core(paper, plan.core_warmup, idle_s=IDLE_S)
        figures['core_paced']['control'] = core.idle_slowdown(IDLE_S, plan.control_repeats)
    if 'bodies' in sections:
        clips = {}
        for count in BODY_COUNTS:
            log(f'rendering {plan.crowd_frames} frames with {count} bodies')
            clips[count] = frames.crowd_frames(count, plan.crowd_frames)
        log('core scaling with the body count')
        figures['bodies'] = core.body_scaling(clips, plan.crowd_warmup)
        log('core scaling with the body count, paced like a 30 Hz camera')
        figures['bodies_paced'] = core.body_scaling(clips, plan.crowd_warmup, idle_s=IDLE_S)
    if 'pixels' in sections:
        log('core scaling with the depth size')
        figures['pixels'] = core.pixel_scaling(paper, PIXEL_SIZES, plan.core_warmup)
    if 'ranges' in sections:
        figures['ranges'] = _ranges(plan, log)
    if 'node' in sections:
        figures['node'] = {}
        profile = transport.large_shm_profile()
        for distance in plan.share_distances:  # into the fixture cache, for the child
            frames.standing_frames(distance, node.SHARE_CAMERA, plan.share_frames)
        for name in plan.transports:
            log(f'node over DDS, {name} transport')
            figures['node'][name] = node.run_child(
                _node_arguments(plan, name == 'large_shm'),
                profile if name == 'large_shm' else None)
    if 'offline' in sections:
        log(f'offline bag correction, {plan.offline_frames} frames')
        clip = [messages.serialize_frame(frame) for frame in paper]
        figures['offline'] = offline.offline_benchmark(clip, plan.offline_frames)
    figures['elapsed_s'] = time.monotonic() - started
    return figures
