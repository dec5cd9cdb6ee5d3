"""The corrector (or the pass-through) with a clock on each stage of every frame.

    KINHAND_STAGES_OUT=stages.json KINHAND_STAGES_NODE=corrector \
        python -m kinhand_ros.bench.stage_probe --ros-args ...

A benchmark tool, run by ``bench.stages`` in the node's own process. It runs the shipped
node's ``main`` unchanged, with recorders wrapped around what a frame goes through: each
input callback (with the DDS receive time rclpy hands a two-argument callback), the frame's
release by the synchronizer, ``HandCorrector.process``
and every ``Publisher.publish`` (the stamp read from the payload's header). Each record is
the monotonic time and the thread's CPU time (``time.thread_time_ns``: the node's callbacks
all run on the main thread), keyed by the frame's stamp. Cyclic garbage collections inside
a frame are recorded too. The records are written as JSON at exit. With
``KINHAND_STAGES_REPLAY_CORE`` set, the core's result of each distinct frame of the clip is
computed once and replayed afterwards: the node's own cost without the core's.
"""

import atexit
import gc
import json
import os
import sys
import time
from typing import Any, Callable, Optional

from rclpy.publisher import Publisher

from kinhand_ros.bench.messages import stamp_of
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.types import Frame, FrameResult

OUT_ENV = 'KINHAND_STAGES_OUT'
NODE_ENV = 'KINHAND_STAGES_NODE'
# Set (to anything): the corrector's core runs once per distinct frame of the clip and its
# result is replayed for the frame's later plays, so the node does all but the core's work.
REPLAY_ENV = 'KINHAND_STAGES_REPLAY_CORE'
INPUTS = ('depth', 'skeleton', 'body_index')
# stamp -> stage -> (monotonic ns, thread CPU ns); a repeated stage keeps its first time
# ('published', the last publish, keeps the last one).
RECORDS: dict[int, dict[str, tuple[int, int]]] = {}
# (generation, start ns, end ns, stamp of the frame being processed)
COLLECTIONS: list[tuple[int, int, int, int]] = []
_current: list[Optional[int]] = [None]
_gc_start = [0]


def record(stamp_ns: Optional[int], stage: str, at_ns: Optional[int] = None,
           keep_last: bool = False) -> None:
    """Record ``stage`` of the frame ``stamp_ns`` now (or at ``at_ns``, monotonic)."""
    if stamp_ns is None:
        return
    stages = RECORDS.setdefault(stamp_ns, {})
    if keep_last or stage not in stages:
        stages[stage] = (time.monotonic_ns() if at_ns is None else at_ns,
                         time.thread_time_ns())


def _input_recorder(kind: str, callback: Callable[[Any, bytes], None]) -> Callable:
    def on_input(node: Any, raw: bytes, info: dict) -> None:
        now = time.monotonic_ns()
        stamp = stamp_of(raw)
        # DDS's receive timestamp is on the system clock: moved onto the monotonic one.
        record(stamp, f'{kind}_received', now - (time.time_ns() - info['received_timestamp']))
        record(stamp, f'{kind}_callback', now)
        callback(node, raw)
    return on_input


def _around(stage: str, call: Callable,
            stamp_of_call: Callable[..., Optional[int]]) -> Callable:
    def wrapped(*args: Any, **kwargs: Any) -> Any:
        stamp = stamp_of_call(*args, **kwargs)
        record(stamp, f'{stage}_start')
        result = call(*args, **kwargs)
        record(stamp, f'{stage}_end')
        return result
    return wrapped


def _frame_recorder(process: Callable) -> Callable:
    def process_frame(node: Any, synced: Any) -> None:
        _current[0] = synced.stamp_ns
        record(synced.stamp_ns, 'complete')
        try:
            process(node, synced)
        finally:
            record(synced.stamp_ns, 'done')
            _current[0] = None
    return process_frame


def _publish_recorder(publish: Callable) -> Callable:
    def recorded_publish(publisher: Publisher, message: Any) -> None:
        publish(publisher, message)
        if isinstance(message, bytes) and publisher.topic_name.rsplit('/', 1)[-1] in (
                'hand_left', 'hand_right', 'wrist_left', 'wrist_right'):
            record(stamp_of(message), 'points', keep_last=True)
    return recorded_publish


def _replaying(process: Callable) -> Callable:
    results: dict[bytes, FrameResult] = {}

    def replayed(corrector: HandCorrector, frame: Frame) -> FrameResult:
        # A clip's frames differ in their skeletons (the person moves).
        key = b''.join(body.positions.tobytes() for body in frame.skeletons)
        if key not in results:
            results[key] = process(corrector, frame)
        return FrameResult(frame.stamp_ns, results[key].bodies, 0.0)
    return replayed


def _on_collection(phase: str, info: dict) -> None:
    if phase == 'start':
        _gc_start[0] = time.monotonic_ns()
    elif _current[0] is not None:
        COLLECTIONS.append((info['generation'], _gc_start[0], time.monotonic_ns(),
                            _current[0]))


def install(node_class: type, frame_method: str) -> None:
    """Wrap the recorders around ``node_class`` (its ``_on_<input>`` callbacks and
    ``frame_method``, called once per released frame), the core and the publishers."""
    for kind in INPUTS:
        name = f'_on_{kind}'
        setattr(node_class, name, _input_recorder(kind, getattr(node_class, name)))
    setattr(node_class, frame_method, _frame_recorder(getattr(node_class, frame_method)))
    if os.environ.get(REPLAY_ENV):
        HandCorrector.process = _replaying(HandCorrector.process)
    HandCorrector.process = _around('core', HandCorrector.process,
                                    lambda corrector, frame: frame.stamp_ns)
    Publisher.publish = _publish_recorder(Publisher.publish)
    gc.callbacks.append(_on_collection)


def write(path: str) -> None:
    """Write the records as JSON: ``frames`` (stamp -> stage -> [ns, cpu ns]) and
    ``collections``."""
    with open(path, 'w', encoding='utf-8') as out:
        json.dump({'frames': {str(stamp): stages for stamp, stages in RECORDS.items()},
                   'collections': COLLECTIONS}, out)


def main() -> int:
    """Run the node named by ``KINHAND_STAGES_NODE`` with the recorders installed."""
    if os.environ.get(NODE_ENV, 'corrector') == 'passthrough':
        from kinhand_ros.bench import passthrough as module
        install(module.PassThroughNode, '_publish_frame')
    else:
        from kinhand_ros import node as module
        install(module.CorrectorNode, '_process_one')
    atexit.register(write, os.environ[OUT_ENV])
    return module.main()


if __name__ == '__main__':
    sys.exit(main())
