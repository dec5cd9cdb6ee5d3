"""Property-based fuzzing of the array boundary: bad frames straight into ``HandCorrector``.

The core is fed simulated frames broken in every way issue 7 lists at its level: all-zero,
NaN and inf depth, depth of the wrong size or none at all, a zero K, a bad depth unit,
negative/NaN/inf joints, every joint NOT_TRACKED, frames without skeletons, body_id churn,
duplicate and out-of-order stamps. The properties: ``process`` never raises, every output
that is not FAILED is finite, a FAILED one is never published by accident (its position is
NaN and its method says so), the remembered state stays bounded, and good frames after the
bad ones are corrected exactly as if the bad ones had never come.
"""

import copy
import dataclasses
import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.joints import JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.types import BodySkeleton, Frame, FrameResult, Intrinsics, Method
from kinhand_ros.sim import SCENES, generate

FUZZ = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
# Frames 40-51 of the scene come after the fully TRACKED warm-up, so both the swing table
# and the INFERRED paths are exercised.
N_FRAMES = 60
GOOD = slice(40, 52)
# However the stamps and ids behave, the corrector must not remember more bodies than this.
MAX_REMEMBERED_BODIES = 64
PERIOD_NS = 33_333_333


@functools.lru_cache(maxsize=1)
def scene() -> tuple[Frame, ...]:
    return tuple(sim.frame for sim in generate(SCENES['paper'].replace(n_frames=N_FRAMES)))


def good_frames() -> tuple[Frame, ...]:
    return scene()[GOOD]


def assert_result_is_safe(frame: Frame, result: FrameResult) -> None:
    """Every non-FAILED estimate is finite; FAILED ones carry NaN; one result per skeleton."""
    assert isinstance(result, FrameResult) and result.stamp_ns == frame.stamp_ns
    assert len(result.bodies) == len(frame.skeletons)
    for body, skeleton in zip(result.bodies, frame.skeletons):
        assert body.body_id == skeleton.body_id
        methods = np.asarray(body.methods)
        assert methods.shape == (JOINT_COUNT,) and set(methods.tolist()) <= set(Method)
        finite_in = np.all(np.isfinite(skeleton.positions), axis=1)
        assert np.all(np.isfinite(np.asarray(body.positions)[finite_in]))
        for arm in body.arms.values():
            for estimate in (arm.wrist, arm.hand):
                if estimate.method == Method.FAILED:
                    assert not np.all(np.isfinite(estimate.position)) and estimate.reason
                else:
                    assert np.all(np.isfinite(estimate.position)), (estimate, arm.side)
            assert arm.swing_table_size >= 0 and arm.hand_pixel_count >= 0


def run_safely(corrector: HandCorrector, frame: Frame) -> FrameResult:
    result = corrector.process(frame)
    assert_result_is_safe(frame, result)
    return result


def body_count(corrector: HandCorrector) -> int:
    return len({body_id for body_id, _ in corrector.table_sizes()})


# Breaking a frame.

coordinate = st.one_of(st.floats(-3.0, 6.0), st.floats(allow_nan=True, allow_infinity=True),
                       st.sampled_from([0.0, -0.0, 1e-300, -1e300, 1e300, 0.1, 0.1000001]))


@st.composite
def broken_skeletons(draw, base: BodySkeleton) -> BodySkeleton:
    """The body with some joints (or all) NaN, inf, negative, huge, or its states scrambled."""
    positions = base.positions.copy()
    states = base.states.copy()
    kind = draw(st.sampled_from(('joints', 'all_nan', 'not_tracked', 'states', 'behind')))
    if kind == 'joints':
        for joint in draw(st.lists(st.integers(0, JOINT_COUNT - 1), min_size=1, max_size=8)):
            positions[joint] = [draw(coordinate) for _ in range(3)]
    elif kind == 'all_nan':
        positions[:] = np.nan
    elif kind == 'not_tracked':
        states[:] = TrackingState.NOT_TRACKED
    elif kind == 'states':
        states = np.array(draw(st.lists(st.integers(0, 255), min_size=JOINT_COUNT,
                                        max_size=JOINT_COUNT)), dtype=np.uint8)
    else:
        positions[:, 2] *= -1.0
    body_id = draw(st.one_of(st.just(base.body_id), st.integers(0, 2 ** 64 - 1)))
    return BodySkeleton(body_id, positions, states)


