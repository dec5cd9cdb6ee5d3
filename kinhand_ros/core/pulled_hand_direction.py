"""The hand's own direction from a pulled guess, for a lost hand cut at its unpulled wrist.

A Kinect pulls a hand and a wrist it lost toward a point of the body (``pulled_wrist``): each
guess lies between the true joint and that point, by a share that grows over the episode.
Pulled together toward the same point by the same share, the guess's hand-minus-wrist is the
true one shortened, pointing the same way, however far both have drifted. Where the corrected
wrist is such a guess taken back (``pulled_wrist.UNPULLED``), the lost hand is then cut beyond
it along the guess's own hand direction rather than along the forearm: a bent hand (a raised
or swinging arm's) lies off the forearm's line.

Real depth, subjects 1-4, INFERRED drop-outs whose hand was cut at the unpulled wrist along
the forearm (``hand_at_corrected_wrist``): 198 (seed 13) and 123 (seed 14) samples, 159 and
80 of them within 2 cm; the guess's direction lay within 5 degrees of the SDK's on all of
them (the protocol pulls both joints toward the hip).
"""

from typing import Optional

import numpy as np

from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.pulled_wrist import UNPULLED
from kinhand_ros.core.types import BodySkeleton, JointEstimate
from kinhand_ros.core.vector3 import norm

# Guesses of the hand and the wrist nearer each other than this give no direction (a pull
# nearly all the way, or joints on top of each other).
MIN_GUESS_GAP_M = 0.015
# A pull toward one point shortens the guess's hand; guesses farther apart than a hand's
# wrist-to-centre distance were not pulled alike (the simulator's tracker pulls its hand
# farther than its wrist: desk_cross/sitting lost 2 of 210 hands, gaps 8.0 and 9.3 cm; real
# depth, seeds 13 and 14: 4 and 5 such samples, -1 and +2).
MAX_GUESS_GAP_M = 0.075
_TRACKED = int(TrackingState.TRACKED)


def pulled_hand_direction(skeleton: BodySkeleton, usable: np.ndarray, chain: ArmChain,
                          wrist: JointEstimate) -> Optional[np.ndarray]:
    """The unit direction from the tracker's wrist guess to its hand guess, or None.

    Args:
        skeleton: the body as the tracker reported it.
        usable: (25,) which joints are usable.
        chain: the arm's joints.
        wrist: the arm's corrected wrist.

    Returns:
        The direction where the corrected wrist is the tracker's guess taken back from the
        pull (reason ``UNPULLED``), both the hand and the wrist are lost (not TRACKED) and
        usable, and their guesses lie ``MIN_GUESS_GAP_M`` to ``MAX_GUESS_GAP_M`` apart;
        else None.
    """
    states, positions = skeleton.states, skeleton.positions
    if (wrist.reason != UNPULLED or states[chain.hand] == _TRACKED
            or states[chain.wrist] == _TRACKED or not usable[chain.hand]
            or not usable[chain.wrist]):
        return None
    offset = positions[chain.hand] - positions[chain.wrist]
    gap = norm(offset)
    return offset / gap if MIN_GUESS_GAP_M <= gap <= MAX_GUESS_GAP_M else None
