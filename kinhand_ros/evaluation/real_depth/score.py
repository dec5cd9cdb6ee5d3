"""Scores of the real-depth evaluation, from the truth, the outputs and the stream's info.

Hands: the paper's criterion (within 0.02 m of the reference hand on every axis; a sample
without output is a miss), split by the reported hand's state. Wrists: the 3D error
against the SDK wrist (mean, p95), split by the reported wrist's state. Both for the raw
tracker (the reported skeleton) and the corrector, over the frames after the warm-up.

A hand sample without a reference hand (``reference.MIN_PIXELS``) is left out of the hand
scores for the raw tracker and the corrector alike, and counted in ``excluded``; its wrist
is still scored (the SDK wrist is always there).
"""

from dataclasses import dataclass, fields
from typing import Any, Callable

import numpy as np

from kinhand_ros.core.joints import ARMS, TrackingState
from kinhand_ros.evaluation import metrics
from kinhand_ros.evaluation.outputs import OutputTable, samples
from kinhand_ros.evaluation.real_depth.source import ACTIONS
from kinhand_ros.sim.truth import SIDES, TruthArrays

STATES = {'tracked': TrackingState.TRACKED, 'inferred': TrackingState.INFERRED}


@dataclass(frozen=True)
class Rows:
    """One row per frame after the warm-up and arm, of one or more subjects.

    Attributes:
        subject, action, frame, side: where the row comes from (side 0 left, 1 right).
        hand_state, wrist_state: the reported (raw) TrackingState.
        cause: why the hand is INFERRED (``scene.CAUSE_*``).
        reference: (N, 3) the reference hand, NaN where none.
        sdk_wrist: (N, 3) the SDK wrist.
        raw_hand, raw_wrist: (N, 3) the reported joints.
        hand, wrist: (N, 3) the corrector's, NaN where it gave none.
    """

    subject: np.ndarray
    action: np.ndarray
    frame: np.ndarray
    side: np.ndarray
    hand_state: np.ndarray
    wrist_state: np.ndarray
    cause: np.ndarray
    reference: np.ndarray
    sdk_wrist: np.ndarray
    raw_hand: np.ndarray
    raw_wrist: np.ndarray
    hand: np.ndarray
    wrist: np.ndarray

    def subset(self, mask: np.ndarray) -> 'Rows':
        """Return the rows where ``mask`` holds."""
        return Rows(**{item.name: getattr(self, item.name)[mask] for item in fields(self)})

    @staticmethod
    def concatenate(parts: list['Rows']) -> 'Rows':
        """Return the rows of several subjects as one."""
        return Rows(**{item.name: np.concatenate([getattr(part, item.name) for part in parts])
                       for item in fields(Rows)})

    @property
    def has_reference(self) -> np.ndarray:
        """Return (N,) True where a reference hand exists."""
        return np.isfinite(self.reference).all(axis=1)


def rows_of(truth: TruthArrays, outputs: OutputTable, info: dict[str, np.ndarray]) -> Rows:
    """Return the scored rows of one subject's stream (the warm-up left out)."""
    flat = samples(truth, outputs)
    flat = flat.subset(~flat.warmup)
    wrist_joint = np.array([ARMS[side].wrist for side in SIDES])[flat.side]
    return Rows(subject=np.full(len(flat.frame), int(info['subject'])),
                action=info['action'][flat.frame], frame=flat.frame, side=flat.side,
                hand_state=flat.state,
                wrist_state=truth.raw_states[flat.frame, flat.body, wrist_joint],
                cause=info['cause'][flat.frame, flat.side], reference=flat.truth_hand,
                sdk_wrist=flat.truth_wrist, raw_hand=flat.raw_hand, raw_wrist=flat.raw_wrist,
                hand=flat.hand, wrist=flat.wrist)