@st.composite
def broken_depths(draw, frame: Frame) -> dict:
    """Changes to a frame's depth, unit, intrinsics or body index."""
    kind = draw(st.sampled_from(('zero', 'float_nan', 'float_inf', 'float_huge', 'wrong_size',
                                 'empty', 'one_d', 'zero_k', 'nan_k', 'unit', 'index_size',
                                 'index_noise', 'index_ids', 'none')))
    depth = frame.depth
    metres = depth.astype(np.float32) * np.float32(frame.depth_unit_m)
    if kind == 'zero':
        return {'depth': np.zeros_like(depth)}
    if kind in ('float_nan', 'float_inf', 'float_huge'):
        value = {'float_nan': np.nan, 'float_inf': draw(st.sampled_from([np.inf, -np.inf])),
                 'float_huge': draw(st.sampled_from([3e38, -1.0, 1e-38]))}[kind]
        rows = draw(st.integers(0, depth.shape[0] - 1))
        metres[rows:rows + draw(st.integers(1, 300))] = value
        return {'depth': metres, 'depth_unit_m': 1.0}
    if kind == 'wrong_size':
        return {'depth': depth[:draw(st.integers(1, depth.shape[0] - 1))]}
    if kind == 'empty':
        return {'depth': np.zeros((0, 0), np.uint16)}
    if kind == 'one_d':
        return {'depth': depth.ravel()}
    if kind == 'zero_k':
        return {'intrinsics': Intrinsics(0.0, 0.0, 0.0, 0.0, 512, 424)}
    if kind == 'nan_k':
        return {'intrinsics': dataclasses.replace(frame.intrinsics, fx=float('nan'))}
    if kind == 'unit':
        return {'depth_unit_m': draw(st.sampled_from([0.0, -0.001, float('nan'),
                                                      float('inf')]))}
    if kind == 'index_size':
        return {'body_index': frame.body_index[:, :100]}
    if kind == 'index_noise':
        seed = draw(st.integers(0, 2 ** 32 - 1))
        noise = np.random.default_rng(seed).integers(0, 256, frame.body_index.shape)
        return {'body_index': noise.astype(np.uint8)}
    if kind == 'index_ids':
        return {'body_index_ids': {0: 12345, 7: frame.skeletons[0].body_id}}
    return {'body_index': None, 'body_index_ids': None}


@st.composite
def broken_frames(draw) -> Frame:
    frames = scene()
    frame = frames[draw(st.integers(0, N_FRAMES - 1))]
    changes = draw(broken_depths(frame)) if draw(st.booleans()) else {}
    skeletons = frame.skeletons
    if draw(st.booleans()):
        skeletons = tuple(draw(broken_skeletons(body)) for body in skeletons)
    if draw(st.integers(0, 5)) == 0:
        skeletons = ()
    stamp = frame.stamp_ns + draw(st.sampled_from([0, -PERIOD_NS, -3_000_000_000,
                                                   PERIOD_NS, 10 ** 12]))
    return dataclasses.replace(frame, stamp_ns=stamp, skeletons=skeletons, **changes)


@FUZZ
@given(st.lists(broken_frames(), min_size=1, max_size=6))
def test_broken_frames_never_raise_and_never_give_a_non_finite_output(frames):
    corrector = HandCorrector()
    for frame in frames:
        run_safely(corrector, frame)
    # And a good frame afterwards is still corrected.
    good = good_frames()[0]
    result = run_safely(corrector, dataclasses.replace(
        good, stamp_ns=max(f.stamp_ns for f in frames) + PERIOD_NS))
    assert all(arm.wrist.method != Method.FAILED for arm in result.bodies[0].arms.values())


# Good frames after bad ones.

def unusable_frame_changes(good: Frame) -> list[dict]:
    """Changes that make a frame unusable as a whole (the core must pass it on untouched)."""
    zero_k = Intrinsics(0.0, 0.0, 0.0, 0.0, 512, 424)
    return [{'intrinsics': zero_k},
            {'intrinsics': dataclasses.replace(good.intrinsics, fx=float('nan'))},
            {'depth': good.depth[:200]}, {'depth': np.zeros((0, 0), np.uint16)},
            {'depth': good.depth.ravel()}, {'depth_unit_m': 0.0},
            {'depth_unit_m': float('nan')}, {'body_index': good.body_index[:, :100]}]


