"""Whether a tracker's INFERRED guess of one joint is frozen, under the tracker's jitter.

A tracker that loses a joint often holds it where it was last seen. Some hold it to the last
bit; others (a Kinect SDK, the real-depth evaluation's ``loose`` model) hold it only near
there, with a few millimetres of noise a frame, so that the frame-to-frame step of a frozen
guess is as large as that of a slowly moving one. What tells them apart is that the jitter
does not accumulate: a frozen guess stays within a noise bound of where it stood, while a
drifting one (pulled toward the body, or moving with the arm) leaves it. A guess that stays
put while the arm does too may be right, and is not called frozen until the TRACKED elbow
has moved.

``FrozenGuess`` keeps the mean of the guesses since the joint was last TRACKED (that TRACKED
position the first) and calls the guess frozen while it lies within ``NOISE_M`` of that mean.
Once a guess has left the bound it moves, and for the rest of the INFERRED spell only a guess
that did not move since the last frame (less than ``STILL_M``) is frozen, as a tracker that
repeats its joint is. A guess repeated to within ``STILL_M`` is frozen whatever its spell,
and a tracker seen to repeat a guess so holds its guesses to the bit: from then on only a
repeated guess is frozen (a step within the bound is then a move, not jitter).
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from kinhand_ros.core.vector3 import all_finite, norm

# A guess that moved less than this since the last frame is frozen (metres).
STILL_M = 0.001
# A guess within this of the mean of its spell's guesses is frozen (metres): 5 mm of jitter
# per axis lies beyond 18 mm on 5 frames in 1000, beyond 24 mm on 4 in 100000. Real depth,
# loose model, seeds 13/14, INFERRED hands against main: 14 mm +17/+10, 18 mm +18/+13, 24 mm
# +23/+14, 30 mm +23/+14; but 24 mm costs the pulled model's seed 15 3 hands (a drift's first
# frames, before the tracker was seen to repeat a guess) and walk/mixed_wide 1, 30 mm 4 cells.
NOISE_M = 0.018
# A guess that stays put is frozen only once the TRACKED elbow moved this far from where it
# stood at the spell's start (metres): a guess standing still with the arm tells nothing.
ARM_MOVED_M = 0.04


@dataclass
class FrozenGuess:
    """What the frozen-guess test remembers of one joint's guesses.

    Attributes:
        previous: (3,) the guess on the last frame seen, or None.
        anchor_sum: (3,) the sum of the spell's guesses that stood within the bound (the last
            TRACKED position the first), or None.
        anchor_count: how many guesses ``anchor_sum`` adds up.
        moving: whether a guess of this spell left the bound.
        frames: how many frames in a row the guess has been frozen.
        repeats: whether an INFERRED guess was seen repeated (within ``STILL_M``).
        elbow_anchor: (3,) the elbow at the spell's start, or None; ``arm_moved`` whether it
            moved ``ARM_MOVED_M`` from there since.
        standing: whether the last guess seen stood where it stood (repeated, or within the
            bound of a spell whose guesses stayed there), the arm moved or not.
    """

    previous: Optional[np.ndarray] = None
    anchor_sum: Optional[np.ndarray] = None
    anchor_count: int = 0
    moving: bool = False
    frames: int = 0
    repeats: bool = False
    elbow_anchor: Optional[np.ndarray] = None
    arm_moved: bool = False
    standing: bool = False

    def observe(self, guess: np.ndarray, tracked: bool,
                elbow: Optional[np.ndarray] = None) -> bool:
        """Take this frame's guess (once a frame); whether it is a frozen INFERRED guess.

        Args:
            guess: (3,) the tracker's joint.
            tracked: whether the tracker TRACKED the joint on this frame (never frozen; it
                starts a new spell's anchor).
            elbow: (3,) the arm's TRACKED elbow, or None (not TRACKED: only a repeated guess
                is frozen).

        Returns:
            True when the joint is not TRACKED and its guess moved less than ``STILL_M``
            since the last frame, or lies within ``NOISE_M`` of the mean of its spell's
            guesses while none of them left that bound, no guess was seen repeated, and the
            elbow moved ``ARM_MOVED_M`` from where it was at the spell's start.
        """
        guess = np.asarray(guess, dtype=np.float64)
        previous, self.previous = self.previous, guess.copy()
        elbow = elbow if elbow is not None and all_finite(elbow) else None
        if tracked or not all_finite(guess):
            self._restart(guess if tracked else None, elbow)
            self.standing = False
            return False
        frozen = previous is not None and norm(guess - previous) < STILL_M
        self.repeats = self.repeats or frozen
        self.standing = frozen
        if self.anchor_sum is None:
            self._restart(guess, elbow)
        elif not self.moving and not self.repeats:
            if norm(guess - self.anchor_sum / self.anchor_count) <= NOISE_M:
                self.anchor_sum = self.anchor_sum + guess
                self.anchor_count += 1
                self.standing = True
                frozen = frozen or self._arm_moved(elbow)
            else:
                self.moving = True
        self.frames = self.frames + 1 if frozen else 0
        return frozen

    def _arm_moved(self, elbow: Optional[np.ndarray]) -> bool:
        """Whether the elbow has moved ``ARM_MOVED_M`` from where it stood at the spell's
        start, on this frame or an earlier one of the spell."""
        if self.elbow_anchor is None:
            self.elbow_anchor = None if elbow is None else elbow.copy()
        elif elbow is not None and norm(elbow - self.elbow_anchor) >= ARM_MOVED_M:
            self.arm_moved = True
        return self.arm_moved

    def _restart(self, anchor: Optional[np.ndarray], elbow: Optional[np.ndarray]) -> None:
        """Start a new spell from ``anchor`` (None: from the next guess) and ``elbow``."""
        finite = anchor is not None and all_finite(anchor)
        self.anchor_sum = anchor.copy() if finite else None
        self.anchor_count = 1 if finite else 0
        self.elbow_anchor = None if elbow is None else elbow.copy()
        self.moving = self.arm_moved = False
        self.frames = 0
