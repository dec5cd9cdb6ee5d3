"""The evaluation report: the paper's tables beside ours, a JSON of every figure, a plot.

It takes collected outputs as arrays (``OutputTable`` beside the scene's ``TruthArrays``),
so the DDS replay and the offline path share it.
"""

import json
import math
import pathlib
from typing import Any, Optional

import numpy as np

from kinhand_ros.core.joints import ARMS, TrackingState
from kinhand_ros.evaluation import metrics
from kinhand_ros.evaluation.outputs import OutputTable, Samples, samples
from kinhand_ros.sim.truth import SIDES, TruthArrays

PLOT_FILE = 'report.png'
JSON_FILE = 'report.json'


def evaluate(truth: TruthArrays, outputs: OutputTable,
             latency_s: Optional[np.ndarray] = None) -> dict[str, Any]:
    """Compute every figure of the report.

    Args:
        truth: the scene's truth and raw tracker output.
        outputs: the corrector's outputs.
        latency_s: latencies measured outside the table (e.g. by a DDS replay); by
            default the table's own.

    Returns:
        A JSON-ready dict (NaN where a figure has no samples).
    """
    rows = samples(truth, outputs)
    figures: dict[str, Any] = {'scene': truth.config.to_dict(), 'n_frames': truth.n_frames,
                               'n_samples': int(len(rows.frame))}
    figures.update(_figures(rows))
    figures['excluding_warmup'] = _figures(rows.subset(~rows.warmup))
    figures['by_side'] = {side.value: _figures(rows.subset(rows.side == s))['table3']
                          for s, side in enumerate(SIDES)}
    hand_missing = ~np.isfinite(rows.hand).all(axis=1)
    figures['frames_without_output'] = {
        'samples': int(hand_missing.sum()),
        'frames': int(len(np.unique(rows.frame[hand_missing]))),
        'unmatched_outputs': int(outputs.unmatched)}
    figures['latency'] = metrics.latency_summary(rows.latency_s if latency_s is None
                                                 else np.asarray(latency_s, np.float64))
    figures['paper'] = {'table2': metrics.PAPER_TABLE2, 'table3': metrics.PAPER_TABLE3}
    return figures


def _figures(rows: Samples) -> dict[str, Any]:
    return {
        'table2': {'raw': metrics.table2(rows.raw_hand, rows.truth_hand, rows.state),
                   'corrected': metrics.table2(rows.hand, rows.truth_hand, rows.state)},
        'table3': metrics.table3(rows.raw_hand, rows.hand, rows.truth_hand, rows.state),
        'hand_error': {'raw': metrics.point_error(rows.raw_hand, rows.truth_hand),
                       'corrected': metrics.point_error(rows.hand, rows.truth_hand)},
        'wrist_error': {'raw': metrics.point_error(rows.raw_wrist, rows.truth_wrist),
                        'corrected': metrics.point_error(rows.wrist, rows.truth_wrist)},
    }


def _number(value: float, digits: int = 4) -> str:
    return 'n/a' if value is None or not math.isfinite(value) else f'{value:.{digits}f}'


