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
    samples = {side: {'raw': [], 'corrected': [], 'truth': [], 'state': []} for side in Side}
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
                hand = ARMS[side].hand
                arm = bodies[skeleton.body_id].arms.get(side)
                corrected = (arm.hand.position if arm is not None
                             and arm.hand.method != Method.FAILED else np.full(3, np.nan))
                record = samples[side]
                record['raw'].append(skeleton.positions[hand])
                record['corrected'].append(corrected)
                record['truth'].append(truth.hands[side].visible_centre)
                record['state'].append(int(skeleton.states[hand]))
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


if __name__ == '__main__':
    main()
