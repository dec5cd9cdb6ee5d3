"""What the depth shows of a matrix cell's INFERRED hands: the best its hand pixels allow.

The flying-pixel models move pixels in depth, not in the image. A hand one or two pixels
wide (a walker's at 3.3-3.9 m) lies wholly on a depth edge, so most of its pixels may take
a depth between the hand and the wall (``sim.sensor.mixed_flying``). For each INFERRED hand
of a cell (the warm-up not scored, as the matrix scores it) this counts the hand's visible
pixels that still read within 2 cm of their depth without flying pixels (the same noise and
holes: the scene rendered once more with ``flying_pixels`` off), and asks whether their mean
(back-projected at their reading) meets the paper's 2 cm criterion against the visible hand
centre. That is an estimate no depth-based step can beat on average: it knows which pixels
are the hand's. With the raw tracker's own hits added (a step that kept every right guess
and only those) it bounds the cell's INFERRED hands from above.

    python -m kinhand_ros.evaluation.matrix_ceiling [CELL ...]    # default: the walk cells
"""

import argparse
import sys
from dataclasses import dataclass
from typing import Iterable, Optional

import numpy as np

from kinhand_ros.core.joints import ARMS, TrackingState
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.evaluation import metrics
from kinhand_ros.evaluation.matrix import INFERRED_HAND_TARGET, Cell, matrix_cells
from kinhand_ros.sim.person import HAND_PART
from kinhand_ros.sim.scene import generate, part_label

# A hand pixel is left at its depth where it reads within this of its reading without
# flying pixels (the paper's criterion).
KEPT_M = metrics.TOLERANCE_M
DEFAULT_CELLS = ('walk/default', 'walk/mixed_near', 'walk/mixed_far', 'walk/mixed_wide')


@dataclass(frozen=True)
class HandCeiling:
    """One INFERRED hand: its pixels and what they allow.

    Attributes:
        frame: the frame's index.
        side: 'left' or 'right'.
        visible: the hand's visible pixels.
        kept: those left at their depth.
        own_right: the mean of the kept pixels meets the paper's criterion.
        raw_right: the raw tracker's INFERRED hand meets it.
    """

    frame: int
    side: str
    visible: int
    kept: int
    own_right: bool
    raw_right: bool


def hand_ceiling(hand_mask: np.ndarray, depth_m: np.ndarray, clean_m: np.ndarray,
                 intrinsics: Intrinsics, centre: np.ndarray) -> tuple[int, bool]:
    """The hand's pixels left at their depth, and whether their mean meets the criterion.

    Args:
        hand_mask: (H, W) bool, the hand's visible pixels.
        depth_m: (H, W) the frame's depth in metres (0: no reading).
        clean_m: (H, W) the same frame's depth without flying pixels.
        intrinsics: the depth image's intrinsics.
        centre: (3,) the visible hand centre (the paper's truth).

    Returns:
        The number of kept pixels and whether their mean lies within the paper's 2 cm on
        every axis (False where none is kept).
    """
    kept = hand_mask & (depth_m > 0.0) & (np.abs(depth_m - clean_m) <= KEPT_M)
    rows, cols = np.nonzero(kept)
    if not len(rows):
        return 0, False
    mean = intrinsics.back_project(cols, rows, depth_m[rows, cols]).mean(axis=0)
    return len(rows), bool(metrics.paper_correct(mean[None], np.asarray(centre)[None])[0])


def cell_ceiling(cell: Cell) -> list[HandCeiling]:
    """Every scored INFERRED hand of ``cell`` (the scene rendered with and without flying
    pixels, with labels)."""
    config = cell.config
    clean = config.replace(flying_pixels=False)
    found = []
    for sim_frame in generate(config, labels=True, variants=(clean,)):
        if sim_frame.truth.warmup:
            continue
        frame, intrinsics = sim_frame.frame, sim_frame.frame.intrinsics
        depth_m = frame.depth.astype(np.float64) * frame.depth_unit_m
        clean_m = sim_frame.variants[0].depth.astype(np.float64) * frame.depth_unit_m
        for skeleton in frame.skeletons:
            body = sim_frame.truth.bodies[skeleton.body_id]
            for side, chain in ARMS.items():
                if skeleton.states[chain.hand] != TrackingState.INFERRED:
                    continue
                truth = body.hands[side]
                mask = sim_frame.labels == part_label(body.slot, HAND_PART[side])
                kept, own_right = hand_ceiling(mask, depth_m, clean_m, intrinsics,
                                               truth.visible_centre)
                raw_right = bool(metrics.paper_correct(
                    skeleton.positions[chain.hand][None], truth.visible_centre[None])[0])
                found.append(HandCeiling(sim_frame.truth.index, side.value, int(mask.sum()),
                                         kept, own_right, raw_right))
    return found


def summary(name: str, hands: list[HandCeiling]) -> str:
    """One line: the cell's INFERRED hands, those with at most one kept pixel, the own-pixel
    estimate's hits and, with the raw tracker's hits, the ceiling against the target."""
    count = len(hands)
    own = sum(hand.own_right for hand in hands)
    either = sum(hand.own_right or hand.raw_right for hand in hands)
    blind = sum(hand.kept <= 1 for hand in hands)
    blind_missed = sum(hand.kept <= 1 and not hand.raw_right for hand in hands)
    needed = int(np.ceil(INFERRED_HAND_TARGET / 100.0 * count)) if count else 0
    return (f'{name:22} INFERRED {count:3d}  <=1 pixel at its depth {blind:3d} '
            f'({blind_missed} with the tracker off)  own pixels {own:3d} '
            f'({100.0 * own / max(count, 1):5.1f}%)  or raw {either:3d} '
            f'({100.0 * either / max(count, 1):5.1f}%)  92% needs {needed}')


def main(argv: Optional[Iterable[str]] = None) -> int:
    """Print the ceiling of the named cells (the walk cells by default)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('cells', nargs='*', default=list(DEFAULT_CELLS))
    args = parser.parse_args(None if argv is None else list(argv))
    cells = {cell.name: cell for cell in matrix_cells()}
    unknown = [name for name in args.cells if name not in cells]
    if unknown:
        parser.error(f'no such cell: {", ".join(unknown)}')
    for name in args.cells:
        print(summary(name, cell_ceiling(cells[name])), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