def format_tables(figures: dict[str, Any], label: str = 'kinhand_ros') -> str:
    """Return the report as text: Tables 2 and 3 beside the paper's, wrist, latency, misses."""
    lines = []
    t2 = figures['table2']
    lines.append('Table 2  |error| of the hand joint against the visible hand centre (m), '
                 'mean +- std')
    lines.append(f'{"axis":4} {"state":9} {"raw tracker":>17} {label:>17} '
                 f'{"paper (vs Kinect)":>19}')
    for axis in ('Y', 'Z'):
        for state in ('tracked', 'inferred'):
            cells = []
            for source in (t2['raw'], t2['corrected'], metrics.PAPER_TABLE2):
                entry = source[axis][state]
                cells.append(f'{_number(entry["mean"])} +- {_number(entry["std"])}')
            lines.append(f'{axis:4} {state.upper():9} {cells[0]:>17} {cells[1]:>17} '
                         f'{cells[2]:>19}')
    t3 = figures['table3']
    lines.append('')
    lines.append('Table 3  accuracy within 0.02 m of the visible hand centre on every axis (%)')
    lines.append(f'{"method":22} {"TRACKED":>8} {"INFERRED":>9} {"all":>7}')
    for name, values in (('Kinect (paper)', metrics.PAPER_TABLE3['kinect']),
                         ("paper's method (paper)", metrics.PAPER_TABLE3['paper_method'])):
        lines.append(f'{name:22} {values["tracked"]:8.2f} {values["inferred"]:9.2f} '
                     f'{"":>7}')
    for name, values in (('raw tracker', t3['raw']), (label, t3['corrected'])):
        lines.append(f'{name:22} {_number(values["tracked"], 2):>8} '
                     f'{_number(values["inferred"], 2):>9} {_number(values["all"], 2):>7}')
    lines.append(f'{"samples":22} {t3["raw"]["n_tracked"]:8d} {t3["raw"]["n_inferred"]:9d}')
    lines.append('')
    for joint in ('hand', 'wrist'):
        errors = figures[f'{joint}_error']
        lines.append(f'{joint.capitalize()} 3D error (m)  mean / median / p95')
        for name, entry in (('raw tracker', errors['raw']), (label, errors['corrected'])):
            lines.append(f'  {name:20} {_number(entry["mean"])} / {_number(entry["median"])} / '
                         f'{_number(entry["p95"])}')
    latency = figures['latency']
    lines.append(f'Latency (ms)  mean {_number(latency["mean_ms"], 2)}  p50 '
                 f'{_number(latency["p50_ms"], 2)}  p95 {_number(latency["p95_ms"], 2)}  max '
                 f'{_number(latency["max_ms"], 2)}')
    misses = figures['frames_without_output']
    lines.append(f'Without output (counted as misses): {misses["samples"]} of '
                 f'{figures["n_samples"]} hand samples, in {misses["frames"]} of '
                 f'{figures["n_frames"]} frames')
    return '\n'.join(lines)


def _json_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(key): _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_json(figures: dict[str, Any], path: pathlib.Path) -> None:
    """Write the figures as JSON (NaN becomes null)."""
    pathlib.Path(path).write_text(json.dumps(_json_ready(figures), indent=2, sort_keys=True)
                                  + '\n')


def _spans(mask: np.ndarray) -> list[tuple[int, int]]:
    """Return the [start, end) runs of True in a 1D mask."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.diff(padded)
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]))


def _shade(ax: Any, truth: TruthArrays, body: int, state: np.ndarray) -> None:
    """Shade the warm-up, the INFERRED frames and the frames without the body."""
    shading = ((truth.warmup, 'tab:green', 0.12),
               (truth.reported[:, body] & (state == TrackingState.INFERRED), 'tab:orange', 0.25),
               (~truth.reported[:, body] | (state == TrackingState.NOT_TRACKED), 'grey', 0.3))
    for mask, colour, alpha in shading:
        for start, end in _spans(mask):
            ax.axvspan(start - 0.5, end - 0.5, color=colour, alpha=alpha, lw=0)


def plot(truth: TruthArrays, outputs: OutputTable, path: pathlib.Path,
         bodies: Optional[list[int]] = None, label: str = 'kinhand_ros') -> pathlib.Path:
    """Save a PNG: per frame, Z and Y of raw, corrected and true hand, states shaded.

    Each hand gets three panels: Z, Y, and the paper's error (the largest per-axis error
    against the visible hand centre) with the 0.02 m threshold.

    Args:
        truth: the scene's truth.
        outputs: the corrector's outputs.
        path: the PNG to write.
        bodies: body columns to plot; default the body reported in the most frames.
        label: the corrected series' name.

    Returns:
        ``path``.
    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot

    if bodies is None:
        bodies = [int(np.argmax(truth.reported.sum(axis=0)))]
    hands = [(b, s) for b in bodies for s in range(len(SIDES))]
    figure, axes = pyplot.subplots(3 * len(hands), 1, figsize=(11, 2.1 * 3 * len(hands)),
                                   sharex=True, squeeze=False)
    for row, (body, s) in enumerate(hands):
        side = SIDES[s]
        hand_joint = ARMS[side].hand
        state = np.where(truth.reported[:, body], truth.raw_states[:, body, hand_joint], 0)
        raw = np.where(truth.reported[:, body, None], truth.raw_positions[:, body, hand_joint],
                       np.nan)
        series = ((truth.hand_centre[:, body, s], 'black', 1.6, 'truth (visible hand centre)'),
                  (raw, 'tab:red', 1.0, 'raw tracker'),
                  (outputs.hand[:, body, s], 'tab:blue', 1.0, label))
        _plot_hand(axes[3 * row:3 * row + 3, 0], truth, body, s, state, series, row == 0)
    axes[-1, 0].set_xlabel(f'frame ({truth.config.fps:g} Hz)')
    body_ids = ', '.join(str(int(truth.body_ids[b])) for b in bodies)
    figure.suptitle(f'Hand position per frame (body {body_ids}); optical frame, y down; '
                    'dashed: the paper\'s 0.02 m')
    figure.tight_layout()
    figure.savefig(path, dpi=80)
    pyplot.close(figure)
    return pathlib.Path(path)