@st.composite
def harmless_bad_frames(draw, good: Frame, previous_stamp_ns: int) -> Frame:
    """A bad frame that carries nothing about the good body, stamped out of order or as a dup.

    It either cannot be used at all (broken depth, K, unit or body index), holds no usable
    joint of the good body (NaN or NOT_TRACKED), or belongs to another body (id churn).
    """
    kind = draw(st.sampled_from(('frame', 'no_joints', 'churn', 'no_skeleton')))
    changes: dict = {}
    skeletons = good.skeletons
    base = good.skeletons[0]
    if kind == 'frame':
        changes = draw(st.sampled_from(unusable_frame_changes(good)))
    elif kind == 'no_joints':
        positions = base.positions.copy()
        states = base.states.copy()
        if draw(st.booleans()):
            positions[:] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
        else:
            states[:] = TrackingState.NOT_TRACKED
        skeletons = (BodySkeleton(base.body_id, positions, states),)
    elif kind == 'churn':
        skeletons = (BodySkeleton(draw(st.integers(0, 2 ** 63).filter(
            lambda i: i != base.body_id)), base.positions.copy(), base.states.copy()),)
        if draw(st.booleans()):
            changes = {'depth': np.zeros_like(good.depth)}
    else:
        skeletons = ()
    stamp = previous_stamp_ns + draw(st.sampled_from([0, -PERIOD_NS, -10 * PERIOD_NS,
                                                      PERIOD_NS // 2]))
    return dataclasses.replace(good, stamp_ns=stamp, skeletons=skeletons, **changes)


@functools.lru_cache(maxsize=1)
def reference_results() -> tuple[FrameResult, ...]:
    corrector = warmed_corrector()
    return tuple(corrector.process(frame) for frame in good_frames())


@functools.lru_cache(maxsize=1)
def _warmed() -> HandCorrector:
    corrector = HandCorrector()
    for frame in scene()[:GOOD.start]:
        corrector.process(frame)
    return corrector


def warmed_corrector() -> HandCorrector:
    """A corrector that has seen the frames before the good ones (a private copy)."""
    return copy.deepcopy(_warmed())


def assert_same_results(got: FrameResult, want: FrameResult) -> None:
    assert got.stamp_ns == want.stamp_ns
    for body_got, body_want in zip(got.bodies, want.bodies, strict=True):
        np.testing.assert_array_equal(body_got.positions, body_want.positions)
        np.testing.assert_array_equal(body_got.methods, body_want.methods)
        for side, arm in body_want.arms.items():
            assert body_got.arms[side].swing_table_size == arm.swing_table_size


@FUZZ
@given(st.data())
def test_good_frames_after_bad_ones_are_corrected_as_if_the_bad_ones_never_came(data):
    corrector = warmed_corrector()
    previous = scene()[GOOD.start - 1].stamp_ns
    inserted = 0
    for frame, want in zip(good_frames(), reference_results()):
        for _ in range(data.draw(st.integers(0, 2), label='bad frames here')):
            run_safely(corrector, data.draw(harmless_bad_frames(frame, previous)))
            inserted += 1
        assert_same_results(run_safely(corrector, frame), want)
        previous = frame.stamp_ns


def test_a_lone_stale_frame_does_not_wipe_the_swing_tables():
    """A late frame from seconds ago (a bag cut, a stuck driver buffer) is not a restart."""
    corrector = warmed_corrector()
    frames, want = good_frames(), reference_results()
    sizes = corrector.table_sizes()
    stale = dataclasses.replace(frames[0], stamp_ns=frames[0].stamp_ns - 5_000_000_000)
    run_safely(corrector, stale)
    assert corrector.table_sizes() == sizes, 'one stale frame reset the tables'
    for frame, expected in zip(frames, want):
        assert_same_results(run_safely(corrector, frame), expected)


def test_time_going_back_for_good_starts_over():
    """A bag that restarts (time goes back and stays back) is a new recording: start cold."""
    corrector = warmed_corrector()
    fresh = HandCorrector()
    for frame in scene()[:5]:
        run_safely(corrector, frame)
        run_safely(fresh, frame)
    warm = warmed_corrector().table_sizes()
    assert sum(warm.values()) > sum(fresh.table_sizes().values())
    for key, size in corrector.table_sizes().items():
        assert size <= fresh.table_sizes().get(key, 0), 'the old recording\'s table was kept'


# Bounded state.

@pytest.mark.parametrize('stamp_step_ns', [PERIOD_NS, 0])
def test_body_id_churn_keeps_the_remembered_bodies_bounded(stamp_step_ns):
    """A new body_id every frame (a tracker that re-ids, or a fuzzer) must not grow memory.

    With advancing stamps the bodies time out; with a stuck clock (duplicate stamps) they
    never do, so the number of remembered bodies needs a bound of its own.
    """
    corrector = HandCorrector()
    frame = good_frames()[0]
    body = frame.skeletons[0]
    for index in range(300):
        churned = BodySkeleton(10_000 + index, body.positions, body.states)
        run_safely(corrector, dataclasses.replace(
            frame, stamp_ns=frame.stamp_ns + index * stamp_step_ns, skeletons=(churned,)))
        assert body_count(corrector) <= MAX_REMEMBERED_BODIES, index
    # The newest body is among the remembered ones.
    assert any(body_id == 10_299 for body_id, _ in corrector.table_sizes())


def test_many_bodies_in_one_frame_are_bounded_by_max_bodies():
    corrector = HandCorrector()
    frame = good_frames()[0]
    body = frame.skeletons[0]
    crowd = tuple(BodySkeleton(index, body.positions, body.states) for index in range(40))
    result = run_safely(corrector, dataclasses.replace(frame, skeletons=crowd))
    corrected = [body for body in result.bodies
                 if body.arms[Side.LEFT].wrist.reason != 'too_many_bodies']
    assert len(corrected) == corrector.config.max_bodies
    assert body_count(corrector) <= corrector.config.max_bodies
