"""The tracker's INFERRED wrist put at the learned forearm length from the TRACKED elbow.

Where the depth gives no better wrist, the tracker's own INFERRED guess is passed on. That
guess is often frozen where the arm was, or pulled toward the hip, and then lies nearer to
or farther from the elbow than the forearm is long. The true wrist lies on the sphere of the
forearm's length around the elbow, so the guess is moved along its own direction from the
elbow onto that sphere. Seen from the elbow, it keeps the tracker's direction; only its
distance changes.

Moving a point from outside a ball onto the ball's surface brings it nearer to every point
of the ball, the true wrist included; a guess inside the ball moved outward is nearer to
the true wrist unless the direction is far off. On real depth (UTD-MHAD, subjects 1-4)
this lowers every subject-arm's INFERRED wrist error below the guess it starts from.

A guess that stays where it stood, within the tracker's jitter, while the arm moves, is frozen
where the arm was last seen (``WristMemory``, ``frozen_guess``): a wrist made from it is then
averaged with the wrist of the last TRACKED elbow bend carried along with the upper arm
(forward kinematics in the upper-arm frame).
Neither is reliable alone on real gestures; on real depth their mean beats the first in
every subject-arm. On the first two frozen frames the last TRACKED motion is carried on
instead (``extrapolated``); from the fourth on the guess is stale, and the bend alone is
used. The result is then checked against the depth (``frozen_on_depth``), and a blend
still standing is drawn toward the bend of the nearest recent upper-arm pose
(``pose_bend``). A guess that moves was pulled toward the body instead, and is taken back
(``pulled_wrist``). Every INFERRED wrist is last steadied toward the one put out on the
frame before (``steadied``).
"""

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Optional

import numpy as np

from kinhand_ros.core import kinematics
from kinhand_ros.core.body_region import BodyRegion
from kinhand_ros.core.frozen_guess import FrozenGuess
from kinhand_ros.core.joints import ArmChain, TrackingState
from kinhand_ros.core.pose_bend import PoseBends, toward_pose_bend
from kinhand_ros.core.pulled_wrist import UNPULLED, segment_off_share, unpull
from kinhand_ros.core.types import BodySkeleton, Intrinsics, JointEstimate, Method
from kinhand_ros.core.vector3 import all_finite, blend, norm

if TYPE_CHECKING:   # arm_state keeps a WristMemory: imported for the type only
    from kinhand_ros.core.arm_state import ArmState

# The reason of a tracker's wrist moved to the forearm length.
AT_FOREARM = 'tracker_wrist_at_forearm'
# The reason of a wrist whose tracker's guess is frozen: blended with the last elbow bend.
FROZEN = 'frozen_guess'
# The reasons of a frozen guess's wrist taken from the last TRACKED elbow bend, or from the
# last wrist put out carried with the elbow, where its segment lies better on the body.
FROZEN_BEND = 'frozen_guess_bend'
FROZEN_CARRIED = 'frozen_guess_carried'
# The reason of a wrist extrapolated on a guess's first frozen frames.
FROZEN_EXTRAPOLATED = 'frozen_guess_extrapolated'
# The last wrist put out predicts this frame's only when at most this old (3 frames at 30 Hz).
_PREDICTION_AGE_S = 0.1
# The weight of this frame's INFERRED wrist estimate against the predicted one (``steadied``).
# Real depth, subjects 1-4, INFERRED wrist mean: 0.6 56.6, 0.7 55.2, 0.75 55.0, 0.8 54.5,
# 0.85 54.6, 0.9 55.6, 1.0 56.6 mm; the matrix's INFERRED wrists stay below the raw
# tracker's (desk_reach/close 10.4 -> 10.6 mm against 11.0, walk/close 16.3 -> 16.1).
_STEADY_WEIGHT = 0.8
# A guess frozen this many frames in a row is stale: the wrist is the last TRACKED elbow
# bend alone (real depth: from the fourth frozen frame on, the bend is 2-20 mm nearer the
# SDK wrist than its mean with the guess).
_STALE_FROZEN_FRAMES = 4
# On a guess's first frozen frames (fewer than this many) the wrist is extrapolated from the
# last TRACKED velocity, damped with this time constant (two frames at 30 Hz).
_EXTRAPOLATED_FRAMES = 3
_EXTRAPOLATION_S = 2.0 / 30.0
_TRACKED = int(TrackingState.TRACKED)
# A guess within this of the forearm length is kept, however steady the TRACKED lengths: on
# the simulator's trackers, whose INFERRED guesses stay close, a smaller margin moves good
# guesses by the elbow's own noise (walk/close, desk_reach/close got worse at 3 cm).
_MIN_SPREAD_M = 0.05
# Enum members as plain constants (a lookup on the class costs more than the arithmetic).
_TRACKER_FALLBACK = Method.TRACKER_FALLBACK
_KINEMATICS = Method.KINEMATICS


