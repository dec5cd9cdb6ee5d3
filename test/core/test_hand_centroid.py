"""Tests of kinhand_ros.core.hand_centroid: eq. 11-12, depth, back-projection, the wrist cut."""

import numpy as np
import pytest

from kinhand_ros.core import hand_centroid as hc
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.hand_cut import HandCut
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


AXIS = np.array([1.0, 0.0, 0.0])
WRIST = np.array([0.0, 0.0, 1.0])


def search(kernel_m: float = 0.02) -> hc.HandSearch:
    return hc.HandSearch(WRIST, AXIS, 0.2, 0.1, kernel_m)


def test_find_hand_keeps_only_pixels_beyond_the_wrist():
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.015)
    segment = hc.find_hand(depth, mask, (0, 0), INTRINSICS, search(),
                           [np.array([0.05, 0.01, 1.0])])
    x = (np.arange(INTRINSICS.width) - INTRINSICS.cx) / INTRINSICS.fx
    expected_mask = mask & (x > 0)
    x0, y0, count = hc.binary_centroid(expected_mask)
    assert segment.count == count
    assert segment.centroid == pytest.approx((x0, y0))
    np.testing.assert_allclose(segment.position, INTRINSICS.back_project(x0, y0, 1.0))


def test_find_hand_leaves_out_a_thigh_beside_the_hand_and_the_body_behind_it():
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.015)
    # A thigh on one side only, 3 cm beside the hand's edge, at nearly the same depth.
    thigh, thigh_mask = render_plane_bar(1.01, -0.2, 0.2, 0.09)
    thigh_mask &= (np.arange(INTRINSICS.height)[:, None] - INTRINSICS.cy) / INTRINSICS.fy > 0.045
    body = np.full_like(depth, 1.3)
    depth = np.where(mask, depth, np.where(thigh_mask, thigh, body))
    segment = hc.find_hand(depth, depth > 0, (0, 0), INTRINSICS, search(),
                           [np.array([0.05, 0.01, 1.0])])
    assert segment.count > 0
    assert np.all(segment.depth == pytest.approx(1.0))
    assert segment.position[1] == pytest.approx(0.0, abs=0.003)
    assert segment.position[0] == pytest.approx(0.06, abs=0.003)


def test_find_hand_takes_the_guess_that_ends_on_the_most_pixels():
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.015)
    stray = (np.abs(np.arange(INTRINSICS.height) - 110)[:, None] < 2) & (
        np.abs(np.arange(INTRINSICS.width) - 120)[None, :] < 2)
    depth = np.where(stray, np.float32(1.0), depth)
    far_guess = INTRINSICS.back_project(120, 110, 1.0)
    segment = hc.find_hand(depth, depth > 0, (0, 0), INTRINSICS, search(),
                           [far_guess, np.array([0.05, 0.0, 1.0])])
    assert segment.position[1] == pytest.approx(0.0, abs=0.003)
    # Region B alone leads there too.
    front = render_plane_bar(1.0, 0.0, 0.12, 0.015)[1]
    alone = hc.find_hand(depth, depth > 0, (0, 0), INTRINSICS, search(), [far_guess], front)
    np.testing.assert_allclose(alone.position, segment.position)


def test_find_hand_with_nothing_beyond_the_wrist_is_empty():
    depth, mask = render_plane_bar(1.0, -0.2, -0.05, 0.03)
    segment = hc.find_hand(depth, mask, (0, 0), INTRINSICS, search(),
                           [np.array([0.05, 0.0, 1.0])])
    assert segment.count == 0
    assert np.all(np.isnan(segment.position))


