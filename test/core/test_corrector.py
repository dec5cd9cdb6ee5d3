"""Tests of kinhand_ros.core.corrector: the API, robustness and per-body state."""

import dataclasses

import numpy as np
import pytest

from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import BodySkeleton, Intrinsics, Method
from kinhand_ros.sim import SCENES, generate


# Hands measured on the depth image, or TRACKED hands the depth confirmed (or refined).
DEPTH_METHODS = (Method.DEPTH_CENTROID, Method.PASSED_THROUGH, Method.DEPTH_REFINED)


@pytest.fixture(scope='module')
def frames():
    config = SCENES['two_bodies'].replace(n_frames=24)
    return [sim.frame for sim in generate(config)]


def assert_sane(result):
    for body in result.bodies:
        assert body.positions.shape == (25, 3)
        for side in Side:
            arm = body.arms[side]
            for estimate in (arm.wrist, arm.hand):
                assert estimate.method in set(Method)
                if estimate.method != Method.FAILED:
                    assert np.all(np.isfinite(estimate.position))
        assert np.all(np.isfinite(body.positions[np.isfinite(body.positions).all(axis=1)]))


def test_every_body_and_arm_gets_a_finite_output(frames):
    corrector = HandCorrector()
    for frame in frames:
        result = corrector.process(frame)
        assert len(result.bodies) == len(frame.skeletons)
        assert_sane(result)
        for body in result.bodies:
            for side in Side:
                assert body.arms[side].hand.method != Method.FAILED
                assert body.arms[side].wrist.method != Method.FAILED
    sizes = corrector.table_sizes()
    assert {side for _, side in sizes} == {Side.LEFT, Side.RIGHT}
    assert all(size > 0 for size in sizes.values())
    assert set(corrector.timings()) == {'region', 'split', 'arms', 'total'}


def test_hand_is_found_in_the_depth_image(frames):
    corrector = HandCorrector()
    methods = [arm.hand.method for frame in frames
               for body in corrector.process(frame).bodies for arm in body.arms.values()]
    depth_based = sum(m in DEPTH_METHODS for m in methods)
    assert depth_based >= 0.7 * len(methods)  # a regression floor; measured 76%


def test_a_tracked_hand_that_agrees_with_the_depth_is_passed_through(frames):
    corrector = HandCorrector()
    frame = frames[3]
    arm = corrector.process(frame).bodies[0].arms[Side.LEFT]
    assert arm.hand.method in (Method.DEPTH_CENTROID, Method.PASSED_THROUGH)
    skeleton = frame.skeletons[0]
    positions = skeleton.positions.copy()
    positions[ARMS[Side.LEFT].hand] = arm.hand.position + 0.005
    states = skeleton.states.copy()
    states[ARMS[Side.LEFT].hand] = TrackingState.TRACKED
    agreeing = dataclasses.replace(frame, skeletons=(BodySkeleton(skeleton.body_id, positions,
                                                                  states),))
    again = HandCorrector().process(agreeing).bodies[0]
    assert again.arms[Side.LEFT].hand.method == Method.PASSED_THROUGH
    np.testing.assert_array_equal(again.positions[ARMS[Side.LEFT].hand],
                                  positions[ARMS[Side.LEFT].hand])


def test_metres_and_millimetres_give_the_same_hands(frames):
    frame = frames[5]
    metres = np.where(frame.depth > 0, frame.depth * 0.001, np.nan).astype(np.float32)
    as_metres = dataclasses.replace(frame, depth=metres, depth_unit_m=1.0)
    millimetre_result = HandCorrector().process(frame)
    metre_result = HandCorrector().process(as_metres)
    for a, b in zip(millimetre_result.bodies, metre_result.bodies):
        for side in Side:
            np.testing.assert_allclose(a.arms[side].hand.position, b.arms[side].hand.position,
                                       atol=1e-3)


def test_without_a_body_index_the_depth_band_still_finds_the_hands(frames):
    corrector = HandCorrector()
    found = 0
    total = 0
    for frame in frames:
        result = corrector.process(dataclasses.replace(frame, body_index=None,
                                                       body_index_ids=None))
        assert_sane(result)
        for body in result.bodies:
            for arm in body.arms.values():
                total += 1
                found += arm.hand.method in DEPTH_METHODS
    assert found >= 0.7 * total


@pytest.mark.parametrize('change', [
    {'depth': np.zeros((10, 10), dtype=np.uint16)},
    {'intrinsics': Intrinsics(0.0, 1.0, 0.0, 0.0, 512, 424)},
    {'depth_unit_m': float('nan')},
    {'body_index': np.zeros((3, 3), dtype=np.uint8)},
])
def test_bad_frames_are_passed_on_without_a_crash(frames, change):
    frame = dataclasses.replace(frames[0], **change)
    result = HandCorrector().process(frame)
    assert_sane(result)
    for body in result.bodies:
        for arm in body.arms.values():
            assert arm.hand.method in (Method.TRACKER_FALLBACK, Method.FAILED)
            assert arm.hand.reason