def at_forearm(elbow: np.ndarray, wrist: np.ndarray,
               forearm_length: float) -> Optional[np.ndarray]:
    """``wrist`` moved along its direction from ``elbow`` to ``forearm_length`` from it.

    Returns:
        (3,) the moved wrist, or None when the wrist is on the elbow (no direction) or a
        value is not finite.
    """
    if not math.isfinite(forearm_length) or forearm_length <= 0.0:
        return None
    direction = kinematics.unit(np.asarray(wrist, dtype=np.float64) - elbow)
    if direction is None:
        return None
    return elbow + forearm_length * direction


@dataclass
class WristMemory:
    """What the wrist step remembers of one arm between frames.

    Attributes:
        tracked_local: (3,) the forearm's direction in the upper-arm frame on the last frame
            whose elbow and wrist were TRACKED, or None.
        guess_test: whether the tracker's INFERRED wrist guess is frozen
            (``frozen_guess.FrozenGuess``, which keeps the earlier guesses).
        previous_wrist, previous_elbow: (3,) the wrist put out and the elbow on the last
            frame the wrist step ran, or None; ``previous_stamp_s`` its time.
        frozen_frames: how many frames in a row the guess has been frozen.
        tracked_offsets: up to two ((3,) wrist minus elbow, stamp) of the last frames whose
            wrist and elbow were TRACKED, the older first.
        poses: the upper arm's and forearm's directions of the last TRACKED frames.
    """

    tracked_local: Optional[np.ndarray] = None
    guess_test: FrozenGuess = field(default_factory=FrozenGuess)
    previous_wrist: Optional[np.ndarray] = None
    previous_elbow: Optional[np.ndarray] = None
    previous_stamp_s: float = -np.inf
    frozen_frames: int = 0
    tracked_offsets: tuple = ()
    poses: PoseBends = field(default_factory=PoseBends)

    def predicted(self, elbow: np.ndarray, stamp_s: float) -> Optional[np.ndarray]:
        """The last wrist put out, carried along with the elbow since (None: that wrist is
        older than ``_PREDICTION_AGE_S``, or unknown)."""
        if (self.previous_wrist is None or not 0.0 < stamp_s - self.previous_stamp_s
                <= _PREDICTION_AGE_S):
            return None
        predicted = self.previous_wrist + (elbow - self.previous_elbow)
        return predicted if all_finite(predicted) else None

    def put_out(self, wrist: np.ndarray, elbow: np.ndarray, stamp_s: float) -> None:
        """Remember the wrist put out on this frame, with its elbow."""
        self.previous_wrist, self.previous_elbow = wrist.copy(), elbow.copy()
        self.previous_stamp_s = stamp_s

    def observe(self, skeleton: BodySkeleton, chain: ArmChain,
                upper_frame: Optional[np.ndarray], stamp_s: float = 0.0) -> bool:
        """Remember this frame's wrist (taken at ``stamp_s``); True when the tracker's
        INFERRED guess is frozen."""
        states, positions = skeleton.states, skeleton.positions
        guess = positions[chain.wrist]
        elbow = positions[chain.elbow] if states[chain.elbow] == _TRACKED else None
        frozen = self.guess_test.observe(guess, states[chain.wrist] == _TRACKED, elbow)
        self.frozen_frames = self.guess_test.frames
        if states[chain.wrist] == _TRACKED:
            if states[chain.elbow] == _TRACKED and upper_frame is not None:
                local = kinematics.forearm_local(upper_frame, positions[chain.elbow], guess)
                self.tracked_local = local if local is not None else self.tracked_local
                if local is not None:
                    self.poses.add(upper_frame, local)
            if states[chain.elbow] == _TRACKED:
                self.tracked_offsets = (self.tracked_offsets[-1:]
                                        + ((guess - positions[chain.elbow], stamp_s),))
        return frozen


def unfreeze(wrist: JointEstimate, skeleton: BodySkeleton, chain: ArmChain,
             memory: WristMemory, upper_frame: Optional[np.ndarray],
             forearm_length: Optional[float]) -> JointEstimate:
    """The wrist estimate of an arm whose tracker's guess is frozen, blended with the wrist of
    the last TRACKED elbow bend (see the module docstring): their mean, or the bend alone
    once the guess has been frozen ``_STALE_FROZEN_FRAMES`` frames in a row.

    Only an estimate made from the tracker's guess (passed on, or put at the forearm
    length) is blended: a wrist found in the depth or by the swing table is not stale. It is
    unchanged too when that bend, the upper arm or the forearm length is unknown, or the
    elbow is not TRACKED.
    """
    from_tracker = wrist.method == _TRACKER_FALLBACK or wrist.reason == AT_FOREARM
    if (not from_tracker or memory.tracked_local is None or upper_frame is None
            or forearm_length is None or skeleton.states[chain.elbow] != _TRACKED):
        return wrist
    bent = kinematics.wrist_from_local(skeleton.positions[chain.elbow], upper_frame,
                                       memory.tracked_local, forearm_length)
    if bent is None or not all_finite(bent):
        return wrist
    guess_weight = 0.5 if memory.frozen_frames < _STALE_FROZEN_FRAMES else 0.0
    return JointEstimate(blend(wrist.position, bent, guess_weight), _KINEMATICS, FROZEN)


