"""Tests of kinhand_ros.core.hand_centroid: eq. 11-12, depth, back-projection, the wrist cut."""

import numpy as np
import pytest

from kinhand_ros.core import hand_centroid as hc
from kinhand_ros.core.types import Intrinsics

INTRINSICS = Intrinsics(fx=400.0, fy=400.0, cx=100.0, cy=80.0, width=200, height=160)


def test_binary_centroid_of_a_rectangle_and_an_l_shape():
    mask = np.zeros((20, 30), dtype=bool)
    mask[4:10, 6:16] = True                 # rows 4..9, columns 6..15
    x0, y0, count = hc.binary_centroid(mask)
    assert (x0, y0, count) == (10.5, 6.5, 60)
    mask[:] = False
    mask[0, 0:3] = True                      # (0,0) (1,0) (2,0)
    mask[1, 0] = True                        # (0,1)
    x0, y0, count = hc.binary_centroid(mask.astype(np.uint8))
    assert (x0, y0, count) == (0.75, 0.25, 4)
    assert hc.binary_centroid(np.zeros((3, 3), dtype=bool)) is None


def test_robust_depth_ignores_flying_pixels_and_holes():
    depths = np.array([1.50, 1.51, 1.49, 1.50, 1.50, 2.4, 1.9, 0.0, np.nan])
    assert hc.robust_depth(depths) == pytest.approx(1.50, abs=1e-9)
    assert hc.robust_depth(np.array([0.0, np.nan])) is None


def test_centroid_back_projects_exactly():
    rows = np.array([10, 10, 12, 12])
    cols = np.array([20, 24, 20, 24])
    point = hc.centroid_position(rows, cols, np.full(4, 2.0), (30, 40), INTRINSICS)
    # u0 = 22 + 40 = 62, v0 = 11 + 30 = 41; x = (62 - 100) * 2 / 400, y = (41 - 80) * 2 / 400.
    np.testing.assert_allclose(point, [-0.19, -0.195, 2.0])
    assert hc.centroid_position(rows[:0], cols[:0], np.zeros(0), (0, 0), INTRINSICS) is None


def render_plane_bar(depth_m: float, x_from: float, x_to: float, half_height: float):
    """A horizontal bar (forearm then hand) at constant depth, image of INTRINSICS."""
    v, u = np.mgrid[0:INTRINSICS.height, 0:INTRINSICS.width]
    x = (u - INTRINSICS.cx) * depth_m / INTRINSICS.fx
    y = (v - INTRINSICS.cy) * depth_m / INTRINSICS.fy
    mask = (x >= x_from) & (x <= x_to) & (np.abs(y) <= half_height)
    return np.where(mask, depth_m, 0.0).astype(np.float32), mask


def test_segment_hand_keeps_only_pixels_beyond_the_wrist():
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.03)
    wrist = np.array([0.0, 0.0, 1.0])
    segment = hc.segment_hand(depth, mask, (0, 0), INTRINSICS, wrist, np.array([1.0, 0, 0]),
                              expected=None, hand_length_m=0.2, hand_radius_m=0.1,
                              hand_depth_m=0.05,
                              refine_radius_m=0.3)
    expected_mask = mask & ((np.arange(INTRINSICS.width) - INTRINSICS.cx) / INTRINSICS.fx > 0)
    x0, y0, count = hc.binary_centroid(expected_mask)
    assert segment.count == count
    assert segment.centroid == pytest.approx((x0, y0))
    np.testing.assert_allclose(segment.position, INTRINSICS.back_project(x0, y0, 1.0))
    assert segment.position[0] == pytest.approx(0.06, abs=0.003)


def test_segment_hand_drops_the_body_behind_the_hand():
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.03)
    body = np.zeros_like(depth)
    body[:, :] = 1.25
    depth = np.where(mask, depth, body)
    segment = hc.segment_hand(depth, depth > 0, (0, 0), INTRINSICS, np.array([0.0, 0, 1.0]),
                              np.array([1.0, 0, 0]), None, 0.2, 0.3, 0.06, 0.3)
    assert np.all(segment.depth == pytest.approx(1.0))
    assert segment.position[2] == pytest.approx(1.0)


def test_segment_hand_around_the_expected_hand_drops_a_leg_in_front():
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.03)
    leg, leg_mask = render_plane_bar(0.85, 0.03, 0.2, 0.01)
    depth = np.where(leg_mask, leg, depth)   # a nearer surface across the hand's middle
    segment = hc.segment_hand(depth, depth > 0, (0, 0), INTRINSICS, np.array([0.0, 0, 1.0]),
                              np.array([1.0, 0, 0]), np.array([0.06, 0.0, 1.0]), 0.2, 0.3,
                              0.06, 0.3)
    assert segment.count > 0
    assert np.all(segment.depth == pytest.approx(1.0))
    front = hc.segment_hand(depth, depth > 0, (0, 0), INTRINSICS, np.array([0.0, 0, 1.0]),
                            np.array([1.0, 0, 0]), None, 0.2, 0.3, 0.06, 0.3)
    assert np.any(front.depth == pytest.approx(0.85))


def test_segment_hand_with_nothing_beyond_the_wrist_is_empty():
    depth, mask = render_plane_bar(1.0, -0.2, -0.05, 0.03)
    segment = hc.segment_hand(depth, mask, (0, 0), INTRINSICS, np.array([0.0, 0, 1.0]),
                              np.array([1.0, 0, 0]), None, 0.2, 0.1, 0.05, 0.1)
    assert segment.count == 0
    assert np.all(np.isnan(segment.position))
