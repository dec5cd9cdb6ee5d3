"""The simulator's matrix: tracker, flying-pixel and motion models, raw against corrected.

Each cell is one simulated scene (generated once, then cached like the fixtures), run
offline through the core (``evaluation.offline``) and scored as the reports are
(``evaluation.metrics``; the warm-up is not scored; a frame without output is a miss):

- TRACKED and INFERRED hands: the paper's 2 cm criterion against the visible hand centre;
- INFERRED and TRACKED wrists (by the tracker's state of the wrist): mean 3D error.

A cell is flagged where the corrected output is worse than the raw tracker's (TRACKED or
INFERRED hands less accurate, INFERRED wrists' mean error larger) or INFERRED hands are
below 92%.

    python -m kinhand_ros.evaluation --matrix [--quick] [--out out/matrix]
"""

import json
import math
import pathlib
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from kinhand_ros.core.joints import ARMS, TrackingState
from kinhand_ros.evaluation import metrics
from kinhand_ros.evaluation.offline import correct_bag
from kinhand_ros.evaluation.outputs import OutputTable, samples
from kinhand_ros.sim.bag import cached_scene, cached_scenes, read_truth
from kinhand_ros.sim.config import SCENES, SceneConfig
from kinhand_ros.sim.motion import desk_scene
from kinhand_ros.sim.scene import variant_of
from kinhand_ros.sim.truth import SIDES, TruthArrays

INFERRED_HAND_TARGET = 92.0
FULL_FRAMES = 150
QUICK_FRAMES = 120
JSON_FILE = 'matrix.json'
MATRIX_WORKERS = 2


@dataclass(frozen=True)
class Cell:
    """One scene of the matrix: a name, the model family it varies, and the scene."""

    name: str
    family: str
    config: SceneConfig


def _walk(n_frames: int) -> SceneConfig:
    return SCENES['paper'].replace(n_frames=n_frames)


TRACKER_MODELS = {
    'default': {},
    'palm': {'tracker_hand_model': 'palm'},
    'knuckles': {'tracker_hand_model': 'knuckles'},
    'freeze': {'tracker_inferred_model': 'freeze'},
    'close': {'tracker_inferred_model': 'close'},
}
FLYING_MODELS = {
    'mixed_near': {'flying_model': 'mixed', 'flying_side': 'near', 'flying_share': 0.8},
    'mixed_far': {'flying_model': 'mixed', 'flying_side': 'far', 'flying_share': 0.8},
    'mixed_wide': {'flying_model': 'mixed', 'flying_side': 'both', 'flying_width_px': 2,
                   'flying_share': 0.6},
}
DESK_MOTIONS = (('point', 'sitting'), ('wave', 'sitting'), ('chest', 'sitting'),
                ('cross', 'sitting'), ('face', 'sitting'), ('wrist', 'sitting'),
                ('point', 'standing'), ('wave', 'standing'))


def matrix_cells(quick: bool = False) -> list[Cell]:
    """Return the matrix's cells.

    Every tracker model on the walking paper scene and on a desk reach; every flying-pixel
    model on the walker and a desk wave; every other desk motion with the default models.
    ``quick`` keeps fewer, shorter cells (a first look in about a minute once cached).
    """
    frames = QUICK_FRAMES if quick else FULL_FRAMES
    motions = {f'desk_{motion}/{posture}': desk_scene(motion, posture, seed=21 + index,
                                                      n_frames=frames)
               for index, (motion, posture) in enumerate(DESK_MOTIONS)}
    bases = {'walk': _walk(frames), 'desk_reach': desk_scene('reach', n_frames=frames)}
    cells = [Cell(f'{base}/{model}', 'tracker', config.replace(**changes))
             for base, config in bases.items()
             for model, changes in TRACKER_MODELS.items()]
    # The flying-pixel cells vary scenes of the matrix (so they share their renderings).
    flying_bases = {'walk': bases['walk'], 'desk_wave': motions['desk_wave/sitting']}
    cells += [Cell(f'{base}/{model}', 'flying', config.replace(**changes))
              for base, config in flying_bases.items()
              for model, changes in FLYING_MODELS.items()]
    cells += [Cell(name, 'motion', config) for name, config in motions.items()]
    if quick:
        keep = {'walk/default', 'walk/palm', 'desk_reach/default', 'desk_reach/freeze',
                'walk/mixed_near', 'desk_wave/mixed_far', 'desk_face/sitting',
                'desk_wrist/sitting'}
        cells = [cell for cell in cells if cell.name in keep]
    return cells


