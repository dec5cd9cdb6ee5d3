"""One source tree's core for ``kinhand_ros.bench.ab``: a standing clip, a frame at a time.

Run by path (``python -P ab_worker.py``) with the tree first on PYTHONPATH, so the
``kinhand_ros`` it imports is that tree's. It reads one command a line on stdin and answers
each with one line on stdout:

    load SIZE DISTANCE FRAMES PLAYS   a new corrector; the clip played PLAYS times -> frames
    step INDEX                        process frame INDEX -> its CPU seconds
    digest                            SHA-1 of every result since the last load
    where                             the tree its ``kinhand_ros`` was imported from
"""

import hashlib
import sys
import time
from pathlib import Path

import numpy as np

import kinhand_ros
from kinhand_ros.bench.frames import CAMERA_SIZES, restamped, standing_frames
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.types import FrameResult


def add_to_digest(hasher: 'hashlib._Hash', result: FrameResult) -> None:
    """Hash everything a ``FrameResult`` hands out (not its timings)."""
    hasher.update(str(result.stamp_ns).encode())
    for body in result.bodies:
        hasher.update(str(body.body_id).encode())
        for values in (body.positions, body.states, body.methods):
            hasher.update(np.ascontiguousarray(values).tobytes())
        for side in sorted(body.arms):
            arm = body.arms[side]
            for joint in (arm.wrist, arm.hand):
                hasher.update(np.ascontiguousarray(joint.position).tobytes())
                hasher.update(f'{int(joint.method)} {joint.reason}'.encode())
            hasher.update(f'{arm.swing_table_size} {arm.hand_pixel_count}'.encode())


def main() -> int:
    """Answer the parent's commands until stdin closes."""
    frames, corrector, hasher = [], None, hashlib.sha1()
    for line in sys.stdin:
        words = line.split()
        if words[0] == 'load':
            size, distance, count, plays = words[1], float(words[2]), int(words[3]), int(words[4])
            clip = standing_frames(distance, CAMERA_SIZES[size], count)
            frames = list(restamped(clip * plays, len(clip) * plays, clip[0].stamp_ns))
            corrector, hasher = HandCorrector(), hashlib.sha1()
            answer = str(len(frames))
        elif words[0] == 'step':
            frame = frames[int(words[1])]
            started = time.process_time()
            result = corrector.process(frame)
            answer = repr(time.process_time() - started)
            add_to_digest(hasher, result)
        elif words[0] == 'digest':
            answer = hasher.hexdigest()
        elif words[0] == 'where':
            answer = str(Path(kinhand_ros.__file__).resolve().parent.parent)
        else:
            answer = f'error: unknown command {words[0]!r}'
        print(answer, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
