"""The paper's accuracy figures and ours, from plain arrays (pure numpy).

Conventions: an estimate is an (N, 3) array of positions in metres, NaN where the system
gave no output (which counts as a miss, never as skipped); ``states`` is the raw
tracker's (N,) TrackingState of the hand in that sample.

- ``paper_correct``: the paper's criterion, within 0.02 m of the visible hand centre on
  every axis.
- ``table2``: mean and standard deviation of the |Y| and |Z| error, TRACKED and INFERRED.
- ``table3``: accuracy by the paper's criterion, TRACKED and INFERRED, raw against
  corrected.
- ``point_error``: 3D error summary (used for the wrist).
"""

from typing import Optional

import numpy as np

from kinhand_ros.core.joints import TrackingState

TOLERANCE_M = 0.02
AXES = {'X': 0, 'Y': 1, 'Z': 2}
STATE_NAMES = {'tracked': TrackingState.TRACKED, 'inferred': TrackingState.INFERRED}

# Guo et al. 2020, Tables 2 and 3 (Table 2: |error| of the method against the Kinect).
PAPER_TABLE2 = {
    'Y': {'tracked': {'mean': 0.019972, 'std': 0.013735},
          'inferred': {'mean': 0.068673, 'std': 0.018651}},
    'Z': {'tracked': {'mean': 0.127192, 'std': 0.087531},
          'inferred': {'mean': 0.270013, 'std': 0.052107}},
}
PAPER_TABLE3 = {'kinect': {'tracked': 91.23, 'inferred': 58.06},
                'paper_method': {'tracked': 92.21, 'inferred': 76.89}}


def _positions(array: np.ndarray) -> np.ndarray:
    array = np.asarray(array, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f'positions must be (N, 3), got {array.shape}')
    return array


def missing(estimate: np.ndarray) -> np.ndarray:
    """Return (N,) True where the estimate has no (finite) output."""
    return ~np.isfinite(_positions(estimate)).all(axis=1)


def axis_errors(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Return (N, 3) absolute per-axis errors, NaN rows where the estimate is missing."""
    estimate, truth = _positions(estimate), _positions(truth)
    if estimate.shape != truth.shape:
        raise ValueError(f'shapes differ: {estimate.shape} and {truth.shape}')
    errors = np.abs(estimate - truth)
    errors[missing(estimate)] = np.nan
    return errors


def paper_correct(estimate: np.ndarray, truth: np.ndarray,
                  tolerance_m: float = TOLERANCE_M) -> np.ndarray:
    """Return (N,) True where the estimate is within ``tolerance_m`` on every axis.

    A missing estimate is never correct.
    """
    errors = axis_errors(estimate, truth)
    with np.errstate(invalid='ignore'):
        return np.all(errors <= tolerance_m, axis=1) & ~np.isnan(errors).any(axis=1)


def accuracy_percent(correct: np.ndarray, mask: Optional[np.ndarray] = None) -> float:
    """Return the share of True in ``correct[mask]`` in percent (NaN when empty)."""
    correct = np.asarray(correct, bool)
    if mask is not None:
        correct = correct[np.asarray(mask, bool)]
    return float(100.0 * correct.mean()) if correct.size else float('nan')


def _summary(values: np.ndarray) -> dict[str, float]:
    values = values[np.isfinite(values)]
    if not values.size:
        return {'mean': float('nan'), 'std': float('nan'), 'n': 0}
    return {'mean': float(values.mean()), 'std': float(values.std()), 'n': int(values.size)}


def table2(estimate: np.ndarray, truth: np.ndarray, states: np.ndarray) -> dict:
    """Mean and standard deviation of the |Y| and |Z| errors, TRACKED and INFERRED.

    Missing estimates are left out of the means (they are counted in ``missing``).

    Returns:
        ``{'Y': {'tracked': {'mean', 'std', 'n', 'missing'}, 'inferred': ...}, 'Z': ...}``.
    """
    errors = axis_errors(estimate, truth)
    states = np.asarray(states)
    absent = missing(estimate)
    result: dict = {}
    for axis in ('Y', 'Z'):
        result[axis] = {}
        for name, state in STATE_NAMES.items():
            mask = states == state
            entry = _summary(errors[mask, AXES[axis]])
            entry['missing'] = int(absent[mask].sum())
            result[axis][name] = entry
    return result


def accuracy_by_state(estimate: np.ndarray, truth: np.ndarray, states: np.ndarray,
                      tolerance_m: float = TOLERANCE_M) -> dict:
    """Accuracy (percent, paper's criterion) for TRACKED, INFERRED and all samples."""
    correct = paper_correct(estimate, truth, tolerance_m)
    states = np.asarray(states)
    result = {name: accuracy_percent(correct, states == state)
              for name, state in STATE_NAMES.items()}
    result['all'] = accuracy_percent(correct)
    result.update({f'n_{name}': int((states == state).sum())
                   for name, state in STATE_NAMES.items()})
    result['missing'] = int(missing(estimate).sum())
    return result


def table3(raw: np.ndarray, corrected: np.ndarray, truth: np.ndarray, states: np.ndarray,
           tolerance_m: float = TOLERANCE_M) -> dict:
    """The paper's Table 3: accuracy TRACKED and INFERRED, raw tracker against corrected."""
    return {'raw': accuracy_by_state(raw, truth, states, tolerance_m),
            'corrected': accuracy_by_state(corrected, truth, states, tolerance_m)}


def point_error(estimate: np.ndarray, truth: np.ndarray) -> dict:
    """Summary of the 3D distance error: mean, median, p95, max, n and missing."""
    estimate, truth = _positions(estimate), _positions(truth)
    distance = np.linalg.norm(estimate - truth, axis=1)
    present = distance[np.isfinite(distance)]
    n_missing = int(missing(estimate).sum())
    if not present.size:
        return {'mean': float('nan'), 'median': float('nan'), 'p95': float('nan'),
                'max': float('nan'), 'n': 0, 'missing': n_missing}
    return {'mean': float(present.mean()), 'median': float(np.median(present)),
            'p95': float(np.percentile(present, 95)), 'max': float(present.max()),
            'n': int(present.size), 'missing': n_missing}


def latency_summary(latency_s: np.ndarray) -> dict:
    """Summary of latencies in milliseconds (NaN entries = no output, not counted)."""
    values = np.asarray(latency_s, dtype=np.float64)
    values = values[np.isfinite(values)] * 1000.0
    if not values.size:
        return {'mean_ms': float('nan'), 'p50_ms': float('nan'), 'p95_ms': float('nan'),
                'max_ms': float('nan'), 'n': 0}
    return {'mean_ms': float(values.mean()), 'p50_ms': float(np.median(values)),
            'p95_ms': float(np.percentile(values, 95)), 'max_ms': float(values.max()),
            'n': int(values.size)}