def figures(rows: Rows) -> dict[str, Any]:
    """Return the hand and wrist figures of a set of rows."""
    scored = rows.subset(rows.has_reference)
    hands = metrics.table3(scored.raw_hand, scored.hand, scored.reference, scored.hand_state)
    wrists = {}
    for name, state in STATES.items():
        part = rows.subset(rows.wrist_state == state)
        wrists[name] = {'raw': metrics.point_error(part.raw_wrist, part.sdk_wrist),
                        'corrected': metrics.point_error(part.wrist, part.sdk_wrist)}
    excluded = {name: int(((rows.hand_state == state) & ~rows.has_reference).sum())
                for name, state in STATES.items()}
    return {'hands': hands, 'wrists': wrists, 'n_rows': int(len(rows.frame)),
            'excluded_no_reference': excluded,
            'without_output': {'hand': int(metrics.missing(rows.hand).sum()),
                               'wrist': int(metrics.missing(rows.wrist).sum())}}


def _split(rows: Rows, values: np.ndarray, name: Callable[[int], str]) -> dict[str, Any]:
    return {name(int(value)): figures(rows.subset(values == value))
            for value in np.unique(values)}


def evaluate(rows: Rows) -> dict[str, Any]:
    """Return every figure: overall, per subject, per arm, per action, per INFERRED cause."""
    result = figures(rows)
    result['by_subject'] = _split(rows, rows.subject, lambda s: f's{s}')
    result['by_arm'] = _split(rows, rows.side, lambda s: SIDES[s].value)
    result['by_subject_arm'] = {
        f's{s} {SIDES[side].value}': figures(rows.subset((rows.subject == s)
                                                         & (rows.side == side)))
        for s in np.unique(rows.subject) for side in range(len(SIDES))}
    result['by_action'] = _split(rows, rows.action, lambda a: f'{a} {ACTIONS[a - 1]}')
    result['by_cause'] = _split(rows.subset(rows.hand_state == TrackingState.INFERRED),
                                rows.cause[rows.hand_state == TrackingState.INFERRED],
                                lambda c: {1: 'in front of the torso', 2: 'drop-out'}.get(
                                    c, f'cause {c}'))
    return result


def hand_error(rows: Rows, corrected: bool = True) -> np.ndarray:
    """Return (N,) the largest per-axis hand error against the reference (inf where the
    output is missing, NaN where there is no reference)."""
    estimate = rows.hand if corrected else rows.raw_hand
    with np.errstate(invalid='ignore'):
        error = np.abs(estimate - rows.reference).max(axis=1)
    error[metrics.missing(estimate) & rows.has_reference] = np.inf
    return error


# Issue 13's targets on real depth (measured here, asserted elsewhere).
TARGETS = {'hands_tracked_pct': 90.0, 'hands_inferred_pct': 85.0,
           'inferred_wrist_mean_ratio': 0.4}


def targets(result: dict[str, Any]) -> dict[str, Any]:
    """Return the targets beside the measured figures, and the cells the corrector makes
    worse than the raw tracker (per subject and arm)."""
    hands = result['hands']['corrected']
    wrist = result['wrists']['inferred']
    ratio = wrist['corrected']['mean'] / wrist['raw']['mean'] if wrist['raw']['n'] else \
        float('nan')
    worse = []
    for cell, entry in result['by_subject_arm'].items():
        for state in ('tracked', 'inferred'):
            if entry['hands']['corrected'][state] < entry['hands']['raw'][state]:
                worse.append(f'{cell} {state} hand')
            errors = entry['wrists'][state]
            if errors['corrected']['mean'] > errors['raw']['mean']:
                worse.append(f'{cell} {state} wrist')
    return {'targets': TARGETS,
            'measured': {'hands_tracked_pct': hands['tracked'],
                         'hands_inferred_pct': hands['inferred'],
                         'inferred_wrist_mean_ratio': ratio,
                         'hand_samples_without_output': result['without_output']['hand']},
            'worse_than_raw': worse}
