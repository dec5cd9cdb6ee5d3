"""The accuracy targets of issue 3 on the simulator's scenes, run offline through the core.

The paper's criterion: the hand output lies within 0.02 m of the visible hand centre on
every axis; a frame without output is a miss. Samples are grouped by the tracker's state
of the hand (TRACKED, INFERRED); the warm-up, in which the swing tables are built, is not
scored. Run ``python test/test_accuracy.py`` to print the figures per scene and arm.
"""

from functools import lru_cache

import numpy as np
import pytest

from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.core.types import Method
from kinhand_ros.evaluation.metrics import accuracy_percent, paper_correct
from kinhand_ros.sim import SCENES, generate

SCENE_FRAMES = 240
TARGETS = {TrackingState.TRACKED: 97.0, TrackingState.INFERRED: 92.0}


@lru_cache(maxsize=None)
def scene_samples(name: str, n_frames: int = SCENE_FRAMES, noise_free: bool = False) -> dict:
    """Raw, corrected and true hands of every scored sample, per side.

    With ``noise_free`` the tracker's joints carry no noise (the sensor keeps its own).
    """
    corrector = HandCorrector()
    samples = {side: {'raw': [], 'corrected': [], 'truth': [], 'state': [], 'raw_wrist': [],
                      'wrist': [], 'true_wrist': [], 'wrist_state': []} for side in Side}
    scene = SCENES[name].replace(n_frames=n_frames)
    if noise_free:
        scene = scene.replace(tracker_noise=False)
    for sim in generate(scene):
        result = corrector.process(sim.frame)
        if sim.truth.warmup:
            continue
        bodies = {body.body_id: body for body in result.bodies}
        for skeleton in sim.frame.skeletons:
            truth = sim.truth.bodies[skeleton.body_id]
            for side in Side:
                hand, wrist = ARMS[side].hand, ARMS[side].wrist
                arm = bodies[skeleton.body_id].arms.get(side)
                found = arm is not None and arm.hand.method != Method.FAILED
                record = samples[side]
                record['raw'].append(skeleton.positions[hand])
                record['corrected'].append(arm.hand.position if found else np.full(3, np.nan))
                record['truth'].append(truth.hands[side].visible_centre)
                record['state'].append(int(skeleton.states[hand]))
                record['raw_wrist'].append(skeleton.positions[wrist])
                record['wrist'].append(arm.wrist.position if arm is not None
                                       else np.full(3, np.nan))
                record['true_wrist'].append(truth.joints[wrist])
                record['wrist_state'].append(int(skeleton.states[wrist]))
    return {side: {key: np.array(values) for key, values in record.items()}
            for side, record in samples.items()}


def accuracy(name: str, side: Side, state: TrackingState, which: str = 'corrected') -> float:
    """Percent of the scene's samples in ``state`` that meet the paper's criterion."""
    record = scene_samples(name)[side]
    correct = paper_correct(record[which], record['truth'])
    return accuracy_percent(correct, record['state'] == state)


# Regression floors: the accuracy measured in issue 3's third round, less a small margin
# (python test/test_accuracy.py prints the figures).
FLOORS = {
    ('paper', Side.LEFT, TrackingState.TRACKED): 96.0,       # measured 97.2
    ('paper', Side.LEFT, TrackingState.INFERRED): 88.0,      # measured 90.0
    ('paper', Side.RIGHT, TrackingState.TRACKED): 97.5,      # measured 99.2
    ('paper', Side.RIGHT, TrackingState.INFERRED): 91.5,     # measured 93.7
    ('out_of_plane', Side.LEFT, TrackingState.TRACKED): 97.0,    # measured 98.6
    ('out_of_plane', Side.LEFT, TrackingState.INFERRED): 95.0,   # measured 96.7
    ('out_of_plane', Side.RIGHT, TrackingState.TRACKED): 97.0,   # measured 98.7
    ('out_of_plane', Side.RIGHT, TrackingState.INFERRED): 92.5,  # measured 94.0
}
# Targets still missed; strict, so the marker must go the day the target is met.
NOT_MET: dict = {}


def _target_cases():
    for name in ('paper', 'out_of_plane'):
        for side in Side:
            for state in (TrackingState.TRACKED, TrackingState.INFERRED):
                reason = NOT_MET.get((name, side, state))
                marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
                yield pytest.param(name, side, state, marks=marks,
                                   id=f'{name}-{side.value}-{state.name}')