def test_an_excluded_thigh_touching_the_hand_does_not_pull_its_centroid():
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.015)
    thigh, thigh_mask = render_plane_bar(1.0, -0.2, 0.2, 0.1)
    depth = np.where(mask | thigh_mask, np.float32(1.0), np.float32(0.0))
    below = (np.arange(INTRINSICS.height)[:, None] - INTRINSICS.cy) / INTRINSICS.fy > 0.015
    depth[~mask & ~(thigh_mask & below)] = 0.0
    guess = [np.array([0.05, 0.0, 1.0])]
    drifted = hc.find_hand(depth, depth > 0, (0, 0), INTRINSICS, search(), guess)
    assert drifted.position[1] > 0.004     # without the capsule the thigh pulls it down
    thigh_capsule = hc.Capsule(np.array([-0.2, 0.06, 1.0]), np.array([0.2, 0.06, 1.0]), 0.044)
    excluded = hc.HandSearch(WRIST, AXIS, 0.2, 0.1, 0.02, (thigh_capsule,))
    segment = hc.find_hand(depth, depth > 0, (0, 0), INTRINSICS, excluded, guess)
    assert segment.position[1] == pytest.approx(0.0, abs=0.003)
    assert segment.position[0] == pytest.approx(0.06, abs=0.003)


def test_the_hand_grows_from_its_core_to_its_width_but_not_onto_the_body_behind():
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.035)       # a hand seen flat
    body = np.float32(1.04)
    depth = np.where(mask, depth, body)
    guess = [np.array([0.05, 0.01, 1.0])]
    core = hc.find_hand(depth, depth > 0, (0, 0), INTRINSICS, search(), guess)
    grown_search = hc.HandSearch(WRIST, AXIS, 0.2, 0.1, 0.02, grow_radius_m=0.045,
                                 grow_depth_m=0.03)
    grown = hc.find_hand(depth, depth > 0, (0, 0), INTRINSICS, grown_search, guess)
    x = (np.arange(INTRINSICS.width) - INTRINSICS.cx) / INTRINSICS.fx
    hand = mask & (x > 0)
    assert core.count < np.count_nonzero(hand)
    assert grown.count == np.count_nonzero(hand)
    assert np.all(grown.depth == pytest.approx(1.0))
    x0, y0, _ = hc.binary_centroid(hand)
    assert grown.centroid == pytest.approx((x0, y0))


def test_the_cut_beyond_the_wrist_leaves_out_the_forearm_end():
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.015)
    cut = hc.HandSearch(WRIST, AXIS, 0.2, 0.1, 0.02, cut_m=0.02)
    segment = hc.find_hand(depth, mask, (0, 0), INTRINSICS, cut, [np.array([0.05, 0.0, 1.0])])
    x = (np.arange(INTRINSICS.width) - INTRINSICS.cx) / INTRINSICS.fx
    assert segment.count == np.count_nonzero(mask & (x > 0.02))


def test_find_hand_with_a_forearm_pointing_away_from_the_camera():
    # The same bar seen along a forearm pointing into the image (mostly +z) still segments.
    depth, mask = render_plane_bar(1.0, -0.2, 0.12, 0.015)
    axis = np.array([0.6, 0.0, 0.8])
    segment = hc.find_hand(depth, mask, (0, 0), INTRINSICS,
                           hc.HandSearch(np.array([0.0, 0.0, 0.9]), axis, 0.3, 0.1, 0.03),
                           [np.array([0.05, 0.0, 1.0])])
    assert segment.count > 0
    assert np.all(np.isfinite(segment.position))


