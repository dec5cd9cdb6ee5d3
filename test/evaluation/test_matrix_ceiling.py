"""The matrix's ceiling: a hand's pixels left at their depth, and what their mean allows."""

import numpy as np
import pytest

from kinhand_ros.core.types import Intrinsics
from kinhand_ros.evaluation import matrix, matrix_ceiling
from kinhand_ros.evaluation.matrix_ceiling import HandCeiling, hand_ceiling, summary
from kinhand_ros.sim.motion import desk_scene

INTRINSICS = Intrinsics(fx=365.456, fy=365.456, cx=254.878, cy=205.395, width=512,
                        height=424)
DEPTH_M = 3.5
ROWS = range(200, 212)
COLUMN = 240


def _column_hand():
    """A hand one pixel wide, 12 rows tall, at 3.5 m before a wall at 5.5 m."""
    mask = np.zeros((INTRINSICS.height, INTRINSICS.width), bool)
    mask[ROWS.start:ROWS.stop, COLUMN] = True
    clean = np.full(mask.shape, 5.5)
    clean[mask] = DEPTH_M
    rows = np.arange(ROWS.start, ROWS.stop)
    centre = INTRINSICS.back_project(np.full(len(rows), COLUMN), rows,
                                     np.full(len(rows), DEPTH_M)).mean(axis=0)
    return mask, clean, centre


def test_a_hand_left_at_its_depth_is_its_own_centre():
    mask, clean, centre = _column_hand()
    assert hand_ceiling(mask, clean.copy(), clean, INTRINSICS, centre) == (12, True)


def test_flown_pixels_and_holes_are_not_kept_and_one_end_pixel_misses_the_centre():
    mask, clean, centre = _column_hand()
    depth = clean.copy()
    depth[ROWS.start + 1:ROWS.stop, COLUMN] = 4.5      # all but the top row flew
    assert hand_ceiling(mask, depth, clean, INTRINSICS, centre) == (1, False)
    depth[ROWS.start, COLUMN] = 0.0                    # and the top one is a hole
    assert hand_ceiling(mask, depth, clean, INTRINSICS, centre) == (0, False)
    depth = clean.copy()
    depth[ROWS.start:ROWS.stop:2, COLUMN] += 0.019     # within the criterion: kept
    assert hand_ceiling(mask, depth, clean, INTRINSICS, centre) == (12, True)


def test_summary_counts_the_blind_hands_and_the_ceiling():
    hands = ([HandCeiling(0, 'left', 12, 1, False, False)] * 3
             + [HandCeiling(1, 'left', 12, 0, False, True)]
             + [HandCeiling(2, 'right', 12, 8, True, False)] * 6)
    line = summary('walk/x', hands)
    assert 'INFERRED  10' in line
    assert '<=1 pixel at its depth   4 (3 with the tracker off)' in line
    assert 'own pixels   6 ( 60.0%)' in line
    assert 'or raw   7 ( 70.0%)' in line
    assert '92% needs 10' in line


@pytest.fixture(scope='module')
def small_hands():
    config = desk_scene('point', n_frames=45).replace(warmup_s=0.5)
    return {flying: matrix_ceiling.cell_ceiling(
        matrix.Cell('desk_point/small', 'motion', config.replace(**changes)))
        for flying, changes in (('off', {'flying_pixels': False}),
                                ('all', {'flying_model': 'mixed', 'flying_side': 'near',
                                         'flying_share': 1.0, 'flying_width_px': 3}))}


def test_without_flying_pixels_every_hand_pixel_with_a_reading_is_kept(small_hands):
    hands = small_hands['off']
    assert hands and all(hand.kept <= hand.visible for hand in hands)
    assert sum(hand.kept for hand in hands) >= 0.85 * sum(hand.visible for hand in hands)
    assert all(hand.own_right for hand in hands if hand.visible >= 30)


def test_a_near_rim_that_always_flies_keeps_fewer_of_the_same_hands(small_hands):
    off, flown = small_hands['off'], small_hands['all']
    assert [(hand.frame, hand.side, hand.visible) for hand in off] == [
        (hand.frame, hand.side, hand.visible) for hand in flown]
    assert sum(hand.kept for hand in flown) < sum(hand.kept for hand in off)
    assert all(a.kept <= b.kept for a, b in zip(flown, off))