@pytest.mark.parametrize('name, side, state', list(_target_cases()))
def test_hand_accuracy_meets_the_target(name, side, state):
    record = scene_samples(name)[side]
    assert np.count_nonzero(record['state'] == state) > 0, 'the scene has no such sample'
    assert accuracy(name, side, state) >= TARGETS[state]


@pytest.mark.parametrize('name, side, state', list(FLOORS), ids=lambda value: getattr(
    value, 'name', str(value)))
def test_hand_accuracy_does_not_regress(name, side, state):
    ours = accuracy(name, side, state)
    assert ours >= accuracy(name, side, state, 'raw'), 'worse than the raw tracker'
    assert ours >= FLOORS[(name, side, state)]


@pytest.mark.parametrize('name', ['paper', 'out_of_plane'])
def test_every_scored_sample_has_an_output(name):
    for side in Side:
        assert np.all(np.isfinite(scene_samples(name)[side]['corrected']))


def inferred_wrist_errors(name: str, side: Side) -> tuple[float, float, int]:
    """Mean 3D error (m) of the raw and the corrected wrist over the scene's samples whose
    wrist the tracker reports INFERRED, and their count (a wrist without output: NaN)."""
    record = scene_samples(name)[side]
    inferred = record['wrist_state'] == TrackingState.INFERRED
    raw, ours = (np.linalg.norm(record[which][inferred] - record['true_wrist'][inferred],
                                axis=1) for which in ('raw_wrist', 'wrist'))
    return float(np.mean(raw)), float(np.mean(ours)), int(np.count_nonzero(inferred))


@pytest.mark.parametrize('name', ['paper', 'out_of_plane'])
def test_inferred_wrists_are_better_than_the_trackers(name):
    for side in Side:
        raw, ours, count = inferred_wrist_errors(name, side)
        assert count > 0, 'the scene has no INFERRED wrist'
        assert ours < raw, f'{side.value} INFERRED wrist {ours * 1e3:.1f} mm, raw {raw * 1e3:.1f}'


def test_a_noise_free_tracked_hand_is_not_made_worse():
    record = scene_samples('paper', 150, noise_free=True)
    for side in Side:
        tracked = record[side]['state'] == TrackingState.TRACKED
        assert np.count_nonzero(tracked) > 0
        raw, ours = (paper_correct(record[side][which], record[side]['truth'])
                     for which in ('raw', 'corrected'))
        assert accuracy_percent(ours, tracked) >= accuracy_percent(raw, tracked)
        raw_error, our_error = (np.linalg.norm(record[side][which] - record[side]['truth'],
                                               axis=1)[tracked]
                                for which in ('raw', 'corrected'))
        assert np.mean(our_error) <= np.mean(raw_error)
        # A regression floor: measured 4.2 mm (left) and 4.7 mm (right) against 6.0 mm raw.
        assert np.mean(our_error) <= 0.0055


def main() -> None:
    """Print the accuracy per scene, arm and state, raw tracker against corrected."""
    print(f'{"scene":14s} {"arm":6s} {"state":9s} {"n":>4s} {"raw %":>7s} {"ours %":>7s}'
          f' {"target":>7s}')
    for name in ('paper', 'out_of_plane', 'two_bodies', 'crossing'):
        for side in Side:
            states = scene_samples(name)[side]['state']
            for state in (TrackingState.TRACKED, TrackingState.INFERRED):
                count = int(np.count_nonzero(states == state))
                print(f'{name:14s} {side.value:6s} {state.name:9s} {count:4d} '
                      f'{accuracy(name, side, state, "raw"):7.1f} '
                      f'{accuracy(name, side, state):7.1f} {TARGETS[state]:7.1f}')
    print('INFERRED wrists, mean 3D error (mm), raw -> corrected (n)')
    for name in ('paper', 'out_of_plane', 'two_bodies', 'crossing'):
        figures = [inferred_wrist_errors(name, side) for side in Side]
        print(f'{name:14s} ' + '  '.join(
            f'{side.value} {raw * 1e3:.1f} -> {ours * 1e3:.1f} ({count})'
            for side, (raw, ours, count) in zip(Side, figures)))


if __name__ == '__main__':
    main()
