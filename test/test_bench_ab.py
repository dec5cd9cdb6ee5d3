"""Tests of kinhand_ros.bench.ab: two trees' cores A/B, interleaved frame by frame."""

import dataclasses
import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

import kinhand_ros
from kinhand_ros.bench import ab, frames
from kinhand_ros.bench.ab_worker import add_to_digest
from kinhand_ros.core.corrector import HandCorrector

TREE = Path(kinhand_ros.__file__).resolve().parent.parent
CELL = ('320x240', 0.8)


def test_a_tree_against_itself_is_timed_twice_with_identical_outputs():
    figures = ab.compare([TREE, TREE], [CELL], plays=2, frames=3, rounds=2)
    cell = figures['320x240@0.8']
    assert cell['identical']
    assert cell['a_ms'] > 0 and cell['b_ms'] > 0
    assert math.isfinite(cell['ratio']) and math.isfinite(figures['total_ratio'])


def test_a_tree_without_the_package_is_refused_by_name(tmp_path):
    with pytest.raises(RuntimeError, match=str(tmp_path)):
        ab.compare([tmp_path, TREE], [CELL], plays=2, frames=3, rounds=1)


def _digest(results) -> str:
    hasher = hashlib.sha1()
    for result in results:
        add_to_digest(hasher, result)
    return hasher.hexdigest()


def test_the_digest_sees_a_hand_moved_by_an_ulp_and_a_changed_reason():
    clip = frames.standing_frames(0.8, frames.CAMERA_SIZES['320x240'], n_frames=3)
    corrector = HandCorrector()
    results = [corrector.process(frame) for frame in clip]
    body = results[-1].bodies[0]
    side = sorted(body.arms)[0]
    arm = body.arms[side]
    moved = arm.hand.position.copy()
    moved[0] = np.nextafter(moved[0], np.inf)
    for hand in (dataclasses.replace(arm.hand, position=moved),
                 dataclasses.replace(arm.hand, reason=arm.hand.reason + 'x')):
        arms = {**body.arms, side: dataclasses.replace(arm, hand=hand)}
        changed = dataclasses.replace(results[-1], bodies=(dataclasses.replace(body, arms=arms),)
                                      + results[-1].bodies[1:])
        assert _digest(results[:-1] + [changed]) != _digest(results)
    assert _digest(results) == _digest(results)


def test_the_cells_default_to_the_range_grid_and_unknown_sizes_are_refused():
    assert ab._cells('') == [(size, distance) for size in frames.CAMERA_SIZES
                             for distance in frames.RANGES_M]
    assert ab._cells('512x424@1.2,320x240@4') == [('512x424', 1.2), ('320x240', 4.0)]
    with pytest.raises(ValueError, match='1024x1024'):
        ab._cells('1024x1024@1')
