"""The real-depth evaluation: UTD-MHAD's real Kinect depth and SDK skeletons as live-like
streams, corrected offline or by the node over DDS, scored against the paper's hand.

    python -m kinhand_ros.evaluation --real-depth [DIR] [--subjects 1 2 3 4] [--offline]

``source`` reads and un-mirrors a subject and measures the skeleton's lag, ``reference``
makes the reference hand, ``scene`` the wall, floor, body index and INFERRED joints,
``convert`` writes the bag, ``score`` and ``report`` score and report.
"""

import pathlib
import sys
from typing import Any, Sequence

from kinhand_ros.evaluation.real_depth import convert, report, score

DEFAULT_DIR = pathlib.Path(__file__).resolve().parents[3].parent / 'shared' / 'data' / 'utd_mhad'
# The seed of the INFERRED drop-outs and episodes the project's figures are of. The rules were
# tuned on its draws; other seeds draw INFERRED frames the project never looked at.
DEFAULT_SEED = 13


def evaluate_subjects(data_dir: pathlib.Path, subjects: Sequence[int], out_dir: pathlib.Path,
                      offline: bool = False, speed: float = 1.0,
                      actions: Sequence[int] = convert.ALL_ACTIONS, plot: bool = True,
                      node_module: str = 'kinhand_ros.node', perturb: bool = True,
                      seed: int = DEFAULT_SEED, inferred_model: str = 'pulled'
                      ) -> tuple[dict[str, Any], str]:
    """Convert, correct and score subjects; write the JSON (and the picture).

    Args:
        data_dir: the folder of ``utd_mhad_s{S}.npz``.
        subjects: the subjects to run.
        out_dir: where the report goes (and, offline, the corrected bags).
        offline: run the core without DDS instead of the node.
        speed: DDS replay pace (1 = 30 Hz).
        actions: the actions of each stream (default all 21).
        plot: also draw the worst frames.
        node_module: the node to evaluate over DDS.
        perturb: make INFERRED hands and wrists (False: every joint as the SDK gave it,
            TRACKED).
        seed: the seed of the INFERRED drop-outs and episodes (another seed draws other
            INFERRED frames from the same recordings).
        inferred_model: how the INFERRED hands and wrists are made
            (``scene.INFERRED_MODELS``: ``pulled``, the default, or ``loose``).

    Returns:
        The figures and the text of the tables.
    """
    from kinhand_ros.evaluation.__main__ import collect_outputs, progress_bar
    from kinhand_ros.sim.bag import read_truth
    parts, joints, infos, lags, latency, node, bags = [], {}, {}, {}, {}, {}, {}
    out_dir.mkdir(parents=True, exist_ok=True)
    for subject in subjects:
        print(f'real depth: subject {subject}', file=sys.stderr)
        bag = convert.subject_bag(data_dir, subject, actions, perturb=perturb, seed=seed,
                                  model=inferred_model,
                                  progress=progress_bar(f'converting s{subject}'))
        truth, info = read_truth(bag), convert.read_info(bag)
        bags[f's{subject}'] = str(bag)
        collected = collect_outputs(bag, truth, out_dir / f's{subject}', offline, speed,
                                    node_module=node_module)
        parts.append(score.rows_of(truth, collected.outputs, info))
        joints[subject], infos[subject] = truth.joints[:, 0], info
        lags[f's{subject}'] = [int(lag) for lag in info['lags']]
        if collected.latency_s is not None:
            latency[f's{subject}'], node[f's{subject}'] = _node_figures(collected)
    rows = score.Rows.concatenate(parts)
    result = score.evaluate(rows)
    result['targets'] = score.targets(result)
    result.update({'lags': lags, 'subjects': list(subjects), 'actions': list(actions),
                   'mode': 'offline' if offline else 'dds', 'latency': latency, 'node': node,
                   'inferred_made': perturb, 'seed': seed, 'inferred_model': inferred_model,
                   'bags': bags,
                   'data': str(data_dir), 'citation': report.CITATION})
    files = {'json': str(out_dir / report.JSON_FILE)}
    if plot:
        files['plot'] = str(report.plot_worst(rows, joints, infos, data_dir,
                                              out_dir / report.PLOT_FILE))
    result['files'] = files
    report.write(result, out_dir)
    return result, report.format_tables(result)


def _node_figures(collected: Any) -> tuple[dict[str, float], dict[str, Any]]:
    """The latency summary and the node's last frame and drop counts of a DDS run."""
    from kinhand_ros.evaluation.metrics import latency_summary
    return latency_summary(collected.latency_s), {
        key: value for key, value in collected.diagnostics.items()
        if key.startswith(('frames', 'dropped', 'core time'))}


def missing_subjects(data_dir: pathlib.Path, subjects: Sequence[int]) -> list[int]:
    """Return the subjects whose file is absent from ``data_dir``."""
    from kinhand_ros.evaluation.real_depth.source import subject_file
    return [s for s in subjects if not subject_file(data_dir, s).is_file()]
