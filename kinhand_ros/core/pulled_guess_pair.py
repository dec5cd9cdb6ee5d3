"""Whether the tracker's hand and wrist guesses move as one pair pulled toward one point.

``pulled_hand_direction`` takes the hand's direction from the tracker's wrist-to-hand guess:
right only where both guesses are pulled alike toward one point, so that their offset is the
true one shortened. A tracker's guesses need not be: each may drift by its own share, and
INFERRED joints jitter. The evidence over time tells: a pair pulled alike turns with the arm,
a few degrees a frame, and its gap shrinks smoothly; a jittered pair's offset turns 20 degrees
and more a frame (1.5 cm of jitter a joint against a gap of a few centimetres), its gap jumps.
``GuessPair`` keeps the last frame's offset and calls the pair steady where this frame's lies
within ``MAX_OFFSET_STEP_M`` of it (a bound on both the turn and the change of the gap) on
``MIN_STEADY_FRAMES`` frames in a row.
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from kinhand_ros.core.joints import ArmChain
from kinhand_ros.core.types import BodySkeleton
from kinhand_ros.core.vector3 import all_finite, norm

# How far the guesses' hand-minus-wrist offset may move from the last frame's (metres), and
# on how many frames in a row: the arm's motion and the tracker's own noise move a pair pulled
# alike less (real depth, seed 13: 2 of 3 such pairs within 1.5 cm, half within 0.9 cm); a
# jitter of 1.5 cm an axis on each joint moves it 4-5 cm, now and then less than 2.5 cm once
# but seldom twice in a row (with that jitter, seeds 13 and 14: 14 and 11 of 215 and 235
# pairs pass; 1.5 cm on one frame: 7 and 11, cost 4 hands on seed 14).
MAX_OFFSET_STEP_M = 0.025
MIN_STEADY_FRAMES = 2
# The last frame's offset is compared only if it is at most this old (seconds).
MAX_FRAME_GAP_S = 0.1


@dataclass
class GuessPair:
    """The tracker's last hand-minus-wrist guess offset of one arm, and whether it held."""

    stamp_s: float = -math.inf
    offset: Optional[np.ndarray] = None
    steady: bool = False
    # How many frames in a row the offset moved within the bound.
    frames: int = 0

    def observe(self, skeleton: BodySkeleton, chain: ArmChain, usable: np.ndarray,
                stamp_s: float) -> bool:
        """Take this frame's guesses; whether the pair moved as one since the last frame.

        Args:
            skeleton: the body as the tracker reported it.
            chain: the arm's joints.
            usable: (25,) which joints are usable.
            stamp_s: the frame's time (a second look at the same frame repeats the answer).

        Returns:
            Whether on each of the last ``MIN_STEADY_FRAMES`` frames the offset was
            ``steady_offset`` to the one of the frame before, at most ``MAX_FRAME_GAP_S``
            older.
        """
        if stamp_s == self.stamp_s:
            return self.steady
        offset = None
        if usable[chain.hand] and usable[chain.wrist]:
            offset = skeleton.positions[chain.hand] - skeleton.positions[chain.wrist]
            offset = offset if all_finite(offset) else None
        last = self.offset if 0.0 < stamp_s - self.stamp_s <= MAX_FRAME_GAP_S else None
        held = offset is not None and last is not None and steady_offset(last, offset)
        self.frames = self.frames + 1 if held else 0
        self.steady = self.frames >= MIN_STEADY_FRAMES
        self.stamp_s, self.offset = stamp_s, offset
        return self.steady


def steady_offset(last: np.ndarray, offset: np.ndarray) -> bool:
    """Whether ``offset`` lies within ``MAX_OFFSET_STEP_M`` of ``last`` (it turned and its
    length changed only a little)."""
    return norm(offset - last) <= MAX_OFFSET_STEP_M