def test_empty_and_noisy_depth_never_gives_nan(frames):
    frame = frames[0]
    rng = np.random.default_rng(0)
    for depth in (np.zeros_like(frame.depth),
                  rng.integers(0, 8000, frame.depth.shape).astype(np.uint16)):
        result = HandCorrector().process(dataclasses.replace(frame, depth=depth))
        assert_sane(result)
        for body in result.bodies:
            for arm in body.arms.values():
                assert arm.hand.method != Method.FAILED


def test_a_missing_elbow_falls_back_to_the_tracker_and_nan_joints_fail_cleanly(frames):
    frame = frames[0]
    skeleton = frame.skeletons[0]
    positions = skeleton.positions.copy()
    positions[ARMS[Side.RIGHT].elbow] = np.nan
    broken = BodySkeleton(skeleton.body_id, positions, skeleton.states.copy())
    result = HandCorrector().process(dataclasses.replace(frame, skeletons=(broken,)))
    body = result.bodies[0]
    assert body.arms[Side.RIGHT].hand.method == Method.TRACKER_FALLBACK
    assert body.arms[Side.RIGHT].hand.reason == 'no_elbow'
    assert body.arms[Side.LEFT].hand.method != Method.TRACKER_FALLBACK
    nothing = BodySkeleton(7, np.full((25, 3), np.nan), np.zeros(25, dtype=np.uint8))
    result = HandCorrector().process(dataclasses.replace(frame, skeletons=(nothing,)))
    assert_sane(result)
    assert all(arm.hand.method == Method.FAILED for arm in result.bodies[0].arms.values())


def test_more_than_six_bodies_are_passed_through(frames):
    frame = frames[0]
    skeletons = tuple(BodySkeleton(100 + k, s.positions, s.states)
                      for k in range(4) for s in frame.skeletons)
    result = HandCorrector().process(dataclasses.replace(frame, skeletons=skeletons))
    assert len(result.bodies) == 8
    for body in result.bodies[6:]:
        assert body.arms[Side.LEFT].hand.reason == 'too_many_bodies'
    assert_sane(result)


def test_each_body_has_its_own_state_and_lost_bodies_are_forgotten(frames):
    corrector = HandCorrector(CorrectorConfig(body_timeout_s=0.2))
    for frame in frames[:12]:
        corrector.process(frame)
    ids = {skeleton.body_id for skeleton in frames[0].skeletons}
    assert {body_id for body_id, _ in corrector.table_sizes()} == ids
    first = frames[0].skeletons[0].body_id
    later = frames[12]
    only_second = dataclasses.replace(
        later, stamp_ns=later.stamp_ns + 10**9,
        skeletons=tuple(s for s in later.skeletons if s.body_id != first))
    corrector.process(only_second)
    assert first not in {body_id for body_id, _ in corrector.table_sizes()}


def test_state_round_trips_through_a_plain_dict(frames):
    corrector = HandCorrector()
    for frame in frames[:15]:
        corrector.process(frame)
    state = corrector.save_state()
    restored = HandCorrector()
    restored.load_state(state)
    assert restored.table_sizes() == corrector.table_sizes()
    restored.reset()
    assert restored.table_sizes() == {}
    restored.load_state({'version': 99})
    assert restored.table_sizes() == {}


def test_set_config_applies_on_the_next_frame_and_rejects_bad_values(frames):
    corrector = HandCorrector()
    with pytest.raises(ValueError):
        corrector.set_config(CorrectorConfig(median_kernel=4))
    with pytest.raises(ValueError):
        HandCorrector(CorrectorConfig(hand_radius_m=-1.0))
    corrector.set_config(CorrectorConfig(min_hand_pixels=10000))
    assert corrector.config.min_hand_pixels == CorrectorConfig().min_hand_pixels
    result = corrector.process(frames[2])
    assert corrector.config.min_hand_pixels == 10000
    for body in result.bodies:
        for arm in body.arms.values():
            if arm.hand.method == Method.KINEMATICS:
                assert arm.hand.reason == 'hand_too_few_pixels'
            assert arm.hand.method != Method.DEPTH_CENTROID


def test_a_tracked_hand_behind_the_visible_surface_is_moved_by_the_learned_offset(frames):
    """The tracker's hand joint sits inside the hand; once the steady offset to the depth
    centroid is learned, an agreeing TRACKED hand is moved onto the visible surface."""
    measuring = HandCorrector(CorrectorConfig(agree_tolerance_m=0.0, tracker_trust_m=1.0))
    inset = np.array([0.0, 0.0, 0.008])
    hand = ARMS[Side.LEFT].hand
    corrector = HandCorrector()
    outputs = []
    for frame in frames[:16]:
        skeleton = frame.skeletons[0]
        found = measuring.process(dataclasses.replace(frame, skeletons=(skeleton,)))
        arm = found.bodies[0].arms[Side.LEFT]
        if arm.hand.method != Method.DEPTH_CENTROID:
            continue
        positions = skeleton.positions.copy()
        positions[hand] = arm.hand.position + inset
        states = skeleton.states.copy()
        states[hand] = TrackingState.TRACKED
        moved = BodySkeleton(skeleton.body_id, positions, states)
        result = corrector.process(dataclasses.replace(frame, skeletons=(moved,)))
        outputs.append((result.bodies[0].arms[Side.LEFT].hand, arm.hand.position))
    assert len(outputs) >= 10
    late = outputs[CorrectorConfig().forearm_min_samples + 1:]
    refined = [(estimate, truth) for estimate, truth in late
               if estimate.method == Method.DEPTH_REFINED]
    assert len(refined) >= 0.8 * len(late)
    for estimate, truth in refined:
        assert estimate.reason == 'tracker_offset'
        assert np.linalg.norm(estimate.position - truth) < 0.004