def _mean_mm(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, int]:
    error = metrics.point_error(estimate, truth)
    return 1000.0 * error['mean'], error['missing']


def score(truth: TruthArrays, outputs: OutputTable) -> dict[str, Any]:
    """Score one cell, raw tracker against corrected, without the warm-up.

    Returns:
        ``{'hand': {'tracked'|'inferred': {'raw', 'corrected', 'n'}}, 'wrist_mm': ...,
        'missing': {...}}``; NaN where a group has no samples.
    """
    rows = samples(truth, outputs)
    rows = rows.subset(~rows.warmup)
    wrist_joint = np.array([ARMS[side].wrist for side in SIDES])[rows.side]
    wrist_state = truth.raw_states[rows.frame, rows.body, wrist_joint]
    figures: dict[str, Any] = {'hand': {}, 'wrist_mm': {}, 'missing': {}}
    for name, state in (('tracked', TrackingState.TRACKED),
                        ('inferred', TrackingState.INFERRED)):
        hands = rows.state == state
        figures['hand'][name] = {
            'raw': metrics.accuracy_percent(metrics.paper_correct(
                rows.raw_hand[hands], rows.truth_hand[hands])),
            'corrected': metrics.accuracy_percent(metrics.paper_correct(
                rows.hand[hands], rows.truth_hand[hands])),
            'n': int(hands.sum())}
        wrists = wrist_state == state
        raw_mm, _ = _mean_mm(rows.raw_wrist[wrists], rows.truth_wrist[wrists])
        corrected_mm, missing = _mean_mm(rows.wrist[wrists], rows.truth_wrist[wrists])
        figures['wrist_mm'][name] = {'raw': raw_mm, 'corrected': corrected_mm,
                                     'n': int(wrists.sum())}
        figures['missing'][f'{name}_wrists'] = missing
        figures['missing'][f'{name}_hands'] = int(metrics.missing(rows.hand[hands]).sum())
    return figures


def flags(figures: dict[str, Any]) -> list[str]:
    """Return where the corrected output is worse than the raw tracker's in one cell."""
    found = []
    tracked, inferred = figures['hand']['tracked'], figures['hand']['inferred']
    wrist = figures['wrist_mm']['inferred']
    if tracked['n'] and tracked['corrected'] < tracked['raw']:
        found.append('TRACKED hands worse')
    if inferred['n'] and inferred['corrected'] < inferred['raw']:
        found.append('INFERRED hands worse')
    if wrist['n'] and not wrist['corrected'] <= wrist['raw']:
        found.append('INFERRED wrists worse')
    if inferred['n'] and not inferred['corrected'] >= INFERRED_HAND_TARGET:
        found.append(f'INFERRED hands < {INFERRED_HAND_TARGET:.0f}%')
    return found


def _cache_name(cell: Cell) -> str:
    # The quick matrix's shorter scenes are kept apart, so that neither evicts the other's.
    prefix = 'matrix-' if cell.config.n_frames == FULL_FRAMES else 'matrix-quick-'
    return prefix + cell.name.replace('/', '-')


def scene_groups(cells: list[Cell]) -> list[list[Cell]]:
    """Group the cells whose scenes differ only in tracker or sensor (one rendering each)."""
    groups: list[list[Cell]] = []
    for cell in cells:
        for group in groups:
            if variant_of(cell.config, group[0].config):
                group.append(cell)
                break
        else:
            groups.append([cell])
    return groups


def render_group(group: list[Cell]) -> float:
    """Generate (or reuse) the cached scenes of one group; return the seconds it took."""
    started = time.perf_counter()
    cached_scenes(tuple((_cache_name(cell), cell.config) for cell in group))
    return time.perf_counter() - started


def run_cell(cell: Cell) -> dict[str, Any]:
    """Correct a cell's (cached) scene offline and score it."""
    bag = cached_scene(cell.config, _cache_name(cell))
    truth = read_truth(bag)
    outputs = OutputTable(truth)
    result = correct_bag(bag, None)
    outputs.record_skeletons(result.skeletons)
    figures = score(truth, outputs)
    return {'name': cell.name, 'family': cell.family, 'config': cell.config.to_dict(),
            'figures': figures, 'flags': flags(figures), 'frames': truth.n_frames,
            'problems': dict(result.problems), 'correct_s': round(result.elapsed_s, 2)}