def _plot_hand(axes: np.ndarray, truth: TruthArrays, body: int, s: int, state: np.ndarray,
               series: tuple, legend: bool) -> None:
    """One hand's three panels: Z, Y (each series against the truth) and the paper's error."""
    from matplotlib.patches import Patch

    side = SIDES[s]
    frames = np.arange(truth.n_frames)
    for offset, (axis, name) in enumerate(((2, 'Z'), (1, 'Y'))):
        ax = axes[offset]
        _shade(ax, truth, body, state)
        for values, colour, width, name_ in series:
            ax.plot(frames, values[:, axis], color=colour, lw=width, label=name_)
        ax.set_ylabel(f'{side.value} hand {name} (m)')
        if name == 'Y':
            ax.invert_yaxis()
        if legend and offset == 0:
            handles, _ = ax.get_legend_handles_labels()
            handles += [Patch(color='tab:orange', alpha=0.25, label='INFERRED'),
                        Patch(color='tab:green', alpha=0.12, label='warm-up (TRACKED)'),
                        Patch(color='grey', alpha=0.3, label='not reported')]
            ax.legend(handles=handles, loc='upper right', fontsize=7, ncol=3)
    ax = axes[2]
    _shade(ax, truth, body, state)
    with np.errstate(invalid='ignore'):
        for values, colour, width, name_ in series[1:]:
            error = np.abs(values - truth.hand_centre[:, body, s]).max(axis=1)
            ax.plot(frames, np.minimum(error, 0.15), color=colour, lw=width)
    ax.axhline(metrics.TOLERANCE_M, color='black', ls='--', lw=0.8)
    ax.set_ylim(0.0, 0.15)
    ax.set_ylabel(f'{side.value} max axis\nerror (m)')


def make_report(truth: TruthArrays, outputs: OutputTable, out_dir: pathlib.Path,
                label: str = 'kinhand_ros', latency_s: Optional[np.ndarray] = None
                ) -> tuple[dict[str, Any], str]:
    """Compute the figures, write ``report.json`` and ``report.png`` into ``out_dir``.

    Returns:
        The figures and the text of the tables.
    """
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = evaluate(truth, outputs, latency_s)
    figures['files'] = {'json': str(out_dir / JSON_FILE), 'plot': str(out_dir / PLOT_FILE)}
    write_json(figures, out_dir / JSON_FILE)
    plot(truth, outputs, out_dir / PLOT_FILE, label=label)
    return figures, format_tables(figures, label)
