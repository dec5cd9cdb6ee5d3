"""Evaluate the corrector on a simulated scene: replay over DDS (or offline), score, report.

    python -m kinhand_ros.evaluation --scene paper            # the node, over DDS, 30 Hz
    python -m kinhand_ros.evaluation --scene out_of_plane --speed 2
    python -m kinhand_ros.evaluation --scene crossing --offline
    python -m kinhand_ros.evaluation --bag path/to/scene_bag  # a bag written by kinhand_ros.sim
    python -m kinhand_ros.evaluation --real-depth [DIR] [--subjects 1 2] [--offline]
    python -m kinhand_ros.evaluation --real-depth --seed 14 --inferred-model loose  # other INFERRED
    python -m kinhand_ros.evaluation --matrix [--quick]        # the simulator's model matrix

Prints the paper's Table 2 and Table 3 beside ours, the wrist error, the latency and the frames
without output, and writes report.json and report.png.
"""

import argparse
import pathlib
import shutil
import sys
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from kinhand_ros.evaluation.outputs import OutputTable
from kinhand_ros.evaluation.real_depth import DEFAULT_DIR as REAL_DEPTH_DIR, DEFAULT_SEED
from kinhand_ros.evaluation.real_depth.scene import INFERRED_MODELS
from kinhand_ros.evaluation.report import make_report
from kinhand_ros.sim.bag import fixture_bag, read_truth
from kinhand_ros.sim.config import SCENES
from kinhand_ros.sim.truth import TruthArrays

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULT_OUT = REPO_ROOT / 'out' / 'evaluation'


def progress_bar(label: str):
    """Return a callable(done, total) that shows progress on stderr.

    On a terminal it redraws one line; otherwise it prints a line every tenth of the way.
    """
    shown = {'step': -1}
    interactive = sys.stderr.isatty()

    def show(done: int, total: int) -> None:
        step = int(10 * done / max(total, 1)) if not interactive else int(30 * done /
                                                                           max(total, 1))
        if step == shown['step'] and done < total:
            return
        shown['step'] = step
        if interactive:
            sys.stderr.write(f'\r{label} [{"#" * step}{"." * (30 - step)}] {done}/{total}')
            if done >= total:
                sys.stderr.write('\n')
        else:
            sys.stderr.write(f'{label}: {done}/{total}\n')
        sys.stderr.flush()
    return show


@dataclass
class Collected:
    """What a run of the corrector over a bag gave.

    Attributes:
        outputs: the corrected hands and wrists beside the truth.
        latency_s: end-to-end latencies of a DDS replay (None offline).
        diagnostics: the node's last ``/diagnostics`` key/values (empty offline).
    """

    outputs: OutputTable
    latency_s: Optional[np.ndarray] = None
    diagnostics: dict = field(default_factory=dict)


def collect_outputs(bag: pathlib.Path, truth: TruthArrays, out_dir: pathlib.Path,
                    offline: bool = False, speed: float = 1.0,
                    ros_args: tuple[str, ...] = (),
                    node_module: str = 'kinhand_ros.node') -> Collected:
    """Run the corrector on a bag (offline, or the node over DDS) and collect its outputs.

    Args:
        bag: a bag on the contract's topics, with ``truth`` beside it.
        truth: the bag's truth (for the table's frames and bodies).
        out_dir: offline, the corrected bag goes to ``out_dir/corrected_bag``.
        offline: run the core on the bag without DDS, instead of replaying into the node.
        speed: replay pace factor (1.0 = the recorded 30 Hz).
        ros_args: extra node arguments.
        node_module: the node to evaluate (a module for ``python -m``, or a script path).
    """
    outputs = OutputTable(truth)
    if offline:
        from kinhand_ros.evaluation.offline import correct_bag
        corrected = out_dir / 'corrected_bag'
        shutil.rmtree(corrected, ignore_errors=True)
        out_dir.mkdir(parents=True, exist_ok=True)
        show = progress_bar('correcting')
        result = correct_bag(bag, corrected, progress=lambda done: show(done, truth.n_frames))
        outputs.record_skeletons(result.skeletons)
        return Collected(outputs)
    from kinhand_ros.evaluation.replay import replay_bag
    result = replay_bag(bag, speed=speed, ros_args=ros_args,
                        progress=progress_bar('replaying'), node_module=node_module)
    if result.node_returncode != 0:
        print(f'evaluation: the node exited with {result.node_returncode}:\n'
              f'{result.node_stderr}', file=sys.stderr)
    outputs.record_skeletons(result.skeletons)
    return Collected(outputs, np.asarray(result.latency_s, np.float64), result.diagnostics)


def evaluate_bag(bag: pathlib.Path, out_dir: pathlib.Path, offline: bool = False,
                 speed: float = 1.0, ros_args: tuple[str, ...] = (),
                 node_module: str = 'kinhand_ros.node') -> tuple[dict, str]:
    """Run the corrector on a scene bag and write the report.

    Args:
        bag: a scene bag written by ``kinhand_ros.sim`` (with its truth beside it).
        out_dir: where report.json and report.png go.
        offline: run the core on the bag without DDS, instead of replaying into the node.
        speed: replay pace factor (1.0 = the recorded 30 Hz).
        ros_args: extra node arguments.
        node_module: the node to evaluate (a module for ``python -m``, or a script path).

    Returns:
        The figures and the text of the tables.
    """
    truth = read_truth(bag)
    collected = collect_outputs(bag, truth, out_dir, offline, speed, ros_args, node_module)
    figures, text = make_report(truth, collected.outputs, out_dir, 'kinhand_ros',
                                collected.latency_s)
    node_lines = [f'{key}: {value}' for key, value in collected.diagnostics.items()
                  if key.startswith(('frames', 'dropped', 'core time'))]
    if node_lines:
        text += '\nThe node\'s last /diagnostics:\n  ' + '\n  '.join(node_lines)
    return figures, text