def test_flying_pixels_at_the_hands_edge_count_for_the_centroid_but_a_surface_behind_does_not():
    depth, hand_bar = render_plane_bar(1.0, -0.2, 0.12, 0.015)
    v, u = np.mgrid[0:INTRINSICS.height, 0:INTRINSICS.width]
    x = (u - INTRINSICS.cx) / INTRINSICS.fx
    y = (v - INTRINSICS.cy) / INTRINSICS.fy
    hand = hand_bar & (x > 0)
    # A thigh 10 cm behind the hand, below it; the wall farther back.
    thigh = ~hand_bar & (x > 0) & (x < 0.12) & (y > 0.015) & (y < 0.06)
    depth = np.where(thigh, np.float32(1.1), depth)
    depth = np.where(depth > 0, depth, np.float32(2.0))
    # The upper edge of the hand's outer half mixes hand and wall: flying pixels.
    top = np.nonzero(hand.any(axis=1))[0].min()
    flying = hand & (v == top) & (x > 0.06)
    # The mix differs from pixel to pixel.
    depth = np.where(flying, np.where(u % 2 == 0, 1.3, 1.6).astype(np.float32), depth)
    candidates = hand_bar | thigh
    guess = [np.array([0.05, 0.0, 1.0])]
    found = {}
    for recover in (False, True):
        hand_search = hc.HandSearch(WRIST, AXIS, 0.2, 0.1, 0.02, grow_radius_m=0.045,
                                    grow_depth_m=0.03, recover_flying=recover)
        found[recover] = hc.find_hand(depth, candidates, (0, 0), INTRINSICS, hand_search, guess)
    x0, y0, count = hc.binary_centroid(hand)
    assert found[False].count == count - np.count_nonzero(flying)
    assert found[False].centroid != pytest.approx((x0, y0))
    assert found[True].count == count
    assert found[True].centroid == pytest.approx((x0, y0))
    # The depth is the hand's own, not the flying pixels'.
    np.testing.assert_allclose(found[True].position, INTRINSICS.back_project(x0, y0, 1.0))


def reference_arm_hand(arm: 'hc.ArmHand', mask, depth, raw, origin, intrinsics, threshold_m):
    """``find_arm_hand`` the long way: the crop, region B and ``find_hand_in`` step by step."""
    from kinhand_ros.core.arm_segmentation import arm_region
    settings = arm.settings
    length, crop_radius, fractions = settings[0], settings[7], settings[8:]
    reach = np.array([arm.wrist, arm.wrist + length * arm.axis] + list(arm.starts))
    seeds_3d = arm.elbow + fractions[:, None] * (arm.kinematic_hand - arm.elbow)
    points = np.concatenate([arm.kinematic_hand[None], reach, seeds_3d])
    if not (points[:, 2] > 0.1).all():
        return None
    pixels = np.stack([intrinsics.fx * points[:, 0] / points[:, 2] + intrinsics.cx,
                       intrinsics.fy * points[:, 1] / points[:, 2] + intrinsics.cy], axis=1)
    if not (0 <= pixels[0, 0] < intrinsics.width and 0 <= pixels[0, 1] < intrinsics.height):
        return None
    radius = crop_radius * intrinsics.fx / float(reach[:, 2].min())
    low = pixels[1:1 + len(reach)].min(axis=0) - radius
    high = pixels[1:1 + len(reach)].max(axis=0) + radius
    left = max(int(np.floor(max(low[0], -1.0))) - origin[1], 0)
    right = min(int(np.ceil(min(high[0], intrinsics.width + 1.0))) + 1 - origin[1], mask.shape[1])
    top = max(int(np.floor(max(low[1], -1.0))) - origin[0], 0)
    bottom = min(int(np.ceil(min(high[1], intrinsics.height + 1.0))) + 1 - origin[0],
                 mask.shape[0])
    if bottom <= top or right <= left:
        return None
    crop = (slice(top, bottom), slice(left, right))
    offset = (origin[0] + top, origin[1] + left)
    front = None
    if threshold_m is not None:
        seeds = np.rint(pixels[1 + len(reach):, ::-1]).astype(np.int64) - offset
        front = arm_region(mask[crop] & (depth[crop] < threshold_m), seeds)
    search = hc.HandSearch(arm.wrist, arm.axis, length, settings[1], settings[2],
                           EXCLUDED, settings[3], settings[4], settings[5], bool(settings[6]))
    return hc.find_hand_in(hc.HandQuery(raw[crop], mask[crop], offset, search,
                                        list(arm.starts), front), intrinsics)


