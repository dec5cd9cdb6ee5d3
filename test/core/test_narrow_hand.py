"""Tests of core/narrow_hand.py: a guess borne out by a hand narrower than the window."""

import math

import numpy as np

from kinhand_ros.core.hand_centroid import HandSegment
from kinhand_ros.core.narrow_hand import guess_on_narrow_hand, hand_width_m
from kinhand_ros.core.types import Intrinsics

INTRINSICS = Intrinsics(365.0, 365.0, 256.0, 212.0, 512, 424)
DEPTH_M = 3.5
# The crop's (top, left) in the image, and the hand's column and rows in the crop.
TOP, LEFT = 190, 260
COLUMN, FIRST_ROW, LAST_ROW = 12, 10, 26


def point_at(u: float, v: float, z: float) -> np.ndarray:
    """The 3D point of image pixel (u, v) at depth z."""
    return INTRINSICS.back_project(u, v, z)


def segment(width_px: int = 1) -> HandSegment:
    """A hand hanging down at DEPTH_M, ``width_px`` columns wide."""
    rows, cols = np.meshgrid(np.arange(FIRST_ROW, LAST_ROW + 1),
                             np.arange(COLUMN, COLUMN + width_px), indexing='ij')
    rows, cols = rows.ravel().astype(np.int64), cols.ravel().astype(np.int64)
    u0, v0 = float(cols.mean()) + LEFT, float(rows.mean()) + TOP
    return HandSegment(rows, cols, np.full(rows.size, DEPTH_M), (u0, v0),
                       point_at(u0, v0, DEPTH_M))


# The arm hangs down: elbow above the wrist, above the hand, in the hand's column.
ELBOW = point_at(LEFT + COLUMN, TOP - 25, DEPTH_M)
WRIST = point_at(LEFT + COLUMN, TOP + FIRST_ROW - 2, DEPTH_M)


def guess(row: float = 18, column: float = COLUMN, behind_m: float = 0.02) -> np.ndarray:
    return point_at(LEFT + column, TOP + row, DEPTH_M + behind_m)


def test_width_is_measured_across_the_forearm_in_metres():
    pixel_m = DEPTH_M / INTRINSICS.fx
    assert math.isclose(hand_width_m(segment(1), INTRINSICS, ELBOW, WRIST), pixel_m)
    assert math.isclose(hand_width_m(segment(3), INTRINSICS, ELBOW, WRIST), 3 * pixel_m)
    # A forearm pointing at the camera has no direction across it in the image.
    assert math.isnan(hand_width_m(segment(1), INTRINSICS, WRIST * 0.95, WRIST))


def test_guess_on_a_one_pixel_hand_is_borne_out():
    assert guess_on_narrow_hand(segment(1), INTRINSICS, guess(), ELBOW, WRIST)
    # Next to the hand's pixels, and just in front of its depth (the depth noise).
    assert guess_on_narrow_hand(segment(1), INTRINSICS, guess(column=COLUMN + 1), ELBOW, WRIST)
    assert guess_on_narrow_hand(segment(1), INTRINSICS, guess(behind_m=-0.01), ELBOW, WRIST)


def test_the_reach_beside_the_hand_is_in_metres():
    # 2 cm beside the hand: 2 pixels at 3.5 m (not 3), 5 at 1.4 m (not 6).
    for depth_m, inside, outside in ((3.5, 2, 3), (1.4, 5, 6)):
        scale = depth_m / DEPTH_M
        hand = segment(1)
        hand = HandSegment(hand.rows, hand.cols, hand.depth * scale, hand.centroid,
                           hand.position * scale)
        for offset, expected in ((inside, True), (outside, False)):
            assert guess_on_narrow_hand(hand, INTRINSICS, guess(column=COLUMN + offset) * scale,
                                        ELBOW * scale, WRIST * scale) == expected


def test_guess_off_the_hand_or_at_another_depth_is_not():
    hand = segment(1)
    assert not guess_on_narrow_hand(hand, INTRINSICS, guess(column=COLUMN + 3), ELBOW, WRIST)
    assert not guess_on_narrow_hand(hand, INTRINSICS, guess(row=LAST_ROW + 4), ELBOW, WRIST)
    # More than a hand's thickness behind the hand, or well in front of it.
    assert not guess_on_narrow_hand(hand, INTRINSICS, guess(behind_m=0.06), ELBOW, WRIST)
    assert not guess_on_narrow_hand(hand, INTRINSICS, guess(behind_m=-0.03), ELBOW, WRIST)
    # Out of the wrist's reach.
    far_wrist = WRIST + [0.0, -0.25, 0.0]
    assert not guess_on_narrow_hand(hand, INTRINSICS, guess(), ELBOW + [0, -0.25, 0], far_wrist)


def test_a_hand_as_wide_as_the_window_is_left_to_the_window():
    # The window is 5 pixels wide at the guess's depth: a 5-pixel hand is not narrower.
    assert guess_on_narrow_hand(segment(4), INTRINSICS, guess(), ELBOW, WRIST)
    assert not guess_on_narrow_hand(segment(5), INTRINSICS, guess(), ELBOW, WRIST)
    # Nearer the camera the window is narrower in metres: a hand 2 cm wide is narrower than
    # it at 3.5 m (4.8 cm), not at 1.4 m (1.9 cm).
    for depth_m, narrow in ((3.5, True), (1.4, False)):
        scale = depth_m / DEPTH_M
        width_px = int(round(0.02 * INTRINSICS.fx / depth_m))
        hand = segment(width_px)
        hand = HandSegment(hand.rows, hand.cols, hand.depth * scale, hand.centroid,
                           hand.position * scale)
        assert guess_on_narrow_hand(hand, INTRINSICS, guess() * scale, ELBOW * scale,
                                    WRIST * scale) == narrow
