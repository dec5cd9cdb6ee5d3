"""Write a synthetic scene as a rosbag2 MCAP bag with its ground truth.

Usage: ``python -m kinhand_ros.sim --scene paper --out out/paper [--frames N] [--seed S]``
"""

import argparse
import pathlib
import shutil
import sys
import time
from typing import Optional

from kinhand_ros.sim.bag import write_scene
from kinhand_ros.sim.config import SCENES


def main(argv: Optional[list[str]] = None) -> int:
    """Parse the command line and write the bag; returns the exit code."""
    parser = argparse.ArgumentParser(prog='python -m kinhand_ros.sim', description=__doc__)
    parser.add_argument('--scene', choices=sorted(SCENES), default='paper')
    parser.add_argument('--out', type=pathlib.Path, required=True,
                        help='bag directory to write (truth.npz and scene.json go inside)')
    parser.add_argument('--frames', type=int, help='number of frames (default: the scene\'s)')
    parser.add_argument('--seed', type=int, help='random seed (default: the scene\'s)')
    parser.add_argument('--force', action='store_true', help='replace an existing bag')
    parser.add_argument('--quiet', action='store_true', help='no progress output')
    args = parser.parse_args(argv)

    config = SCENES[args.scene]
    if args.frames is not None:
        config = config.replace(n_frames=args.frames)
    if args.seed is not None:
        config = config.replace(seed=args.seed)
    try:
        config.validate()
    except ValueError as error:
        parser.error(str(error))
    if args.out.exists():
        if not args.force:
            parser.error(f'{args.out} exists (use --force to replace it)')
        shutil.rmtree(args.out)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()

    def progress(done: int, total: int) -> None:
        if not args.quiet and (done % 30 == 0 or done == total):
            print(f'\r{args.scene}: frame {done}/{total}', end='', file=sys.stderr, flush=True)

    write_scene(config, args.out, progress)
    if not args.quiet:
        print(file=sys.stderr)
    print(f'wrote {args.out} ({config.n_frames} frames, {config.n_bodies} bodies) in '
          f'{time.monotonic() - start:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