def _pair(entry: dict[str, float], digits: int) -> str:
    def number(value: float) -> str:
        return 'n/a' if not math.isfinite(value) else f'{value:.{digits}f}'
    return f'{number(entry["raw"])} -> {number(entry["corrected"])}'


def format_matrix(rows: list[dict[str, Any]]) -> str:
    """Return the matrix as a text table, one line per cell, flags at the end."""
    header = (f'{"cell":26} {"TRACKED hand %":>16} {"INFERRED hand %":>16} '
              f'{"INF wrist mm":>16} {"TR wrist mm":>16} {"n T/I":>9}  flags')
    lines = ['Matrix: raw tracker -> corrected, warm-up not scored; hands by the paper\'s '
             '2 cm criterion vs the visible hand centre (a miss counts), wrists mean 3D '
             'error', header, '-' * len(header)]
    for row in rows:
        hand, wrist = row['figures']['hand'], row['figures']['wrist_mm']
        counts = f'{hand["tracked"]["n"]}/{hand["inferred"]["n"]}'
        lines.append(f'{row["name"]:26} {_pair(hand["tracked"], 1):>16} '
                     f'{_pair(hand["inferred"], 1):>16} {_pair(wrist["inferred"], 0):>16} '
                     f'{_pair(wrist["tracked"], 0):>16} {counts:>9}  '
                     f'{"; ".join(row["flags"]) or "-"}')
    flagged = sum(1 for row in rows if row['flags'])
    lines.append(f'{flagged} of {len(rows)} cells flagged (corrected worse than raw, or '
                 f'INFERRED hands below {INFERRED_HAND_TARGET:.0f}%)')
    return '\n'.join(lines)


def _map(function: Callable, items: list, workers: int,
         progress: Optional[Callable[[int, int], None]]) -> list:
    """Return ``[function(item) ...]`` in order, over ``workers`` processes."""
    results: list = [None] * len(items)
    if workers <= 1:
        for index, item in enumerate(items):
            results[index] = function(item)
            if progress:
                progress(index + 1, len(items))
        return results
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(function, item): index for index, item in enumerate(items)}
        for done, future in enumerate(as_completed(futures), start=1):
            results[futures[future]] = future.result()
            if progress:
                progress(done, len(items))
    return results


def run_matrix(out_dir: pathlib.Path, quick: bool = False, workers: Optional[int] = None,
               progress: Optional[Callable[[str], Callable[[int, int], None]]] = None
               ) -> tuple[dict[str, Any], str]:
    """Render the missing scenes, correct and score every cell, and write ``matrix.json``.

    Args:
        out_dir: where ``matrix.json`` goes.
        quick: the quick matrix (fewer, shorter cells).
        workers: processes (scenes are rendered, and cells corrected, in parallel);
            ``MATRIX_WORKERS`` by default.
        progress: given a stage name, returns a callable(done, total) for that stage.

    Returns:
        The JSON-ready report and the text table.
    """
    started = time.perf_counter()
    workers = MATRIX_WORKERS if workers is None else workers
    cells = matrix_cells(quick)
    groups = scene_groups(cells)
    render_s = _map(render_group, groups, workers, progress('scenes') if progress else None)
    rendered = time.perf_counter()
    rows = _map(run_cell, cells, workers, progress('cells') if progress else None)
    report = {'quick': quick, 'cells': rows, 'workers': workers,
              'scene_groups': [[cell.name for cell in group] for group in groups],
              'render_s': [round(value, 1) for value in render_s],
              'stage_s': {'scenes': round(rendered - started, 1),
                          'cells': round(time.perf_counter() - rendered, 1)},
              'elapsed_s': round(time.perf_counter() - started, 1),
              'inferred_hand_target': INFERRED_HAND_TARGET}
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / JSON_FILE).write_text(json.dumps(_json_ready(report), indent=1) + '\n')
    return report, format_matrix(rows)


def _json_ready(value: Any) -> Any:
    """Return ``value`` with NaN as None and numpy scalars as Python numbers."""
    if isinstance(value, dict):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if isinstance(value, (np.floating, np.integer)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