def real_depth_main(args: argparse.Namespace) -> int:
    """The ``--real-depth`` run: convert, correct and score the subjects, print the tables."""
    from kinhand_ros.evaluation import real_depth
    absent = real_depth.missing_subjects(args.real_depth, args.subjects)
    if absent:
        print(f'evaluation: no UTD-MHAD file for subject(s) {absent} in {args.real_depth} '
              '(expected utd_mhad_s<N>.npz; give the folder as --real-depth DIR)',
              file=sys.stderr)
        return 2
    name = 'real_depth' + ('_all_tracked' if args.all_tracked else '') + (
        '_offline' if args.offline else '')
    result, text = real_depth.evaluate_subjects(args.real_depth, args.subjects,
                                                args.out or DEFAULT_OUT / name,
                                                offline=args.offline, speed=args.speed,
                                                perturb=not args.all_tracked,
                                                seed=args.seed,
                                                inferred_model=args.inferred_model)
    if args.no_actions:
        text = real_depth.report.format_tables(result, per_action=False)
    print(text)
    print('\n'.join(f'{name}: {path}' for name, path in result['files'].items()))
    return 0


def main(argv: Optional[list[str]] = None) -> int:
    """Command line."""
    parser = argparse.ArgumentParser(prog='python -m kinhand_ros.evaluation',
                                     description=__doc__.split('\n\n')[0])
    source = parser.add_mutually_exclusive_group()
    source.add_argument('--scene', choices=sorted(SCENES), default='paper',
                        help='a built-in scene (generated and cached on first use)')
    source.add_argument('--bag', type=pathlib.Path, help='a scene bag written by kinhand_ros.sim')
    source.add_argument('--real-depth', type=pathlib.Path, nargs='?', const=REAL_DEPTH_DIR,
                        metavar='DIR', help='real Kinect depth (UTD-MHAD, see its README); '
                        f'DIR defaults to {REAL_DEPTH_DIR}')
    parser.add_argument('--subjects', type=int, nargs='+', default=[1, 2, 3, 4],
                        help='with --real-depth: the subjects to run')
    parser.add_argument('--all-tracked', action='store_true',
                        help='with --real-depth: make no INFERRED joints (the SDK skeleton as '
                        'it is, every joint TRACKED)')
    parser.add_argument('--seed', type=int, default=DEFAULT_SEED,
                        help='with --real-depth: the seed of the INFERRED drop-outs and '
                        f'episodes ({DEFAULT_SEED}, the default, is the one the figures are '
                        'of; others draw INFERRED frames the rules were not tuned on)')
    parser.add_argument('--inferred-model', choices=INFERRED_MODELS, default='pulled',
                        help='with --real-depth: how INFERRED hands and wrists are made: '
                        'pulled (the default: hand and wrist pulled alike toward the hip, or '
                        'frozen) or loose (each its own pull, and 5 mm of jitter)')
    parser.add_argument('--no-actions', action='store_true',
                        help='with --real-depth: leave the per-action table out of stdout')
    source.add_argument('--matrix', action='store_true',
                        help='every cell of the model matrix, offline (kinhand_ros.evaluation'
                             '.matrix); writes matrix.json')
    parser.add_argument('--quick', action='store_true',
                        help='with --matrix: fewer, shorter cells')
    parser.add_argument('--offline', action='store_true', help='run the core without DDS')
    parser.add_argument('--speed', type=float, default=1.0,
                        help='replay pace factor (1 = recorded rate)')
    parser.add_argument('--out', type=pathlib.Path, help='report folder')
    args = parser.parse_args(argv)
    if args.real_depth is not None:
        return real_depth_main(args)
    if args.matrix:
        return _matrix(args.out or REPO_ROOT / 'out' / 'matrix', args.quick)
    if args.bag is None:
        print(f'evaluation: scene {args.scene!r} (generated on first use, then cached)',
              file=sys.stderr)
        bag = fixture_bag(args.scene, progress=progress_bar('rendering'))
    else:
        bag = args.bag
    out_dir = args.out or DEFAULT_OUT / (args.scene if args.bag is None else bag.name)
    figures, text = evaluate_bag(bag, out_dir, offline=args.offline, speed=args.speed)
    print(text)
    print(f'plot: {figures["files"]["plot"]}\njson: {figures["files"]["json"]}')
    return 0


def _matrix(out_dir: pathlib.Path, quick: bool) -> int:
    from kinhand_ros.evaluation.matrix import JSON_FILE, run_matrix
    print('evaluation: the model matrix (scenes generated on first use, then cached)',
          file=sys.stderr)
    report, text = run_matrix(out_dir, quick,
                              progress=lambda stage: progress_bar(f'matrix {stage}'))
    print(text)
    print(f'{len(report["cells"])} cells in {report["elapsed_s"]:.0f} s (scenes '
          f'{report["stage_s"]["scenes"]:.0f} s, cells {report["stage_s"]["cells"]:.0f} s)\n'
          f'json: {out_dir / JSON_FILE}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
