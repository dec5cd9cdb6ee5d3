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
them (the protocol pulls both joints toward the hip). Cut along it (``cut_along_guess``):
INFERRED hands 812 -> 838 of 1244 (seed 13) and 789 -> 832 of 1320 (seed 14).
``hand_along_pulled_guess`` cuts so, as a step of the lost hand's review, the hands three
later steps placed beside such a wrist (``_PLACED``), not the paper's searched hands nor the
followed arm's ends: 838 -> 846 (seed 13) and 832 -> 844 (seed 14). With the arm's ends too
it made 846 and 856, but the simulator's crossing scene lost 4 of 241 INFERRED hands.

A tracker's guesses need not be pulled alike (each its own share, jitter): the direction is
taken only where the pair moved as one over the last frames (``pulled_guess_pair``). With
each INFERRED joint its own share and 1.5 cm of jitter an axis a frame, the ungated step cost
hands (616 -> 605, 713 -> 693 against the step left out); gated, 617 and 713, while the
protocol keeps 839 of 846 (seed 13) and 831 of 844 (seed 14).
"""

from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.arm_state import estimate
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.pulled_wrist import UNPULLED
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method
from kinhand_ros.core.vector3 import norm

REASON = 'hand_along_pulled_guess'
# Hands a later step placed from the wrist, not the paper's search around the hand (the
# simulator's searched hands are right where an INFERRED guess's direction is not:
# desk_reach/palm, its tracker's hand at the palm, lost 69 of 142 when those were cut too).
_PLACED = ('search_slid_past_hand', 'search_at_carried_bend', 'tracker_hand_on_track')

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
                          wrist: JointEstimate, steady: bool) -> Optional[np.ndarray]:
    """The unit direction from the tracker's wrist guess to its hand guess, or None.

    Args:
        skeleton: the body as the tracker reported it.
        usable: (25,) which joints are usable.
        chain: the arm's joints.
        wrist: the arm's corrected wrist.
        steady: whether the guesses moved as one pair since the last frame
            (``pulled_guess_pair.GuessPair.observe``).

    Returns:
        The direction where the pair is steady, the corrected wrist is the tracker's guess
        taken back from the pull (reason ``UNPULLED``), both the hand and the wrist are lost
        (not TRACKED) and usable, and their guesses lie ``MIN_GUESS_GAP_M`` to
        ``MAX_GUESS_GAP_M`` apart; else None.
    """
    states, positions = skeleton.states, skeleton.positions
    if (not steady or wrist.reason != UNPULLED or states[chain.hand] == _TRACKED
            or states[chain.wrist] == _TRACKED or not usable[chain.hand]
            or not usable[chain.wrist]):
        return None
    offset = positions[chain.hand] - positions[chain.wrist]
    gap = norm(offset)
    return offset / gap if MIN_GUESS_GAP_M <= gap <= MAX_GUESS_GAP_M else None


def cut_along_guess(at: tuple[np.ndarray, str], skeleton: BodySkeleton, usable: np.ndarray,
                    chain: ArmChain, wrist: JointEstimate,
                    cut_along: Callable[[np.ndarray, Optional[np.ndarray]], Optional[HandCut]],
                    steady: bool) -> tuple[Optional[HandCut], str]:
    """The cut of ``inferred_hand.hand_at_wrist`` at ``at`` (a wrist and the hand's reason).

    Along ``pulled_hand_direction`` (``steady``: its gate) where there is one and a cut along
    it (reason ``REASON``), else along the forearm (the reason ``at`` gave); (None, '') without
    a cut.
    """
    direction = pulled_hand_direction(skeleton, usable, chain, wrist, steady)
    cut = None if direction is None else cut_along(at[0], direction)
    if cut is not None:
        return cut, REASON
    cut = cut_along(at[0], None)
    return (cut, at[1]) if cut is not None else (None, '')


def hand_along_pulled_guess(result: ArmResult, skeleton: BodySkeleton, usable: np.ndarray,
                            chain: ArmChain,
                            cut_along: Callable[[np.ndarray, Optional[np.ndarray]],
                                                Optional[HandCut]], steady: bool) -> ArmResult:
    """``result``, a lost hand beside an unpulled wrist cut there along the guess's direction.

    Args:
        result: the arm's result so far (its wrist the corrected one).
        skeleton: the body as the tracker reported it.
        usable: (25,) which joints are usable.
        chain: the arm's joints.
        cut_along: the paper's hand cut beyond a wrist along a unit direction.
        steady: whether the guesses moved as one pair since the last frame.

    Returns:
        ``result``, its hand the cut at the corrected wrist along ``pulled_hand_direction``
        (DEPTH_CENTROID, reason ``REASON``) where there is that direction and a cut along it
        and the hand was not already cut at that wrist; else ``result`` as it is.
    """
    if result.hand.reason not in _PLACED:
        return result
    direction = pulled_hand_direction(skeleton, usable, chain, result.wrist, steady)
    cut = None if direction is None else cut_along(result.wrist.position, direction)
    if cut is None:
        return result
    return replace(result, hand=estimate(cut.position, Method.DEPTH_CENTROID, REASON),
                   hand_pixel_count=cut.count)
