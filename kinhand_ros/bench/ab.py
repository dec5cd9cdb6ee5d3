"""The core of two source trees, A/B, interleaved frame by frame: CPU time and outputs.

    python -m kinhand_ros.bench.ab TREE_A TREE_B [--cells 320x240@0.8,512x424@1.2]
                                   [--plays 6] [--rounds 2]

Each tree's core runs in a worker process of its own (its own caches and compiled kernels,
as in a node), started with that tree first on PYTHONPATH (``ab_worker``). Both step
through the same standing clips one frame at a time, taking turns at going first, so load
that drifts over the run (a shared host swings 2x within minutes) falls on both alike; a
tree timed after the other in a separate run does not get that, and can seem 10% faster
when it is 2%. Each worker times its own ``process`` in CPU time and hashes every result:
the figures are B's cost over A's per range cell, and whether the outputs stayed
bit-identical. The first play of each clip is the warm-up.

A process's own luck (where its memory lands, which core it shares) moves its speed by a few
per cent; two workers of one tree differ by as much as 4%. So each round starts a fresh pair,
the trees taking turns at being the first worker, with one hash seed for both, and the
samples of every round are pooled.
"""

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Optional, Sequence

from kinhand_ros.bench.frames import CAMERA_SIZES, LOOP_FRAMES, RANGES_M
from kinhand_ros.sim.bag import CACHE_ENV, cache_dir

WORKER = Path(__file__).with_name('ab_worker.py')


class _Worker:
    """One tree's ``ab_worker`` process, asked one command at a time."""

    def __init__(self, tree: Path) -> None:
        environment = dict(os.environ)
        environment['PYTHONPATH'] = os.pathsep.join(
            [str(tree)] + [part for part in [os.environ.get('PYTHONPATH', '')] if part])
        environment[CACHE_ENV] = str(cache_dir())     # both read the same rendered clips
        environment['PYTHONHASHSEED'] = '0'            # the same dict layouts in both
        # -P: the worker's own folder (bench/, with modules named like common ones) is
        # not put first on sys.path.
        self.process = subprocess.Popen([sys.executable, '-P', str(WORKER)], env=environment,
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        text=True)
        found = Path(self.ask('where'))
        if found != tree.resolve():
            self.close()
            raise RuntimeError(f'{tree} holds no kinhand_ros package: the worker imported '
                               f'the one in {found}')

    def ask(self, command: str) -> str:
        self.process.stdin.write(command + '\n')
        self.process.stdin.flush()
        answer = self.process.stdout.readline().strip()
        if not answer or answer.startswith('error'):
            raise RuntimeError(f'ab worker: {command!r} gave {answer!r} (exit code '
                               f'{self.process.poll()})')
        return answer

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait(timeout=30)


def compare(trees: Sequence[Path], cells: Sequence[tuple[str, float]], plays: int = 6,
            frames: int = LOOP_FRAMES, rounds: int = 2) -> dict:
    """Time the core of ``trees`` (A, B) on each range cell, interleaved frame by frame.

    Args:
        trees: the two source trees (each holds a ``kinhand_ros`` package).
        cells: (depth size as ``'WxH'``, distance in metres) of each standing scene.
        plays: how often each clip is played; the first play is not timed.
        frames: frames of each clip.
        rounds: fresh pairs of workers, the trees taking turns at being the first.

    Returns:
        ``'WxH@D'`` -> ``a_ms`` and ``b_ms`` (median CPU ms per frame over the rounds),
        ``ratio`` (b / a) and ``identical`` (the two trees' results hash alike in every
        round); ``total_ratio`` over every timed frame of every cell.
    """
    cpu = {cell: ([], []) for cell in cells}
    identical = dict.fromkeys(cells, True)
    for round_index in range(rounds):
        order = (0, 1) if round_index % 2 == 0 else (1, 0)
        workers = dict(zip(order, (_Worker(Path(trees[which])) for which in order)))
        try:
            for cell in cells:
                identical[cell] &= _play(workers, cell, plays, frames, cpu[cell])
        finally:
            for worker in workers.values():
                worker.close()
    figures: dict = {}
    for (size, distance), samples in cpu.items():
        a_ms, b_ms = (statistics.median(values) * 1e3 for values in samples)
        figures[f'{size}@{distance:g}'] = {'a_ms': a_ms, 'b_ms': b_ms, 'ratio': b_ms / a_ms,
                                           'identical': identical[(size, distance)]}
    totals = [sum(sum(samples[which]) for samples in cpu.values()) for which in (0, 1)]
    figures['total_ratio'] = totals[1] / totals[0] if totals[0] > 0 else float('nan')
    return figures


def _play(workers: dict, cell: tuple[str, float], plays: int, frames: int,
          cpu: tuple[list, list]) -> bool:
    """One clip through both workers (tree index -> worker), its timed CPU seconds appended
    to ``cpu``; True when both hashed their results alike."""
    size, distance = cell
    count = [int(workers[which].ask(f'load {size} {distance} {frames} {plays}'))
             for which in (0, 1)][0]
    for index in range(count):
        for which in ((0, 1) if index % 2 == 0 else (1, 0)):
            seconds = float(workers[which].ask(f'step {index}'))
            if index >= frames:
                cpu[which].append(seconds)
    return workers[0].ask('digest') == workers[1].ask('digest')


def _cells(text: str) -> list[tuple[str, float]]:
    if not text:
        return [(size, distance) for size in CAMERA_SIZES for distance in RANGES_M]
    cells = []
    for item in text.split(','):
        size, distance = item.split('@')
        if size not in CAMERA_SIZES:
            raise ValueError(f'unknown depth size {size!r} (one of {", ".join(CAMERA_SIZES)})')
        cells.append((size, float(distance)))
    return cells


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Print the A/B table; exit code 1 when any cell's outputs differ."""
    parser = argparse.ArgumentParser(prog='python -m kinhand_ros.bench.ab',
                                     description='core CPU time of two source trees, A/B')
    parser.add_argument('trees', nargs=2, type=Path, help='tree A and tree B')
    parser.add_argument('--cells', default='', help='WxH@metres, comma-separated (default: '
                        'every depth size at every distance of the range grid)')
    parser.add_argument('--plays', type=int, default=6, help='plays of each clip (>= 2)')
    parser.add_argument('--rounds', type=int, default=2,
                        help='fresh pairs of workers, each tree first in turn (>= 1)')
    args = parser.parse_args(argv)
    if args.plays < 2 or args.rounds < 1:
        parser.error('--plays must be at least 2 (the first one is the warm-up), --rounds 1')
    figures = compare(args.trees, _cells(args.cells), args.plays, rounds=args.rounds)
    print('| cell | A ms | B ms | B / A | outputs |\n|---|---|---|---|---|')
    for cell, item in figures.items():
        if cell != 'total_ratio':
            print(f"| {cell} | {item['a_ms']:.3f} | {item['b_ms']:.3f} | {item['ratio']:.3f} | "
                  f"{'identical' if item['identical'] else '**DIFFER**'} |")
    print(f"\nB / A over every timed frame: {figures['total_ratio']:.3f} (CPU time)")
    return 0 if all(item['identical'] for cell, item in figures.items()
                    if cell != 'total_ratio') else 1


if __name__ == '__main__':
    sys.exit(main())
