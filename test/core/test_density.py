"""Tests of kinhand_ros.core.density: the stride, the decimated frame, and what it gives."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from kinhand_ros.core import density
from kinhand_ros.core.body_region import usable_joints
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.joints import ARMS, SPINE_JOINTS, Side, TrackingState
from kinhand_ros.core.types import BodySkeleton, Frame, Intrinsics, Method
from kinhand_ros.sim import SceneConfig, generate

KINECT = Intrinsics.kinect_v2()


def skeleton_at(depth_m: float, spine_depth_m: float = None) -> BodySkeleton:
    positions = np.zeros((25, 3))
    positions[:, 2] = depth_m
    if spine_depth_m is not None:
        positions[list(SPINE_JOINTS), 2] = spine_depth_m
    return BodySkeleton(1, positions, np.full(25, int(TrackingState.TRACKED), dtype=np.uint8))


@pytest.mark.parametrize('depth_m, stride', [
    (4.0, 1), (2.0, 1), (1.53, 1), (1.5, 2), (1.2, 2), (1.0, 3), (0.8, 3), (0.6, 5)])
def test_the_stride_is_the_largest_that_keeps_the_density(depth_m, stride):
    assert density.choose_stride(KINECT, depth_m, 120.0) == stride
    # At least the density asked, and less than twice it once decimated.
    native = KINECT.fx / depth_m
    assert stride == 1 or 120.0 <= native / stride < 240.0
    assert stride > 1 or native < 240.0


@pytest.mark.parametrize('depth_m, density_px_per_m', [
    (1.0, 0.0), (None, 120.0), (0.0, 120.0), (-1.0, 120.0), (float('nan'), 120.0),
    (float('inf'), 120.0)])
def test_off_or_without_a_depth_the_stride_is_one(depth_m, density_px_per_m):
    assert density.choose_stride(KINECT, depth_m, density_px_per_m) == 1


def test_the_stride_is_bounded_and_takes_the_smaller_focal_length():
    assert density.choose_stride(KINECT, 1e-6, 120.0) == density.MAX_STRIDE
    wide = dataclasses.replace(KINECT, fx=730.0)
    assert density.choose_stride(wide, 1.0, 120.0) == density.choose_stride(KINECT, 1.0, 120.0)


def test_the_body_depth_is_the_spine_s_else_every_usable_joint_s():
    skeleton = skeleton_at(3.0, spine_depth_m=1.0)
    usable = usable_joints(skeleton)
    assert density.body_depth_m(skeleton, usable) == pytest.approx(1.0)
    no_spine = usable.copy()
    no_spine[list(SPINE_JOINTS)] = False
    assert density.body_depth_m(skeleton, no_spine) == pytest.approx(3.0)
    assert density.body_depth_m(skeleton, np.zeros(25, dtype=bool)) is None


@pytest.mark.parametrize('stride', [1, 2, 3, 4, 7])
@pytest.mark.parametrize('width, height', [(512, 424), (320, 240), (640, 576), (5, 3)])
def test_a_point_projects_onto_the_same_pixel_of_the_decimated_image(stride, width, height):
    intrinsics = Intrinsics(365.456 * width / 512, 365.456 * width / 512, width / 2 - 1.3,
                            height / 2 + 0.7, width, height)
    decimated = density.decimate_intrinsics(intrinsics, stride)
    image = np.arange(width * height).reshape(height, width)
    assert image[::stride, ::stride].shape == (decimated.height, decimated.width)
    rng = np.random.default_rng(stride)
    points = np.column_stack([rng.uniform(-1, 1, 50), rng.uniform(-1, 1, 50),
                              rng.uniform(0.5, 5, 50)])
    full = intrinsics.project(points)
    assert np.allclose(decimated.project(points) * stride, full)
    # A decimated pixel holds the full image's pixel `stride` times its coordinates...
    rows, cols = np.mgrid[0:decimated.height, 0:decimated.width]
    assert np.array_equal(image[::stride, ::stride], image[rows * stride, cols * stride])
    # ...and back-projects to the same 3D point as that pixel does.
    z = rng.uniform(0.5, 5, rows.shape)
    assert np.allclose(decimated.back_project(cols, rows, z),
                       intrinsics.back_project(cols * stride, rows * stride, z))


def frame_of(depth: np.ndarray, body_index: np.ndarray) -> Frame:
    height, width = depth.shape
    intrinsics = Intrinsics(365.0, 365.0, width / 2, height / 2, width, height)
    return Frame(5, depth, 0.001, intrinsics, (skeleton_at(1.0),), body_index, {0: 1})


def test_the_decimated_frame_is_a_view_of_the_frame():
    depth = np.arange(424 * 512, dtype=np.uint16).reshape(424, 512)
    body_index = (np.arange(424 * 512) % 7).astype(np.uint8).reshape(424, 512)
    frame = frame_of(depth, body_index)
    assert density.decimate_frame(frame, 1) is frame
    decimated = density.decimate_frame(frame, 3)
    assert np.shares_memory(decimated.depth, depth)
    assert np.shares_memory(decimated.body_index, body_index)
    assert np.array_equal(decimated.depth, depth[::3, ::3])
    assert np.array_equal(decimated.body_index, body_index[::3, ::3])
    assert decimated.depth.shape == (decimated.intrinsics.height, decimated.intrinsics.width)
    assert (decimated.stamp_ns, decimated.depth_unit_m, decimated.skeletons,
            decimated.body_index_ids) == (5, 0.001, frame.skeletons, {0: 1})
    without_index = density.decimate_frame(dataclasses.replace(frame, body_index=None), 2)
    assert without_index.body_index is None


def test_body_frame_chooses_the_stride_from_the_body():
    frame = frame_of(np.ones((424, 512), dtype=np.uint16), None)
    near = skeleton_at(1.0)
    decimated, stride = density.body_frame(frame, near, usable_joints(near), 120.0)
    assert stride == 3 and decimated.depth.shape == (142, 171)
    for body, setting in ((near, 0.0), (skeleton_at(3.0), 120.0)):
        same, stride = density.body_frame(frame, body, usable_joints(body), setting)
        assert same is frame and stride == 1
    assert density.pixel_area(3) == 9


def test_bodies_of_a_frame_share_one_contiguous_decimation_per_stride():
    depth = np.arange(424 * 512, dtype=np.uint16).reshape(424, 512)
    body_index = (np.arange(424 * 512) % 7).astype(np.uint8).reshape(424, 512)
    frame = frame_of(depth, body_index)
    by_stride = {}
    near = skeleton_at(1.0)
    first, stride = density.body_frame(frame, near, usable_joints(near), 120.0, by_stride)
    second, _ = density.body_frame(frame, skeleton_at(0.95), usable_joints(near), 120.0,
                                   by_stride)
    assert stride == 3 and second is first and by_stride == {3: first}
    view = density.decimate_frame(frame, 3)
    for copied, viewed in ((first.depth, view.depth), (first.body_index, view.body_index)):
        assert copied.flags.c_contiguous and not np.shares_memory(copied, depth)
        assert np.array_equal(copied, viewed)
    assert first.intrinsics == view.intrinsics
    far, stride = density.body_frame(frame, skeleton_at(3.0), usable_joints(near), 120.0,
                                     by_stride)
    assert far is frame and stride == 1 and list(by_stride) == [3]


def test_the_density_setting_is_validated():
    assert CorrectorConfig(pixel_density_px_per_m=0.0).validate() is None
    assert 'pixel_density_px_per_m' in CorrectorConfig(pixel_density_px_per_m=-1.0).validate()


@pytest.fixture(scope='module')
def near_clip():
    """A person standing 1 m from the camera, both arms swinging (stride 3 at 120 px/m)."""
    scene = SceneConfig(seed=31, n_frames=90, start_distance_m=1.0, min_distance_m=1.0,
                        walking_speed_mps=0.0)
    return list(generate(scene))


def corrected_hands(clip, density_px_per_m: float) -> dict:
    corrector = HandCorrector(CorrectorConfig(pixel_density_px_per_m=density_px_per_m))
    hands = {side: [] for side in Side}
    for sim in clip:
        body = corrector.process(sim.frame).bodies[0]
        for side in Side:
            hand = body.arms[side].hand
            hands[side].append((hand.position, hand.method,
                                int(sim.frame.skeletons[0].states[ARMS[side].hand])))
    return hands


def test_a_decimated_near_body_gives_the_full_resolution_hands(near_clip):
    full, decimated = corrected_hands(near_clip, 0.0), corrected_hands(near_clip, 120.0)
    for side in Side:
        assert all(hand[1] != Method.FAILED and np.all(np.isfinite(hand[0]))
                   for hand in decimated[side])
        # TRACKED hands (the tracker's own, or moved onto the depth): nearly the same.
        # Measured: median 0.5-0.6 mm, 90th percentile 1.0-3.8 mm, largest 12-25 mm.
        tracked = np.array([np.abs(ours[0] - reference[0]).max()
                            for ours, reference in zip(decimated[side], full[side])
                            if reference[2] == TrackingState.TRACKED])
        assert tracked.size > 30
        assert np.median(tracked) <= 0.002
        assert np.percentile(tracked, 90) <= 0.006
        assert tracked.max() <= 0.04


def test_the_decimated_core_is_deterministic(near_clip):
    first, second = corrected_hands(near_clip, 120.0), corrected_hands(near_clip, 120.0)
    for side in Side:
        assert all(np.array_equal(a[0], b[0]) and a[1] == b[1]
                   for a, b in zip(first[side], second[side]))


# Run in a fresh process, so that kernels compiled by other tests cannot hide one missing:
# it prints the kernels of the core that compiled a new signature while near bodies (stride
# 3), in millimetres and metres, with and without a body index, were corrected.
_NEW_SIGNATURES_ON_DECIMATED_FRAMES = '''
import dataclasses
import numba, numpy as np
from kinhand_ros import core
from kinhand_ros.core import config, corrector
from kinhand_ros.sim import SceneConfig, generate

def signatures():
    modules = [getattr(core, name) for name in dir(core) if not name.startswith('_')]
    return {f'{module.__name__}.{name}': len(item.signatures) for module in modules
            if hasattr(module, '__dict__') for name, item in vars(module).items()
            if isinstance(item, numba.core.registry.CPUDispatcher)}

corrector.warm_up()
warm = signatures()
scene = SceneConfig(seed=31, n_frames=8, start_distance_m=0.9, min_distance_m=0.9,
                    walking_speed_mps=0.0, warmup_s=0.1)
near = corrector.HandCorrector(config.CorrectorConfig(pixel_density_px_per_m=120.0))
for sim in generate(scene):
    frame = sim.frame
    metres = frame.depth.astype(np.float32) * np.float32(0.001)
    for changes in ({}, {'body_index_ids': None}, {'body_index': None},
                    {'depth': metres, 'depth_unit_m': 1.0}):
        near.process(dataclasses.replace(frame, **changes))
print(' '.join(name for name, count in signatures().items() if count > warm.get(name, 0)))
'''


def test_no_kernel_is_compiled_for_decimated_frames_after_warm_up():
    done = subprocess.run([sys.executable, '-c', _NEW_SIGNATURES_ON_DECIMATED_FRAMES],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == '', f'compiled during frames: {done.stdout}'


@pytest.mark.parametrize('dtype', [np.uint16, np.uint8, np.float32, np.int16])
@pytest.mark.parametrize('stride', [2, 3, 4, 5, 8])
def test_decimated_copy_is_the_gather_of_every_strideth_pixel(dtype, stride):
    rng = np.random.default_rng(stride)
    image = rng.integers(0, 60000, (424, 512)).astype(dtype)
    for source in (image, image[1:, 2:], image[:, :509], np.asfortranarray(image)):
        copied = density.decimated_copy(source, stride)
        expected = np.ascontiguousarray(source[::stride, ::stride])
        assert copied.dtype == expected.dtype and copied.flags.c_contiguous
        np.testing.assert_array_equal(copied, expected)
