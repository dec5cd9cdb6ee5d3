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


def plot(truth: TruthArrays, outputs: OutputTable, path: pathlib.Path,
         bodies: Optional[list[int]] = None, label: str = 'kinhand_ros') -> pathlib.Path:
    """Save a PNG: per frame, Z and Y of raw, corrected and true hand, states shaded.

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
    rows = [(b, s) for b in bodies for s in range(len(SIDES))]
    figure, axes = pyplot.subplots(2 * len(rows), 1, figsize=(11, 2.4 * 2 * len(rows)),
                                   sharex=True, squeeze=False)
    frames = np.arange(truth.n_frames)
    for row, (body, s) in enumerate(rows):
        side = SIDES[s]
        hand_joint = ARMS[side].hand
        state = np.where(truth.reported[:, body], truth.raw_states[:, body, hand_joint], 0)
        for offset, (axis, name) in enumerate(((2, 'Z'), (1, 'Y'))):
            ax = axes[2 * row + offset, 0]
            for start, end in _spans(truth.warmup):
                ax.axvspan(start - 0.5, end - 0.5, color='tab:green', alpha=0.12, lw=0)
            for start, end in _spans(truth.reported[:, body]
                                     & (state == TrackingState.INFERRED)):
                ax.axvspan(start - 0.5, end - 0.5, color='tab:orange', alpha=0.25, lw=0)
            for start, end in _spans(~truth.reported[:, body]
                                     | (state == TrackingState.NOT_TRACKED)):
                ax.axvspan(start - 0.5, end - 0.5, color='grey', alpha=0.3, lw=0)
            ax.plot(frames, truth.hand_centre[:, body, s, axis], color='black', lw=1.6,
                    label='truth (visible hand centre)')
            raw = np.where(truth.reported[:, body], truth.raw_positions[:, body, hand_joint,
                                                                        axis], np.nan)
            ax.plot(frames, raw, color='tab:red', lw=1.0, label='raw tracker')
            ax.plot(frames, outputs.hand[:, body, s, axis], color='tab:blue', lw=1.0,
                    label=label)
            ax.set_ylabel(f'{side.value} hand {name} (m)')
            if name == 'Y':
                ax.invert_yaxis()
            if row == 0 and offset == 0:
                from matplotlib.patches import Patch
                handles, _ = ax.get_legend_handles_labels()
                handles += [Patch(color='tab:orange', alpha=0.25, label='INFERRED'),
                            Patch(color='tab:green', alpha=0.12, label='warm-up (TRACKED)'),
                            Patch(color='grey', alpha=0.3, label='not reported')]
                ax.legend(handles=handles, loc='upper right', fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel(f'frame ({truth.config.fps:g} Hz)')
    body_ids = ', '.join(str(int(truth.body_ids[b])) for b in bodies)
    figure.suptitle(f'Hand position per frame (body {body_ids}); optical frame, y down')
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    pyplot.close(figure)
    return pathlib.Path(path)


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


def main(argv: Optional[list[str]] = None) -> int:
    """Score a scene bag without DDS: the raw tracker, or the core run frame by frame."""
    import argparse
    import time

    from kinhand_ros.evaluation.outputs import raw_outputs
    from kinhand_ros.sim.bag import read_frames, read_truth

    parser = argparse.ArgumentParser(
        prog='python -m kinhand_ros.evaluation.report',
        description='Print Tables 2 and 3 for a scene bag written by kinhand_ros.sim, and '
                    'write report.json and report.png.')
    parser.add_argument('bag', type=pathlib.Path, help='scene bag (with truth.npz inside)')
    parser.add_argument('--out', type=pathlib.Path, help='report folder (default: BAG/report)')
    parser.add_argument('--core', action='store_true',
                        help='run the correction core on the bag (default: score the raw '
                             'tracker as a pass-through)')
    args = parser.parse_args(argv)
    truth = read_truth(args.bag)
    if args.core:
        from kinhand_ros.core.corrector import HandCorrector
        corrector = HandCorrector()
        outputs = OutputTable(truth)
        for frame in read_frames(args.bag):
            start = time.perf_counter()
            result = corrector.process(frame)
            outputs.record_result(result, time.perf_counter() - start)
        label = 'kinhand_ros (core)'
    else:
        outputs, label = raw_outputs(truth), 'pass-through'
    figures, text = make_report(truth, outputs, args.out or args.bag / 'report', label)
    print(text)
    print(f'plot: {figures["files"]["plot"]}\njson: {figures["files"]["json"]}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
