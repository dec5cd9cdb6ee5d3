"""The hand's bend at the wrist, carried from the last TRACKED frame to a lost hand.

The paper's hand is cut beyond the wrist along the hand's own direction (wrist toward the
hand joint), and on real depth that direction lies a median 37 degrees off the forearm.
Where the tracker loses the hand its hand joint says nothing of that direction (it froze or
drifted), but a hand does not bend at the wrist as fast as the arm moves: the hand's
direction at the last frame whose elbow, wrist and hand were all TRACKED, turned with the
forearm (the smallest rotation taking that frame's forearm onto this one's), is carried for
a short while (the hand track's ``MAX_TRACK_AGE_S``).

It places the hand where a frozen guess seemed borne out by the depth
(``tracker_hand_agrees``, ``inferred_hand``): a guess frozen where the hand was last seen
agrees with the paper's search that started from it, so their agreement proves nothing.
Real depth, subjects 1-4: 44 such INFERRED hands, 20 right against 41 cut along the carried
bend (the forearm: 22); the matrix has none that changes.

It also places a lost hand found by the paper's own search (reason '') where the carried
bend lies more than ``MIN_SEARCH_BEND_DEG`` (20 degrees) off the forearm: the search looks
along the forearm, and a hand bent that far at the wrist lies off that line. Only a part of
a hand (29 to under 125 cm^2 of surface seen from the camera, its pixels at its depth; more
hold the whole hand, whose centroid the search has) found less than 10 cm beyond the wrist
along the forearm (farther out, the hand reaches along the forearm: the bend has
straightened). The surface, not the pixel count, so that the rule means the same at every
distance and camera: counted in pixels (30 to 129 at 320x240) it gained 4 real hands more
(709 against 705 of 1244) but would never see a near Kinect v2's hand, 400-1500 pixels.
Real depth, subjects 1-4: of the 334 INFERRED search hands 104 are right, and the misses
are mostly the search centred on a wrist 6 cm or more off the SDK's (78), hands found 4 cm
or more too far out along the forearm (56), or at another depth (48). Measured (run.sh):
INFERRED hands 671 -> 696 of 1244 (s1 left +8, s2 left +2, s2 right +1, s3 left +7, s4 left
+7; act 9 -1), the matrix and the four sim scenes' hand scores unchanged. Without the pixel
band and the 10 cm, the sim scenes lose (the bend over 20 degrees alone: paper INFERRED
93.5 -> 88.3%, the walk cells up to -7; with 30 pixels: out_of_plane 97.4 -> 86.2%,
two_bodies 80.4 -> 68.6%: their visible hand lies 11-18 cm out); without the 130 pixels act
19 loses 2 (real +18). At 10 and 15 degrees the matrix's desk cells lose 59 and 5 (their
hands hang nearly straight). Cut along the carried bend everywhere, 87 more real ones are
right and 35 fewer, but the desk cells lose up to 93 (their hand is the visible centre,
8-12 cm beyond the wrist), even where the guess is frozen (desk_reach/freeze -21).
"""

import math
from dataclasses import dataclass, replace
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.hand_track import MAX_TRACK_AGE_S, HandTrack
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.near_wrist_search import beyond
from kinhand_ros.core.types import ArmResult, BodySkeleton, Intrinsics, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, cross, norm

# Directions shorter than these (joints on top of each other) are unknown.
_MIN_HAND_M = 0.01
_MIN_FOREARM_M = 0.05
_TRACKED = int(TrackingState.TRACKED)
# The reason of the hands cut along the carried bend, and of the hands they replace.
BENT_REASON = 'hand_at_carried_bend'
SEARCH_BENT_REASON = 'search_at_carried_bend'
_AGREED_REASON = 'tracker_hand_agrees'
# A search's hand is cut along a carried bend at least this far off the forearm, where the
# search found from MIN to under MAX of the hand's surface (m^2, seen from the camera: a whole
# open hand is about 0.015) less than this far beyond the wrist. The real-depth recordings'
# hands lie about 2.8 m from a Kinect v1 at 320x240 (a pixel there is about 0.96 cm^2): the
# bounds are 30 and 130 of its pixels.
MIN_SEARCH_BEND_DEG = 20.0
MIN_SEARCH_AREA_M2 = 0.0029
MAX_SEARCH_AREA_M2 = 0.0125
MAX_SEARCH_BEYOND_M = 0.10
_MAX_SEARCH_BEND_COSINE = math.cos(math.radians(MIN_SEARCH_BEND_DEG))


@dataclass(frozen=True)
class HandBend:
    """The hand's and the forearm's unit directions at one TRACKED frame.

    Attributes:
        hand: (3,) unit direction from the wrist toward the hand joint.
        forearm: (3,) unit direction from the elbow toward the wrist.
        stamp_s: when they were seen.
    """

    hand: np.ndarray
    forearm: np.ndarray
    stamp_s: float


def bend_of(elbow: np.ndarray, wrist: np.ndarray, hand: np.ndarray,
            stamp_s: float) -> Optional[HandBend]:
    """The bend of TRACKED joints (None where the forearm or the hand is too short)."""
    forearm = _unit(np.asarray(wrist, np.float64) - np.asarray(elbow, np.float64),
                    _MIN_FOREARM_M)
    direction = _unit(np.asarray(hand, np.float64) - np.asarray(wrist, np.float64), _MIN_HAND_M)
    if forearm is None or direction is None:
        return None
    return HandBend(direction, forearm, float(stamp_s))