# A thigh capsule across part of the arm bar's end.
EXCLUDED = (hc.Capsule(np.array([0.28, -0.2, 1.9]), np.array([0.28, -0.05, 1.9]), 0.015),)


def test_find_arm_hand_equals_the_crop_region_b_and_find_hand_in_step_by_step():
    rng = np.random.default_rng(12)
    intrinsics = Intrinsics(fx=365.0, fy=365.0, cx=100.0, cy=80.0, width=200, height=160)
    # A body region: a torso plane at 2.1 m and an arm bar in front of it, with holes.
    depth = np.zeros((120, 150), dtype=np.float32)
    depth[10:110, 30:90] = 2.1
    depth[40:52, 60:140] = rng.uniform(1.85, 1.95, (12, 80))
    depth[rng.random(depth.shape) < 0.05] = 0.0
    mask = depth > 0
    raw = depth + rng.normal(0.0, 0.003, depth.shape).astype(np.float32) * mask
    origin = (15, 20)
    settings = hc.search_settings(0.19, 0.08, 0.025, 0.01, 0.04, 0.03, True, 0.0875,
                                  np.linspace(0.35, 1.0, 8))
    table = hc.capsule_table(EXCLUDED)
    found = 0
    for trial in range(150):
        # The arm bar spans x -0.1..0.31 m, y -0.13..-0.07 m at 1.9 m.
        elbow = np.array([0.0, -0.1, 1.9]) + rng.normal(0, 0.02, 3)
        axis = np.array([1.0, 0.0, 0.0]) + rng.normal(0, 0.2, 3)
        axis /= np.linalg.norm(axis)
        wrist = elbow + 0.2 * axis
        kinematic_hand = wrist + 0.08 * axis + rng.normal(0, 0.01, 3)
        if trial % 10 == 0:
            kinematic_hand = kinematic_hand + np.array([5.0, 0.0, 0.0])  # out of the image
        starts = kinematic_hand[None] + rng.normal(0, 0.02, (1 + trial % 2, 3))
        arm = hc.ArmHand(elbow, wrist, axis, kinematic_hand, starts, table, settings)
        threshold = None if trial % 3 == 0 else 2.0 + (trial % 5) * 0.01
        want = reference_arm_hand(arm, mask, depth, raw, origin, intrinsics, threshold)
        got = hc.find_arm_hand(arm, mask, depth, raw, origin, intrinsics, threshold)
        assert (got is None) == (want is None), trial
        if got is None:
            continue
        found += got.count > 0
        for name in ('rows', 'cols', 'depth', 'position'):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name),
                                          err_msg=f'{name}, trial {trial}')
        np.testing.assert_array_equal(got.centroid, want.centroid)
    assert found > 50


def _segment_at(position, count=30):
    return hc.HandSegment(np.zeros(count, np.int64), np.zeros(count, np.int64),
                          np.ones(count), (0.0, 0.0), np.asarray(position, np.float64))


@pytest.mark.parametrize('segment, beside_end, reason', [
    (_segment_at([0.0, 0.0, 1.5], count=3), None, 'hand_too_few_pixels'),
    (_segment_at([np.nan, 0.0, 1.5]), None, 'hand_no_depth'),
    (_segment_at([0.4, 0.0, 1.5]), None, 'hand_correction_too_large'),
    (_segment_at([0.1, 0.0, 1.5]), [0.1, 0.16, 1.5], 'hand_off_the_arm_end'),
    (_segment_at([0.1, 0.0, 1.5]), [0.1, 0.14, 1.5], ''),
    (_segment_at([0.1, 0.0, 1.5]), None, ''),
])
def test_segment_problem_names_why_a_segment_is_not_used(segment, beside_end, reason):
    kinematic_hand = np.array([0.0, 0.0, 1.5])
    end = None if beside_end is None else HandCut(np.array(beside_end), 40, 0.1)
    assert hc.segment_problem(segment, kinematic_hand, CorrectorConfig(), end) == reason
