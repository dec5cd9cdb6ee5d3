"""Offline bag correction throughput: ``kinhand_ros.evaluation.offline.correct_bag``.

A bag of simulator frames (the paper's scene, cycled and re-stamped, with depth, body index,
camera info and skeletons) is written once; ``correct_bag`` then reads it, corrects every
frame and writes the corrected bag, and the figure is frames per second of wall time for the
whole run (reading, decoding, correcting, writing).

A process's first run also pays its start-up: the core's compiled kernels are loaded and
rosbags generates a deserializer per message type on first use (about 0.3 s here, once per
process, whatever the bag's length). A short warm-up run takes it before the timed runs, so
both timed runs measure the same thing (the per-frame cost); ``startup_s`` reports it.
"""

import tempfile
import time
from pathlib import Path
from typing import Sequence

from kinhand_ros.bench.messages import SerializedFrame, write_bag
from kinhand_ros.evaluation.offline import correct_bag

START_STAMP_NS = 1_900_000_000_000_000_000
WARMUP_FRAMES = 10


def offline_benchmark(frames: Sequence[SerializedFrame], count: int) -> dict:
    """Correct a ``count``-frame bag, with and without writing the output bag.

    Returns:
        ``frames`` (corrected), ``fps`` (with the output bag written), ``fps_no_write``
        (outputs computed only), ``core_ms_per_frame``, ``other_ms_per_frame`` (everything
        but the core, with writing), ``other_ms_per_frame_no_write``, ``startup_s`` (the
        warm-up run of ``WARMUP_FRAMES`` frames, start-up included) and ``bag_mib`` (input
        size).
    """
    with tempfile.TemporaryDirectory(prefix='kinhand_bench_') as directory:
        in_path = Path(directory) / 'in'
        write_bag(in_path, frames, count, START_STAMP_NS)
        size = sum(item.stat().st_size for item in in_path.rglob('*') if item.is_file())
        warm_path = Path(directory) / 'warm'
        write_bag(warm_path, frames, min(count, WARMUP_FRAMES), START_STAMP_NS)
        started = time.perf_counter()
        correct_bag(warm_path, Path(directory) / 'warm_out')
        startup = time.perf_counter() - started
        started = time.perf_counter()
        written = correct_bag(in_path, Path(directory) / 'out')
        elapsed = time.perf_counter() - started
        started = time.perf_counter()
        computed = correct_bag(in_path, None)
        elapsed_no_write = time.perf_counter() - started
    frames_done = max(written.frames, 1)
    return {'frames': int(written.frames), 'fps': written.frames / elapsed,
            'fps_no_write': computed.frames / elapsed_no_write,
            'core_ms_per_frame': 1e3 * written.core_time_s / frames_done,
            'other_ms_per_frame': 1e3 * (elapsed - written.core_time_s) / frames_done,
            'other_ms_per_frame_no_write': 1e3 * (elapsed_no_write - computed.core_time_s)
            / max(computed.frames, 1),
            'startup_s': startup, 'bag_mib': size / 2**20, 'problems': dict(written.problems)}