def settle_inferred_wrist(wrist: JointEstimate, skeleton: BodySkeleton, chain: ArmChain,
                          usable: np.ndarray,
                          forearm: kinematics.ForearmLengthEstimator) -> JointEstimate:
    """The wrist estimate, with a passed-on INFERRED tracker wrist put at the forearm length.

    Only the tracker's own guess of a wrist it did not track (``TRACKER_FALLBACK``) is
    moved, only from a TRACKED elbow once the forearm length is learned, and only where the
    guess lies farther from that length than the TRACKED lengths themselves scatter (a
    guess within the tracker's own noise is as good as any point on the sphere). The moved
    wrist is forward kinematics along the tracker's direction (``KINEMATICS``, reason
    ``AT_FOREARM``); every other estimate is returned as it is.
    """
    states = skeleton.states
    if (wrist.method != _TRACKER_FALLBACK or states[chain.wrist] == _TRACKED
            or states[chain.elbow] != _TRACKED or not usable[chain.elbow]
            or not usable[chain.wrist]):
        return wrist
    length, spread = forearm.trusted_length(), forearm.spread()
    if length is None or spread is None:
        return wrist
    elbow, guess = skeleton.positions[chain.elbow], skeleton.positions[chain.wrist]
    if abs(norm(guess - elbow) - length) <= max(spread, _MIN_SPREAD_M):
        return wrist
    moved = at_forearm(elbow, guess, length)
    if moved is None or not all_finite(moved):
        return wrist
    return JointEstimate(moved, _KINEMATICS, AT_FOREARM)


def frozen_on_depth(wrist: JointEstimate, skeleton: BodySkeleton, chain: ArmChain,
                    memory: WristMemory, upper_frame: Optional[np.ndarray],
                    forearm_length: Optional[float], region: BodyRegion,
                    intrinsics: Intrinsics, predicted: Optional[np.ndarray]) -> JointEstimate:
    """The wrist of a frozen guess whose segment from the elbow lies best on the body.

    A frozen guess says nothing of where the arm went; the depth does. Of the estimate, the
    wrist of the last TRACKED elbow bend carried with the upper arm, and the last wrist put
    out carried with the elbow (``predicted``), the one whose elbow-to-wrist segment lies
    least off the body (``pulled_wrist.segment_off_share``) is kept, the earlier on a tie.
    On real depth (UTD-MHAD, subjects 1-4) this lowers the INFERRED wrist mean from 63.6 to
    59.5 mm, and no matrix cell changes for the worse.

    Returns:
        The estimate, or a ``KINEMATICS`` wrist with reason ``FROZEN_BEND`` or
        ``FROZEN_CARRIED``; the estimate where the elbow is not TRACKED.
    """
    elbow = skeleton.positions[chain.elbow]
    if skeleton.states[chain.elbow] != _TRACKED or not all_finite(wrist.position):
        return wrist
    candidates = [(wrist.position, None)]
    if memory.tracked_local is not None and upper_frame is not None and forearm_length:
        bent = kinematics.wrist_from_local(elbow, upper_frame, memory.tracked_local,
                                           forearm_length)
        if bent is not None and all_finite(bent):
            candidates.append((bent, FROZEN_BEND))
    if predicted is not None:
        candidates.append((predicted, FROZEN_CARRIED))
    shares = [segment_off_share(region, intrinsics, elbow, position)
              for position, _ in candidates]
    position, reason = candidates[int(np.argmin(shares))]
    return wrist if reason is None else JointEstimate(position.copy(), _KINEMATICS,
                                                      reason)


def steadied(wrist: JointEstimate, skeleton: BodySkeleton, chain: ArmChain,
             predicted: Optional[np.ndarray]) -> JointEstimate:
    """An INFERRED wrist blended with the predicted one: a wrist does not jump.

    The estimate takes ``_STEADY_WEIGHT`` and the last wrist put out, carried with the
    TRACKED elbow (``predicted``), the rest: a first-order filter over the INFERRED spell,
    which starts from the last TRACKED wrist. On real depth (UTD-MHAD, subjects 1-4) the
    estimates made from a frozen or passed-on guess and from the followed arm each jump by
    several centimetres a frame; the blend lowers the INFERRED wrist mean (56.6 mm
    without it, 54.5 mm with it). A wrist taken back from a pull (``pulled_wrist.UNPULLED``,
    15 mm off there) is left as it is, as is every wrist without a prediction or a TRACKED
    elbow.

    Returns:
        The blend (``KINEMATICS`` where it was the tracker's own value, the reason kept),
        or ``wrist`` unchanged.
    """
    if (predicted is None or wrist.reason == UNPULLED
            or skeleton.states[chain.wrist] == _TRACKED
            or skeleton.states[chain.elbow] != _TRACKED
            or not all_finite(wrist.position)):
        return wrist
    method = _KINEMATICS if wrist.method == _TRACKER_FALLBACK else wrist.method
    return JointEstimate(blend(wrist.position, predicted, _STEADY_WEIGHT), method, wrist.reason)


