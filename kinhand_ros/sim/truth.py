"""A scene's ground truth and raw tracker output as arrays, saved as ``truth.npz``.

Axes: F frames, B bodies of the scene (reported or not), sides in ``SIDES`` order,
25 joints. Values of a body in a frame where it is not reported are NaN (positions) or
0 (states); the evaluation counts only reported frames.
"""

import json
import pathlib
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from kinhand_ros.core.joints import JOINT_COUNT, Side
from kinhand_ros.sim.config import SceneConfig
from kinhand_ros.sim.scene import SimFrame

SIDES = (Side.LEFT, Side.RIGHT)
TRUTH_FILE = 'truth.npz'


@dataclass(frozen=True)
class TruthArrays:
    """Ground truth and raw tracker output of a whole scene.

    Attributes:
        config: the scene's settings.
        stamps_ns: (F,) int64 depth-frame stamps.
        warmup: (F,) bool, frames of the fully TRACKED warm-up.
        body_ids: (B,) uint64 tracker ids.
        slots: (B,) body index values.
        reported: (F, B) bool, the tracker reports the body.
        joints: (F, B, 25, 3) true joint centres.
        hand_centre: (F, B, 2, 3) centre of the hand's visible surface (paper's truth).
        hand_pixels: (F, B, 2) visible hand pixels.
        hand_hidden: (F, B, 2) bool, the hand is fully hidden.
        hand_overlap: (F, B, 2) share of the hand in front of its body.
        raw_positions: (F, B, 25, 3) the tracker's joints.
        raw_states: (F, B, 25) uint8 the tracker's tracking states.
    """

    config: SceneConfig
    stamps_ns: np.ndarray
    warmup: np.ndarray
    body_ids: np.ndarray
    slots: np.ndarray
    reported: np.ndarray
    joints: np.ndarray
    hand_centre: np.ndarray
    hand_pixels: np.ndarray
    hand_hidden: np.ndarray
    hand_overlap: np.ndarray
    raw_positions: np.ndarray
    raw_states: np.ndarray

    _ARRAYS = ('stamps_ns', 'warmup', 'body_ids', 'slots', 'reported', 'joints', 'hand_centre',
               'hand_pixels', 'hand_hidden', 'hand_overlap', 'raw_positions', 'raw_states')

    @property
    def n_frames(self) -> int:
        """Return F."""
        return len(self.stamps_ns)

    def body_column(self, body_id: int) -> int:
        """Return the B index of ``body_id``; raises KeyError when unknown."""
        matches = np.nonzero(self.body_ids == np.uint64(body_id))[0]
        if not len(matches):
            raise KeyError(f'body {body_id} is not in the scene')
        return int(matches[0])

    def save(self, path: pathlib.Path) -> None:
        """Write the arrays and the scene config (as JSON) to an ``.npz`` file."""
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        np.savez_compressed(path, config_json=np.array(json.dumps(self.config.to_dict())),
                            **arrays)

    @classmethod
    def load(cls, path: pathlib.Path) -> 'TruthArrays':
        """Read arrays written by ``save``."""
        with np.load(path, allow_pickle=False) as data:
            config = SceneConfig.from_dict(json.loads(str(data['config_json'])))
            return cls(config, **{name: data[name] for name in cls._ARRAYS})


class TruthRecorder:
    """Accumulates a scene's truth frame by frame, without keeping the images."""

    def __init__(self, config: SceneConfig) -> None:
        self._config = config
        self._rows: list[dict[str, np.ndarray]] = []
        self._body_ids: list[int] = []
        self._slots: list[int] = []

    def add(self, sim_frame: SimFrame) -> None:
        """Record one frame (frames must come in order)."""
        truth = sim_frame.truth
        if not self._body_ids:
            ordered = sorted(truth.bodies.values(), key=lambda body: body.slot)
            self._body_ids = [body.body_id for body in ordered]
            self._slots = [body.slot for body in ordered]
        n_bodies = len(self._body_ids)
        row = {
            'reported': np.zeros(n_bodies, bool),
            'joints': np.full((n_bodies, JOINT_COUNT, 3), np.nan),
            'hand_centre': np.full((n_bodies, 2, 3), np.nan),
            'hand_pixels': np.zeros((n_bodies, 2), np.int32),
            'hand_hidden': np.zeros((n_bodies, 2), bool),
            'hand_overlap': np.zeros((n_bodies, 2)),
            'raw_positions': np.full((n_bodies, JOINT_COUNT, 3), np.nan),
            'raw_states': np.zeros((n_bodies, JOINT_COUNT), np.uint8),
            'stamps_ns': np.int64(sim_frame.frame.stamp_ns),
            'warmup': np.bool_(truth.warmup),
        }
        for b, body_id in enumerate(self._body_ids):
            body = truth.bodies[body_id]
            row['reported'][b] = body.reported
            row['joints'][b] = body.joints
            for s, side in enumerate(SIDES):
                hand = body.hands[side]
                row['hand_centre'][b, s] = hand.visible_centre
                row['hand_pixels'][b, s] = hand.visible_pixels
                row['hand_hidden'][b, s] = hand.hidden
                row['hand_overlap'][b, s] = hand.front_overlap
        for skeleton in sim_frame.frame.skeletons:
            b = self._body_ids.index(skeleton.body_id)
            row['raw_positions'][b] = skeleton.positions
            row['raw_states'][b] = skeleton.states
        self._rows.append(row)

    def finish(self) -> TruthArrays:
        """Return the stacked arrays of every recorded frame."""
        stacked = {name: np.stack([row[name] for row in self._rows])
                   for name in self._rows[0]} if self._rows else {}
        if not stacked:
            raise ValueError('no frames were recorded')
        return TruthArrays(self._config, body_ids=np.array(self._body_ids, np.uint64),
                           slots=np.array(self._slots, np.int32), **stacked)


def collect_truth(config: SceneConfig, frames: Iterable[SimFrame]) -> TruthArrays:
    """Stack the ground truth and tracker output of a scene's frames.

    Args:
        config: the scene the frames were generated from.
        frames: the frames, in order (a generator is consumed one frame at a time).

    Returns:
        The scene's TruthArrays.
    """
    recorder = TruthRecorder(config)
    for sim_frame in frames:
        recorder.add(sim_frame)
    return recorder.finish()
