"""Collected corrector outputs beside a scene's truth, flattened into scored samples.

``OutputTable`` is filled by whoever runs the corrector (the DDS replay from its
subscriptions, the offline path from ``FrameResult``s), keyed by (stamp, body, side).
``samples`` flattens it with the truth into one row per reported body, side and frame,
so that a frame without output is a row with NaN (a miss), never a dropped row.
"""

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from kinhand_ros.core.joints import ARMS, Side
from kinhand_ros.core.types import FrameResult, Method
from kinhand_ros.sim.truth import SIDES, TruthArrays


class OutputTable:
    """Corrected hands and wrists per (frame, body, side), NaN where nothing arrived."""

    def __init__(self, truth: TruthArrays) -> None:
        shape = truth.reported.shape
        self.hand = np.full((*shape, 2, 3), np.nan)
        self.wrist = np.full((*shape, 2, 3), np.nan)
        self.latency_s = np.full((*shape, 2), np.nan)
        self._frames = {int(stamp): index for index, stamp in enumerate(truth.stamps_ns)}
        self._bodies = {int(body_id): index for index, body_id in enumerate(truth.body_ids)}
        self.unmatched = 0

    def record(self, stamp_ns: int, body_id: int, side: Side,
               hand: Optional[np.ndarray] = None, wrist: Optional[np.ndarray] = None,
               latency_s: Optional[float] = None) -> bool:
        """Store one output; returns False (and counts it) when the stamp or body is unknown.

        Non-finite positions are stored as missing.
        """
        frame = self._frames.get(int(stamp_ns))
        body = self._bodies.get(int(body_id))
        if frame is None or body is None:
            self.unmatched += 1
            return False
        s = SIDES.index(Side(side))
        if hand is not None:
            self.hand[frame, body, s] = np.asarray(hand, np.float64)
        if wrist is not None:
            self.wrist[frame, body, s] = np.asarray(wrist, np.float64)
        if latency_s is not None:
            self.latency_s[frame, body, s] = float(latency_s)
        return True

    def record_result(self, result: FrameResult, latency_s: Optional[float] = None) -> None:
        """Store the corrected arms of a core ``FrameResult`` (FAILED joints stay missing)."""
        for body in result.bodies:
            for side, arm in body.arms.items():
                hand = arm.hand.position if arm.hand.method != Method.FAILED else None
                wrist = arm.wrist.position if arm.wrist.method != Method.FAILED else None
                if hand is None and wrist is None:
                    continue
                self.record(result.stamp_ns, body.body_id, side, hand, wrist,
                            latency_s if latency_s is not None else result.core_time_s)


    def record_skeletons(self, skeletons: dict[int, dict[int, Any]],
                         latency_s: Optional[dict[int, float]] = None) -> None:
        """Store corrected skeletons: stamp_ns -> {body_id: (25, 3) positions or a tuple
        whose first item is the positions} (as ``skeleton_corrected`` delivers them).

        Args:
            skeletons: the corrected skeletons by stamp and body.
            latency_s: optional stamp_ns -> latency of that frame's output.
        """
        for stamp, bodies in skeletons.items():
            for body_id, value in bodies.items():
                positions = np.asarray(value[0] if isinstance(value, tuple) else value,
                                       np.float64)
                latency = latency_s.get(stamp) if latency_s else None
                for side in SIDES:
                    arm = ARMS[side]
                    self.record(stamp, body_id, side, positions[arm.hand], positions[arm.wrist],
                                latency)

    def record_points(self, points: dict[str, dict[int, np.ndarray]], body_id: int) -> None:
        """Store the primary body's ``hand_<side>`` / ``wrist_<side>`` outputs by stamp."""
        for side in SIDES:
            for joint in ('hand', 'wrist'):
                for stamp, position in points.get(f'{joint}_{side.value}', {}).items():
                    self.record(stamp, body_id, side, **{joint: position})


def from_replay(truth: TruthArrays, result: Any) -> OutputTable:
    """Return the outputs of a DDS replay (``kinhand_ros.evaluation.replay.ReplayResult``).

    Every body is taken from ``skeleton_corrected``. In a one-body scene the ``hand_*`` /
    ``wrist_*`` points fill frames whose corrected skeleton did not arrive (with several
    bodies a point's body is the node's primary-body choice, which the table cannot know).
    """
    table = OutputTable(truth)
    table.record_skeletons(dict(result.skeletons))
    if len(truth.body_ids) == 1 and result.points:
        points = OutputTable(truth)
        points.record_points(dict(result.points), int(truth.body_ids[0]))
        for mine, theirs in ((table.hand, points.hand), (table.wrist, points.wrist)):
            gaps = ~np.isfinite(mine).all(axis=-1)
            mine[gaps] = theirs[gaps]
    return table


@dataclass(frozen=True)
class Samples:
    """One row per reported (frame, body, side): truth, raw and corrected.

    Attributes:
        frame: (N,) frame index.
        body: (N,) body column in the truth.
        side: (N,) 0 left, 1 right.
        warmup: (N,) bool.
        state: (N,) the raw tracker's hand TrackingState.
        truth_hand: (N, 3) centre of the hand's visible surface.
        truth_wrist: (N, 3) true wrist.
        raw_hand, raw_wrist: (N, 3) the tracker's joints.
        hand, wrist: (N, 3) the corrector's output, NaN where none.
        latency_s: (N,) NaN where none.
    """

    frame: np.ndarray
    body: np.ndarray
    side: np.ndarray
    warmup: np.ndarray
    state: np.ndarray
    truth_hand: np.ndarray
    truth_wrist: np.ndarray
    raw_hand: np.ndarray
    raw_wrist: np.ndarray
    hand: np.ndarray
    wrist: np.ndarray
    latency_s: np.ndarray

    def subset(self, mask: np.ndarray) -> 'Samples':
        """Return the rows where ``mask`` is True."""
        return Samples(**{name: getattr(self, name)[mask]
                          for name in self.__dataclass_fields__})


def samples(truth: TruthArrays, outputs: OutputTable) -> Samples:
    """Flatten the truth and the outputs into one row per reported body, side and frame."""
    frames, bodies = np.nonzero(truth.reported)
    frame = np.repeat(frames, 2)
    body = np.repeat(bodies, 2)
    side = np.tile(np.arange(2), len(frames))
    hand_joint = np.array([ARMS[s].hand for s in SIDES])[side]
    wrist_joint = np.array([ARMS[s].wrist for s in SIDES])[side]
    return Samples(
        frame=frame, body=body, side=side, warmup=truth.warmup[frame],
        state=truth.raw_states[frame, body, hand_joint],
        truth_hand=truth.hand_centre[frame, body, side],
        truth_wrist=truth.joints[frame, body, wrist_joint],
        raw_hand=truth.raw_positions[frame, body, hand_joint],
        raw_wrist=truth.raw_positions[frame, body, wrist_joint],
        hand=outputs.hand[frame, body, side], wrist=outputs.wrist[frame, body, side],
        latency_s=outputs.latency_s[frame, body, side])


def raw_outputs(truth: TruthArrays) -> OutputTable:
    """Return an OutputTable holding the raw tracker's joints (the pass-through baseline)."""
    table = OutputTable(truth)
    for s, side in enumerate(SIDES):
        table.hand[:, :, s] = truth.raw_positions[:, :, ARMS[side].hand]
        table.wrist[:, :, s] = truth.raw_positions[:, :, ARMS[side].wrist]
    table.hand[~truth.reported] = np.nan
    table.wrist[~truth.reported] = np.nan
    return table