def extrapolated(wrist: JointEstimate, skeleton: BodySkeleton, chain: ArmChain,
                 memory: WristMemory, forearm_length: Optional[float],
                 stamp_s: float) -> JointEstimate:
    """The wrist of a guess frozen only a frame or two: the last TRACKED forearm moved on at
    its last TRACKED velocity (damped), at the forearm length from the TRACKED elbow.

    Right after the tracker loses a wrist, the arm still moves as it did: on real depth
    (UTD-MHAD, subjects 1-4) on the first two frozen frames this wrist is 49 mm from the
    SDK wrist against 57 mm for the blend with the last bend; later it overshoots.

    Returns:
        A ``KINEMATICS`` wrist (reason ``FROZEN_EXTRAPOLATED``), or ``wrist`` unchanged
        from the third frozen frame on, without two TRACKED frames within 0.1 s of each
        other and 0.2 s of now, without a forearm length, or where the elbow is not TRACKED.
    """
    if (memory.frozen_frames >= _EXTRAPOLATED_FRAMES or len(memory.tracked_offsets) < 2
            or not forearm_length or skeleton.states[chain.elbow] != _TRACKED):
        return wrist
    (first, first_s), (last, last_s) = memory.tracked_offsets
    if not (0.0 < last_s - first_s <= _PREDICTION_AGE_S
            and 0.0 < stamp_s - last_s <= 2 * _PREDICTION_AGE_S):
        return wrist
    velocity = (last - first) / (last_s - first_s)
    reach = _EXTRAPOLATION_S * (1.0 - np.exp(-(stamp_s - last_s) / _EXTRAPOLATION_S))
    direction = kinematics.unit(last + reach * velocity)
    if direction is None or not all_finite(direction):
        return wrist
    return JointEstimate(skeleton.positions[chain.elbow] + forearm_length * direction,
                         _KINEMATICS, FROZEN_EXTRAPOLATED)


def final_wrist(wrist: JointEstimate, skeleton: BodySkeleton, chain: ArmChain,
                usable: np.ndarray, state: 'ArmState', upper_frame: Optional[np.ndarray],
                hand: JointEstimate, region: BodyRegion, intrinsics: Intrinsics,
                stamp_s: float) -> JointEstimate:
    """The arm's wrist estimate once the tracker's INFERRED guess is accounted for.

    A passed-on guess is put at the forearm length (``settle_inferred_wrist``); then a
    frozen guess is blended with the last TRACKED elbow bend (``unfreeze``), on its first
    frames extrapolated from the last TRACKED motion (``extrapolated``), and checked against
    the depth (``frozen_on_depth``) and drawn toward the nearest pose's bend
    (``pose_bend.toward_pose_bend``), and a moving one taken back from the body where the
    depth bears it out (``pulled_wrist.unpull``, which also weighs how far each candidate
    lies from the last wrist put out). Last, the wrist is blended with the predicted one
    (``steadied``).
    """
    memory, elbow = state.wrist_memory, skeleton.positions[chain.elbow]
    # The wrist put out on the last frame, carried with the elbow: put_out below replaces it.
    predicted = memory.predicted(elbow, stamp_s)
    wrist = settle_inferred_wrist(wrist, skeleton, chain, usable, state.forearm)
    if memory.observe(skeleton, chain, upper_frame, stamp_s):
        length = state.forearm.length()
        wrist = unfreeze(wrist, skeleton, chain, memory, upper_frame, length)
        wrist = extrapolated(wrist, skeleton, chain, memory, length, stamp_s)
        wrist = frozen_on_depth(wrist, skeleton, chain, memory, upper_frame, length, region,
                                intrinsics, predicted)
        wrist = toward_pose_bend(wrist, skeleton, chain, memory.poses, upper_frame, length,
                                 FROZEN)
    else:
        wrist = unpull(wrist, skeleton, chain, usable, state.forearm, hand, region,
                       intrinsics, predicted)
    wrist = steadied(wrist, skeleton, chain, predicted)
    if all_finite(wrist.position):
        memory.put_out(wrist.position, elbow, stamp_s)
    return wrist
