"""Each hand's track over time: the last corrected hand and its velocity.

The track is a seed and a gate for the hand search: a hand moves at most a few metres a
second, so it does not jump 30 cm in 33 ms. It forgets itself after a gap. It also keeps the
tracker's own last hand guess: a guess that has not moved at all since the last frame is a
frozen one (a tracker holding the last position it saw), whatever the hand did, and so is one
that jitters about where it stood (``frozen_guess``).
"""

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Optional

import numpy as np

from kinhand_ros.core.frozen_guess import FrozenGuess
from kinhand_ros.core.vector3 import all_finite

if TYPE_CHECKING:
    from kinhand_ros.core.hand_bend import HandBend

# The fastest a hand moves (a punch, a throw), metres per second.
MAX_HAND_SPEED_MPS = 4.0
# The gate never shrinks below this (the hand's own size and the depth noise, and a real
# hand's speed between two frames: real depth, subjects 1-4, INFERRED hands 50.3 -> 50.5%
# and wrists 54.5 -> 54.3 mm from 0.10 m; 0.07 m changes nothing; the matrix and the sim
# scenes are the same either way).
MIN_GATE_M = 0.15
# A track older than this predicts nothing.
MAX_TRACK_AGE_S = 0.5
# Share of the measured velocity kept per update (the rest is the previous velocity).
_VELOCITY_GAIN = 0.5
# The prediction uses this share of the velocity (a hand decelerates at the end of a move).
_PREDICTION_DAMPING = 0.5


@dataclass
class HandTrack:
    """One hand's track.

    Attributes:
        position: (3,) the last corrected hand, or None before the first.
        velocity: (3,) its smoothed velocity, metres per second.
        stamp_s: when ``position`` was measured.
        guess: (3,) the tracker's hand joint at the last ``guess_moved`` call, or None.
        bend: the hand's bend at the wrist at the last all-TRACKED frame
            (``hand_bend.HandBend``), or None.
        last_guess: (3,) the tracker's hand joint at the last ``guess_held`` call, or None.
        coasted: how many updates in a row took the track's own hand (``coast``).
        guess_test: whether the tracker's INFERRED hand guess is frozen, under its jitter
            (``frozen_guess.FrozenGuess``); ``frozen_stamp_s`` and ``frozen`` the frame it
            last answered for and its answer.
    """

    position: Optional[np.ndarray] = None
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    stamp_s: float = float('nan')
    guess: Optional[np.ndarray] = None
    bend: Optional['HandBend'] = None
    last_guess: Optional[np.ndarray] = None
    coasted: int = 0
    guess_test: FrozenGuess = field(default_factory=FrozenGuess)
    frozen_stamp_s: float = float('nan')
    frozen: bool = False

    def guess_frozen(self, guess: np.ndarray, tracked: bool, elbow: Optional[np.ndarray],
                     stamp_s: float) -> bool:
        """Whether the tracker's hand ``guess`` at ``stamp_s`` is a frozen INFERRED guess
        (``frozen_guess.FrozenGuess``, with the arm's TRACKED ``elbow`` or None; a second
        call for the same frame repeats the answer)."""
        if stamp_s != self.frozen_stamp_s:
            self.frozen = self.guess_test.observe(guess, tracked, elbow)
            self.frozen_stamp_s = stamp_s
        return self.frozen

    def guess_moved(self, guess: np.ndarray) -> bool:
        """Whether the tracker's hand ``guess`` differs from the one it gave last time.

        A tracker's live joints always carry some noise; one that repeats its joint to the
        last bit holds a frozen position. The first guess seen counts as moved.
        """
        guess = np.asarray(guess, dtype=np.float64)
        moved = self.guess is None or not _equal(guess, self.guess)
        self.guess = guess.copy()
        return moved

    def guess_held(self, guess: np.ndarray) -> bool:
        """Whether the tracker's hand ``guess`` repeats, to the last bit, the one of the last
        call (made once a frame): a frozen guess (False for the first)."""
        guess = np.asarray(guess, dtype=np.float64)
        held = self.last_guess is not None and _equal(guess, self.last_guess)
        self.last_guess = guess.copy()
        return held

    def predict(self, stamp_s: float) -> Optional[np.ndarray]:
        """Where the hand is expected at ``stamp_s``, or None without a recent track."""
        if self.position is None:
            return None
        elapsed = stamp_s - self.stamp_s
        if not (0.0 <= elapsed <= MAX_TRACK_AGE_S):
            return None
        # position + (damping * elapsed) * velocity, in Python floats (the same double
        # operations per element as numpy's, without two ufunc calls).
        scale = _PREDICTION_DAMPING * elapsed
        x, y, z = self.position.tolist()
        velocity_x, velocity_y, velocity_z = self.velocity.tolist()
        return np.array((x + scale * velocity_x, y + scale * velocity_y, z + scale * velocity_z))

    def gate(self, stamp_s: float) -> float:
        """How far from the prediction the hand can be at ``stamp_s``, metres."""
        elapsed = max(stamp_s - self.stamp_s, 0.0) if self.position is not None else 0.0
        return max(MIN_GATE_M, MAX_HAND_SPEED_MPS * elapsed)

    def update(self, position: np.ndarray, stamp_s: float) -> None:
        """Take ``position`` as the hand at ``stamp_s``."""
        position = np.asarray(position, dtype=np.float64)
        if not all_finite(position):
            return
        elapsed = stamp_s - self.stamp_s
        if self.position is not None and 0.0 < elapsed <= MAX_TRACK_AGE_S:
            # velocity + gain * ((position - last) / elapsed - velocity), in Python floats
            # (numpy's double operations per element, in its order, without five ufuncs).
            x, y, z = position.tolist()
            last_x, last_y, last_z = self.position.tolist()
            velocity_x, velocity_y, velocity_z = self.velocity.tolist()
            gain = _VELOCITY_GAIN
            self.velocity = np.array((
                velocity_x + gain * ((x - last_x) / elapsed - velocity_x),
                velocity_y + gain * ((y - last_y) / elapsed - velocity_y),
                velocity_z + gain * ((z - last_z) / elapsed - velocity_z)))
        else:
            self.velocity = np.zeros(3)
        self.position = position.copy()
        self.stamp_s = stamp_s
        self.coasted = 0

    def coast(self, position: np.ndarray, stamp_s: float) -> None:
        """Take ``position``, a hand the track gave itself (its last one, or its prediction
        for ``stamp_s``), as the hand; ``coasted`` counts such updates in a row."""
        coasted = self.coasted
        self.update(position, stamp_s)
        self.coasted = coasted + 1

    def reset(self) -> None:
        """Forget the track."""
        self.position = None
        self.velocity = np.zeros(3)
        self.stamp_s = float('nan')
        self.guess = None
        self.bend = None
        self.last_guess = None
        self.coasted = 0
        self.guess_test = FrozenGuess(repeats=self.guess_test.repeats)
        self.frozen_stamp_s, self.frozen = float('nan'), False


def _equal(first: np.ndarray, second: np.ndarray) -> bool:
    """``np.array_equal(first, second)``; for two 3-vectors, their Python floats compared
    (``tolist`` makes new float objects, so a NaN equals nothing, as in numpy), without the
    ufunc and the reduction."""
    if first.shape == (3,) and second.shape == (3,):
        return first.tolist() == second.tolist()
    return bool(np.array_equal(first, second))
