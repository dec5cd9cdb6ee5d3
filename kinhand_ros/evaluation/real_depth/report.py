"""The real-depth report: tables on stdout, ``real_depth.json`` and ``real_depth_worst.png``.

Cite the data wherever a figure from it is shown: C. Chen, R. Jafari and N. Kehtarnavaz,
"UTD-MHAD: A Multimodal Dataset for Human Action Recognition Utilizing a Depth Camera and a
Wearable Inertial Sensor", ICIP 2015.
"""

import math
import pathlib
from typing import Any

import numpy as np

from kinhand_ros.core.joints import ARMS, TrackingState
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.evaluation.real_depth import reference, source
from kinhand_ros.evaluation.real_depth.score import Rows, hand_error
from kinhand_ros.evaluation.report import write_json
from kinhand_ros.sim.truth import SIDES

JSON_FILE = 'real_depth.json'
PLOT_FILE = 'real_depth_worst.png'
CITATION = ('UTD-MHAD: C. Chen, R. Jafari, N. Kehtarnavaz, ICIP 2015')
WORST_FRAMES = 8
CROP_M = 0.35


def _pct(value: Any) -> str:
    return '  n/a' if value is None or not math.isfinite(value) else f'{value:5.1f}'


def _mm(value: Any) -> str:
    return '  n/a' if value is None or not math.isfinite(value) else f'{1000 * value:5.0f}'


def table_line(name: str, entry: dict[str, Any]) -> str:
    """Return one row: hands raw -> corrected (%), wrists mean and p95 raw -> corrected."""
    raw, corrected = entry['hands']['raw'], entry['hands']['corrected']
    cells = [f'{name:28}']
    for state in ('tracked', 'inferred'):
        cells.append(f'{_pct(raw[state])} -> {_pct(corrected[state])} '
                     f'({raw[f"n_{state}"]:4d})')
    for state in ('tracked', 'inferred'):
        wrist = entry['wrists'][state]
        cells.append(f'{_mm(wrist["raw"]["mean"])}/{_mm(wrist["raw"]["p95"])} -> '
                     f'{_mm(wrist["corrected"]["mean"])}/{_mm(wrist["corrected"]["p95"])}')
    excluded = entry['excluded_no_reference']
    cells.append(f'{excluded["tracked"] + excluded["inferred"]:4d} '
                 f'{entry["without_output"]["hand"]:4d}')
    return ' '.join(cells)


def format_tables(result: dict[str, Any], per_action: bool = True) -> str:
    """Return the tables as text (overall, per subject, arm, subject-arm, cause, action)."""
    header = (f'{"":28} {"hands TRACKED % raw->corr (n)":27} {"hands INFERRED %":27} '
              f'{"wrist TRACKED mm mean/p95":23} {"wrist INFERRED mm":23} excl miss')
    lines = [f'Real depth ({CITATION}); hands within 0.02 m of the reference hand on every '
             'axis, wrists against the SDK wrist; warm-up not scored', header,
             table_line('all', result)]
    sections = ['by_subject', 'by_arm', 'by_subject_arm', 'by_cause']
    if per_action:
        sections.append('by_action')
    for section in sections:
        lines.append(f'-- {section.replace("_", " ")}')
        lines += [table_line(name, entry) for name, entry in result[section].items()]
    lines.append('excl: hand samples without a reference hand (left out for raw and '
                 'corrected alike); miss: hand samples without output (counted as misses)')
    lags = ', '.join(f'{s}: ' + ' '.join(str(lag) for lag in values)
                     for s, values in result['lags'].items())
    lines.append(f'measured skeleton lag per action (frames): {lags}')
    for subject, latency in result.get('latency', {}).items():
        node = ', '.join(f'{key} {value}' for key, value in result['node'].get(
            subject, {}).items())
        lines.append(f'{subject} over DDS: latency p50 {latency["p50_ms"]:.1f} ms, p95 '
                     f'{latency["p95_ms"]:.1f} ms; the node: {node or "no /diagnostics"}')
    goals = result.get('targets')
    if goals:
        measured, wanted = goals['measured'], goals['targets']
        lines.append(
            f'issue 13 targets: hands TRACKED {_pct(measured["hands_tracked_pct"])} % '
            f'(>= {wanted["hands_tracked_pct"]:.0f}), INFERRED '
            f'{_pct(measured["hands_inferred_pct"])} % (>= {wanted["hands_inferred_pct"]:.0f}), '
            f'INFERRED wrist mean {measured["inferred_wrist_mean_ratio"]:.2f}x raw '
            f'(<= {wanted["inferred_wrist_mean_ratio"]}x), hand samples without output '
            f'{measured["hand_samples_without_output"]} (0)')
        worse = goals['worse_than_raw']
        lines.append(f'worse than the raw tracker ({len(worse)} subject-arm cells): '
                     + (', '.join(worse) if worse else 'none'))
    if not result.get('inferred_made', True):
        lines.append('no INFERRED joints were made: every joint is the SDK\'s, TRACKED')
    return '\n'.join(lines)


