"""The node's between-frames garbage collection collects what CPython would, and only then."""

import gc

import pytest

from kinhand_ros import garbage


class _Cycle:
    def __init__(self) -> None:
        self.me = self


@pytest.fixture
def thresholds():
    saved = gc.get_threshold()
    gc.collect()
    yield
    gc.set_threshold(*saved)


def _collected(action) -> list[int]:
    generations = []

    def record(phase, info):
        if phase == 'start':
            generations.append(info['generation'])
    gc.callbacks.append(record)
    try:
        action()
    finally:
        gc.callbacks.remove(record)
    return generations


def test_nothing_is_collected_while_the_young_generation_is_far_from_due(thresholds):
    gc.set_threshold(100_000, 10, 10)
    gc.collect()
    assert garbage.due_generation() == -1
    assert _collected(garbage.collect_between_frames) == []


def test_a_young_generation_half_full_is_collected_and_its_cycles_freed(thresholds):
    gc.set_threshold(100_000, 10, 10)
    gc.collect()
    cycles = [_Cycle() for _ in range(60_000)]
    del cycles
    assert garbage.due_generation() == 0
    assert _collected(garbage.collect_between_frames) == [0]
    assert gc.get_count()[0] < 1000
    assert garbage.due_generation() == -1


def test_the_middle_and_old_generations_are_collected_when_cpython_would(thresholds):
    gc.set_threshold(100_000, 2, 1)
    gc.collect()
    done = []
    for _ in range(12):
        keep = [_Cycle() for _ in range(60_000)]
        del keep
        done += _collected(garbage.collect_between_frames)
    # Young three times (each adds one to the middle count, which then exceeds 2), then
    # middle (one to the old count); again; the old count then exceeds 1 and everything is
    # collected, which resets every count.
    assert done == [0, 0, 0, 1, 0, 0, 0, 1, 2, 0, 0, 0]


def test_a_disabled_collector_is_left_alone(thresholds):
    gc.set_threshold(100_000, 10, 10)
    keep = [_Cycle() for _ in range(60_000)]
    gc.disable()
    try:
        assert _collected(garbage.collect_between_frames) == []
    finally:
        gc.enable()
    del keep