def test_a_lone_stale_frame_learns_nothing_but_a_restart_starts_over(frames):
    corrector = HandCorrector()
    for frame in frames[:12]:
        corrector.process(frame)
    sizes = corrector.table_sizes()
    state = corrector.save_state()
    stale = dataclasses.replace(frames[3], stamp_ns=frames[11].stamp_ns - 5 * 10**9)
    result = corrector.process(stale)
    assert_sane(result)
    assert corrector.table_sizes() == sizes
    assert corrector.save_state() == state
    # Time that stays back (a restarted bag) is a new recording: the third frame in a row
    # starts over as a fresh corrector would.
    corrector.process(frames[12])
    back = [dataclasses.replace(frame, stamp_ns=frame.stamp_ns - 5 * 10**9)
            for frame in frames[:3]]
    for frame in back:
        corrector.process(frame)
    fresh = HandCorrector()
    fresh.process(back[2])
    assert corrector.table_sizes() == fresh.table_sizes()
    assert sum(fresh.table_sizes().values()) < sum(sizes.values())


def test_the_remembered_bodies_are_bounded_and_the_newest_are_kept(frames):
    from kinhand_ros.core.corrector import MAX_REMEMBERED_BODIES
    corrector = HandCorrector()
    frame = frames[0]
    body = frame.skeletons[0]
    for index in range(MAX_REMEMBERED_BODIES + 5):
        churned = BodySkeleton(500 + index, body.positions, body.states)
        corrector.process(dataclasses.replace(frame, skeletons=(churned,)))
    remembered = {body_id for body_id, _ in corrector.table_sizes()}
    assert len(remembered) == MAX_REMEMBERED_BODIES
    assert remembered == set(range(505, 505 + MAX_REMEMBERED_BODIES))


# Run in a fresh process, so that kernels compiled by other tests cannot hide one missing.
_NO_COMPILE_AFTER_WARM_UP = '''
import dataclasses, importlib, pkgutil, sys
import numba, numpy as np
import kinhand_ros.core
from kinhand_ros.core import arm_segmentation, corrector
from kinhand_ros.core.body_region import Roi, extract_body_region
from kinhand_ros.sim import SCENES, generate

corrector.warm_up()
modules = [importlib.import_module(f'kinhand_ros.core.{info.name}')
           for info in pkgutil.iter_modules(kinhand_ros.core.__path__)]
kernels = {f'{module.__name__}.{name}': item for module in modules
           for name, item in vars(module).items() if isinstance(item, numba.core.registry.CPUDispatcher)}
before = {name: len(kernel.signatures) for name, kernel in kernels.items()}
frames = [sim.frame for sim in generate(SCENES['two_bodies'].replace(n_frames=8))]
frame = frames[-1]
skeleton = frame.skeletons[0]
height, width = frame.depth.shape
for depth in (frame.depth, frame.depth.astype(np.float32) * np.float32(0.001)):
    unit = 0.001 if depth.dtype == np.uint16 else 1.0
    # The whole image (contiguous crops) and a part of it (strided crops).
    for roi in (Roi(0, 0, height, width), Roi(10, 20, height - 10, width - 20)):
        for index_value in (None, frame.body_index_ids and next(iter(frame.body_index_ids))):
            region = extract_body_region(depth, unit, skeleton, frame.intrinsics, roi, 5, 0.4,
                                         frame.body_index, index_value)
            box = region.box
            arm_segmentation.split_arm_depth(region.depth, region.mask, 4, 3, 0.03, 0.02, 0.06,
                                             (box.top, box.left, box.bottom, box.right))
corrected = corrector.HandCorrector()
for item in frames:
    corrected.process(item)
    corrected.process(dataclasses.replace(item, body_index_ids=None))
grown = sorted(name for name, kernel in kernels.items() if len(kernel.signatures) > before[name])
print(' '.join(grown))
sys.exit(1 if grown else 0)
'''


def test_no_kernel_is_compiled_after_warm_up():
    import subprocess
    import sys
    done = subprocess.run([sys.executable, '-c', _NO_COMPILE_AFTER_WARM_UP],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f'compiled during frames: {done.stdout}{done.stderr[-2000:]}'