def write(result: dict[str, Any], out_dir: pathlib.Path) -> pathlib.Path:
    """Write the JSON; return its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(result, out_dir / JSON_FILE)
    return out_dir / JSON_FILE


def worst_rows(rows: Rows, count: int = WORST_FRAMES) -> np.ndarray:
    """Return the indices of the scored rows with the largest corrected hand error (misses
    first), one per (subject, frame): half of ``count`` TRACKED hands, half INFERRED."""
    error = np.nan_to_num(hand_error(rows), nan=-1.0)
    chosen: list[int] = []
    seen: set[tuple[int, int]] = set()
    for state in (TrackingState.TRACKED, TrackingState.INFERRED):
        wanted = len(chosen) + (count + 1) // 2 if state == TrackingState.TRACKED else count
        for index in np.argsort(-error, kind='stable'):
            key = (int(rows.subject[index]), int(rows.frame[index]))
            if len(chosen) >= wanted:
                break
            if error[index] >= 0 and rows.hand_state[index] == state and key not in seen:
                chosen.append(int(index))
                seen.add(key)
    return np.array(chosen, int)


def _person_depth(data_dir: pathlib.Path, subject: int, action: int, lag: int,
                  action_frame: int) -> np.ndarray:
    sequence = next(source.read_subject(data_dir, subject, (action,), {action: lag}))
    return sequence.depth[action_frame]


def plot_worst(rows: Rows, joints: dict[int, np.ndarray], infos: dict[int, dict],
               data_dir: pathlib.Path, path: pathlib.Path) -> pathlib.Path:
    """Save a PNG of the worst frames: the person's depth around the arm, the reference
    hand's pixels and centre, the raw and the corrected hand and wrist.

    Args:
        rows: the scored rows.
        joints: per subject, the (F, 25, 3) SDK skeleton of its stream.
        infos: per subject, its ``real_depth.npz`` arrays.
        data_dir: the data folder (the depth is read again from it).
        path: the PNG to write.
    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    camera = source.intrinsics()
    chosen = worst_rows(rows)
    columns = 4
    figure, axes = pyplot.subplots(max(1, math.ceil(len(chosen) / columns)), columns,
                                   figsize=(4 * columns, 4.2 * math.ceil(len(chosen) /
                                                                         columns)),
                                   squeeze=False)
    for ax in axes.flat:
        ax.axis('off')
    for ax, index in zip(axes.flat, chosen):
        _plot_one(ax, rows, index, joints, infos, data_dir, camera)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc='lower center', ncol=6, fontsize=8)
    figure.suptitle(f'Worst TRACKED and INFERRED hands after correction (largest axis '
                    f'error against the reference); depth of the person only; {CITATION}',
                    fontsize=9)
    figure.tight_layout(rect=(0, 0.04, 1, 0.97))
    figure.savefig(path, dpi=75)
    pyplot.close(figure)
    return pathlib.Path(path)


def _plot_one(ax: Any, rows: Rows, index: int, joints: dict[int, np.ndarray],
              infos: dict[int, dict], data_dir: pathlib.Path, camera: Intrinsics) -> None:
    subject, frame = int(rows.subject[index]), int(rows.frame[index])
    side = int(rows.side[index])
    info, arm = infos[subject], ARMS[SIDES[side]]
    action = int(info['action'][frame])
    lag = int(info['lags'][list(info['actions']).index(action)])
    depth = _person_depth(data_dir, subject, action, lag, int(info['action_frame'][frame]))
    sdk = joints[subject][frame]
    mask, _ = reference.hand_mask(depth, sdk[arm.wrist], sdk[arm.hand], camera)
    marks = ((rows.reference[index], 'kx', 'reference hand'),
             (rows.raw_hand[index], 'o', 'raw hand'),
             (rows.hand[index], '+', 'corrected hand'),
             (rows.raw_wrist[index], 's', 'raw wrist'),
             (rows.wrist[index], 'D', 'corrected wrist'))
    points = np.array([sdk[arm.hand], sdk[arm.wrist]] + [point for point, _, _ in marks
                                                          if np.isfinite(point).all()])
    uv = camera.project(points)
    uv = uv[np.isfinite(uv).all(axis=1)]
    half = CROP_M * camera.fx / max(float(sdk[arm.hand][2]), 0.5)
    low, high = uv.min(axis=0) - half / 2, uv.max(axis=0) + half / 2
    u, v = (low + high) / 2
    half = min(max(half, *(high - low) / 2), camera.width / 2)
    shown = np.where(depth > 0, depth * 0.001, np.nan)
    near = float(sdk[arm.hand][2]) - 0.3
    ax.imshow(shown, cmap='gray_r', vmin=near, vmax=near + 0.8, interpolation='nearest')
    mask_rows, mask_cols = np.nonzero(mask)
    ax.plot(mask_cols, mask_rows, 's', ms=2, color='gold', alpha=0.5, label='reference pixels')
    chain = camera.project(sdk[[arm.shoulder, arm.elbow, arm.wrist, arm.hand]])
    ax.plot(chain[:, 0], chain[:, 1], '-o', color='tab:green', ms=3, lw=1, label='SDK arm')
    colours = ('black', 'tab:red', 'tab:blue', 'tab:red', 'tab:blue')
    for (point, style, label), colour in zip(marks, colours):
        if np.isfinite(point).all():
            pu, pv = camera.project(point)
            ax.plot(pu, pv, style[-1], color=colour, ms=9, mfc='none', mew=1.6, label=label)
    ax.set_xlim(u - half, u + half)
    ax.set_ylim(v + half, v - half)
    state = TrackingState(int(rows.hand_state[index])).name
    error = hand_error(rows.subset(np.array([index])))[0]
    raw_error = hand_error(rows.subset(np.array([index])), corrected=False)[0]
    ax.set_title(f's{subject} a{action} {source.ACTIONS[action - 1]}\n{SIDES[side].value} '
                 f'{state}: raw {100 * raw_error:.1f} cm, corr {100 * error:.1f} cm', fontsize=8)