def hand_at_bend(track: HandTrack, skeleton: BodySkeleton, usable: np.ndarray,
                 chain: ArmChain, result: ArmResult, stamp_s: float,
                 cut_along: Callable[[np.ndarray, np.ndarray], Optional[HandCut]],
                 intrinsics: Optional[Intrinsics] = None) -> ArmResult:
    """Keep an all-TRACKED arm's bend; cut a frozen guess's agreed hand, or a lost hand of the
    paper's search where the bend lies far off the forearm, along the carried one.

    Args:
        track: the hand's track (its bend, and the tracker's last hand guess).
        skeleton: the body's skeleton.
        usable: (25,) which joints are usable.
        chain: the arm's joints.
        result: the arm's result so far (its wrist is the corrected one).
        stamp_s: this frame's time.
        cut_along: the paper's hand cut beyond a wrist along a unit direction.
        intrinsics: the intrinsics of the grid the result's hand pixels were counted on (None:
            no search hand is cut along the bend).

    Returns:
        ``result``, its hand replaced where a bend at most ``MAX_TRACK_AGE_S`` old is known,
        the cut finds a hand, and the hand was a frozen guess's agreed hand (reason
        ``BENT_REASON``) or a lost hand of the search whose bend lies more than
        ``MIN_SEARCH_BEND_DEG`` off the forearm (``_bent_search_hand``; reason
        ``SEARCH_BENT_REASON``).
    """
    positions = skeleton.positions
    elbow = positions[chain.elbow]
    states = skeleton.states
    if (states[chain.elbow] == _TRACKED and usable[chain.elbow]
            and states[chain.wrist] == _TRACKED and usable[chain.wrist]
            and states[chain.hand] == _TRACKED and usable[chain.hand]):
        track.bend = bend_of(elbow, positions[chain.wrist], positions[chain.hand],
                             stamp_s) or track.bend
    bend, wrist = track.bend, result.wrist.position
    held = track.guess_held(positions[chain.hand])
    frozen = track.guess_frozen(positions[chain.hand], states[chain.hand] == _TRACKED,
                                elbow if states[chain.elbow] == _TRACKED else None,
                                stamp_s) or held
    if (bend is None or not 0.0 <= stamp_s - bend.stamp_s <= MAX_TRACK_AGE_S
            or not all_finite(wrist)):
        return result
    if result.hand.reason == _AGREED_REASON and frozen:
        reason = BENT_REASON
    elif (skeleton.states[chain.hand] != _TRACKED
          and intrinsics is not None and _bent_search_hand(result, bend, elbow, intrinsics)):
        reason = SEARCH_BENT_REASON
    else:
        return result
    direction = carried_direction(bend, elbow, wrist)
    cut = None if direction is None else cut_along(wrist, direction)
    if cut is None:
        return result
    return replace(result, hand=JointEstimate(cut.position, Method.DEPTH_CENTROID, reason),
                   hand_pixel_count=cut.count)


def _bent_search_hand(result: ArmResult, bend: HandBend, elbow: np.ndarray,
                      intrinsics: Intrinsics) -> bool:
    """Whether ``result``'s hand is the search's own (reason ''), with ``bend`` more than
    ``MIN_SEARCH_BEND_DEG`` off the forearm, a part of a hand (``MIN_SEARCH_AREA_M2`` to under
    ``MAX_SEARCH_AREA_M2`` of surface: less is too little to place, more holds the whole hand,
    whose centroid the search has) less than ``MAX_SEARCH_BEYOND_M`` beyond the wrist along the
    forearm (a hand found farther out reaches along it: its bend has straightened)."""
    hand, wrist = result.hand, result.wrist.position
    depth = float(hand.position[2])
    area = result.hand_pixel_count * depth * depth / (intrinsics.fx * intrinsics.fy)
    if (hand.reason != '' or hand.method != Method.DEPTH_CENTROID
            or not MIN_SEARCH_AREA_M2 <= area < MAX_SEARCH_AREA_M2
            or not bent_off_forearm(bend)):
        return False
    along = beyond(elbow, wrist, hand.position)
    return along is not None and along < MAX_SEARCH_BEYOND_M


def bent_off_forearm(bend: HandBend) -> bool:
    """Whether ``bend``'s hand direction lies more than ``MIN_SEARCH_BEND_DEG`` off its forearm."""
    return float(bend.hand @ bend.forearm) < _MAX_SEARCH_BEND_COSINE


def carried_direction(bend: HandBend, elbow: np.ndarray, wrist: np.ndarray
                      ) -> Optional[np.ndarray]:
    """The hand's direction now: ``bend.hand`` turned as the forearm turned since.

    Args:
        bend: the last TRACKED frame's bend.
        elbow: (3,) the elbow now.
        wrist: (3,) the (corrected) wrist now.

    Returns:
        (3,) unit direction, or None where the forearm now is too short.
    """
    forearm = _unit(np.asarray(wrist, np.float64) - np.asarray(elbow, np.float64),
                    _MIN_FOREARM_M)
    if forearm is None:
        return None
    return _turned(bend.hand, bend.forearm, forearm)


def _turned(vector: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """``vector`` under the smallest rotation that takes unit ``start`` onto unit ``end``
    (Rodrigues' formula). ``vector3.cross`` is np.cross of 3-vectors (the same products and
    differences) without its ~20 us of axis handling."""
    axis = cross(start, end)
    sine = norm(axis)
    cosine = float(start @ end)
    if sine < 1e-9:
        return vector.copy() if cosine > 0 else -vector
    axis = axis / sine
    angle = math.atan2(sine, cosine)
    turned = (vector * math.cos(angle) + cross(axis, vector) * math.sin(angle)
              + axis * float(axis @ vector) * (1.0 - math.cos(angle)))
    return turned / norm(turned)


def _unit(vector: np.ndarray, shortest: float) -> Optional[np.ndarray]:
    length = norm(vector)
    if not math.isfinite(length) or length < shortest:
        return None
    return vector / length

