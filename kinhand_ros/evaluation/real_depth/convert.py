"""One UTD-MHAD subject as one live-like stream: a rosbag2 (MCAP) bag with its truth.

The subject's 21 actions play back to back as one stream at 30 Hz (about 45 s), the stamps
continuing across actions and nothing reset between them (a real user does not stop). Each
frame is written with the project's bag writer (``kinhand_ros.sim.bag``: camera_info,
16UC1 depth, mono8 body index, one skeleton, all on the contract's topics and frame), the
truth beside it as the simulator's ``truth.npz`` (``TruthArrays``: ``joints`` the SDK
skeleton, ``hand_centre`` the reference hand, NaN where there is none, ``raw_*`` the
reported skeleton) and ``real_depth.npz`` with what the truth cannot hold (the action of
each frame, the lags, why and how each hand is INFERRED).
"""

import hashlib
import json
import pathlib
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from kinhand_ros.bag_types import typestore
from kinhand_ros.core.joints import ARMS
from kinhand_ros.core.types import BodySkeleton, Frame
from kinhand_ros.evaluation.real_depth import reference, scene, source
from kinhand_ros.sim.bag import SCENE_FILE, TOPICS, cache_entry, frame_messages
from kinhand_ros.sim.config import SceneConfig
from kinhand_ros.sim.truth import SIDES, TRUTH_FILE, TruthArrays

FPS = 30.0
BODY_ID = 1
START_STAMP_NS = 1_700_000_000_000_000_000
INFO_FILE = 'real_depth.npz'
ALL_ACTIONS = tuple(range(1, 22))


@dataclass(frozen=True)
class Stream:
    """A subject's stream before it is written.

    Attributes:
        subject: the subject.
        actions: the actions, in stream order.
        action: (F,) the action of each frame.
        action_frame: (F,) the frame's index within its action (after the lag pairing).
        lags: (A,) the measured lag of each action.
        lag_scores: (A, 4) mean 3D distance (m) of the arm joints to the person per lag
            in ``source.LAG_CANDIDATES``.
        joints: (F, 25, 3) the SDK skeleton, paired.
        references: (F, 2, 3) the reference hands (NaN where none).
        reference_pixels: (F, 2).
        front: (F, 2, 2) the in-front-of-the-torso flags.
    """

    subject: int
    actions: tuple[int, ...]
    action: np.ndarray
    action_frame: np.ndarray
    lags: np.ndarray
    lag_scores: np.ndarray
    joints: np.ndarray
    references: np.ndarray
    reference_pixels: np.ndarray
    front: np.ndarray


def measure_stream(data_dir: pathlib.Path, subject: int,
                   actions: Sequence[int] = ALL_ACTIONS) -> Stream:
    """Read a subject, measure its lags, and make the references and in-front flags."""
    camera = source.intrinsics()
    rows: dict[str, list] = {name: [] for name in
                             ('action', 'action_frame', 'joints', 'references', 'pixels',
                              'front')}
    lags, scores = [], []
    for sequence in source.read_subject(data_dir, subject, actions):
        lags.append(sequence.lag)
        scores.append([sequence.lag_scores[lag] for lag in source.LAG_CANDIDATES])
        for f, (depth, joints) in enumerate(zip(sequence.depth, sequence.joints)):
            hands = [reference.reference_hand(depth, joints[ARMS[side].wrist],
                                              joints[ARMS[side].hand], camera)
                     for side in SIDES]
            rows['action'].append(sequence.action)
            rows['action_frame'].append(f)
            rows['joints'].append(joints)
            rows['references'].append([hand.centre for hand in hands])
            rows['pixels'].append([hand.pixels for hand in hands])
            rows['front'].append(scene.in_front(depth, joints, camera))
    return Stream(subject, tuple(actions), np.array(rows['action'], np.int32),
                  np.array(rows['action_frame'], np.int32), np.array(lags, np.int32),
                  np.array(scores), np.array(rows['joints']), np.array(rows['references']),
                  np.array(rows['pixels'], np.int32), np.array(rows['front'], bool))


def scene_config(stream: Stream, seed: int) -> SceneConfig:
    """Return the SceneConfig that describes the stream (stored with the truth)."""
    return SceneConfig(seed=seed, n_frames=len(stream.action), fps=FPS,
                       start_stamp_ns=START_STAMP_NS, camera_height_m=scene.CAMERA_HEIGHT_M,
                       wall_distance_m=scene.WALL_M, start_distance_m=2.9, min_distance_m=2.9,
                       walking_speed_mps=0.0, warmup_s=scene.WARMUP_S, tracker_noise=False,
                       depth_noise=True, flying_pixels=False, holes=True, tracker_pull=True)


def stream_truth(stream: Stream, tracker: scene.TrackerOutput,
                 config: SceneConfig) -> TruthArrays:
    """Return the stream's truth in the simulator's arrays (one body)."""
    n_frames = len(stream.action)
    stamps = START_STAMP_NS + np.rint(np.arange(n_frames) * 1e9 / FPS).astype(np.int64)
    return TruthArrays(
        config, stamps_ns=stamps,
        warmup=np.arange(n_frames) < int(round(scene.WARMUP_S * FPS)),
        body_ids=np.array([BODY_ID], np.uint64), slots=np.array([0], np.int32),
        reported=np.ones((n_frames, 1), bool), joints=stream.joints[:, None],
        hand_centre=stream.references[:, None],
        hand_pixels=stream.reference_pixels[:, None],
        hand_hidden=~np.isfinite(stream.references[:, None]).all(axis=-1),
        hand_overlap=(tracker.cause == scene.CAUSE_FRONT).astype(np.float64)[:, None],
        raw_positions=tracker.positions[:, None], raw_states=tracker.states[:, None])


def write_stream(data_dir: pathlib.Path, stream: Stream, out: pathlib.Path, seed: int,
                 progress: Optional[Callable[[int, int], None]] = None,
                 perturb: bool = True, model: str = 'pulled') -> pathlib.Path:
    """Write the stream's bag, ``truth.npz``, ``real_depth.npz`` and ``scene.json``.

    With ``perturb`` False no joint is made INFERRED (the SDK skeleton as it is); ``model``
    is the INFERRED joints' model (``scene.INFERRED_MODELS``).
    """
    out = pathlib.Path(out)
    camera = source.intrinsics()
    config = scene_config(stream, seed)
    tracker = scene.tracker_output(stream.joints, stream.front if perturb else None, FPS, seed,
                                   model)
    truth = stream_truth(stream, tracker, config)
    rng = np.random.default_rng([seed, stream.subject])
    store = typestore()
    lags = dict(zip(stream.actions, stream.lags.tolist()))
    with Writer(out, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {key: writer.add_connection(topic, msgtype, typestore=store)
                       for key, (topic, msgtype) in TOPICS.items()}
        index = 0
        for sequence in source.read_subject(data_dir, stream.subject, stream.actions, lags):
            for person in sequence.depth:
                depth, body_index = scene.live_frame(person, camera, rng)
                skeleton = BodySkeleton(BODY_ID, tracker.positions[index],
                                        tracker.states[index])
                frame = Frame(int(truth.stamps_ns[index]), depth, 0.001, camera,
                              (skeleton,), body_index)
                for key, message in frame_messages(frame):
                    writer.write(connections[key], frame.stamp_ns,
                                 store.serialize_cdr(message, TOPICS[key][1]))
                index += 1
                if progress:
                    progress(index, truth.n_frames)
    truth.save(out / TRUTH_FILE)
    np.savez_compressed(out / INFO_FILE, subject=stream.subject,
                        actions=np.array(stream.actions), action=stream.action,
                        action_frame=stream.action_frame, lags=stream.lags,
                        lag_candidates=np.array(source.LAG_CANDIDATES),
                        lag_scores=stream.lag_scores, cause=tracker.cause, mode=tracker.mode,
                        front=stream.front, perturbed=perturb)
    summary = {'source': 'UTD-MHAD (Chen, Jafari, Kehtarnavaz, ICIP 2015)',
               'inferred_made': perturb, 'subject': stream.subject, 'actions': list(stream.actions),
               'lags': lags, 'config': config.to_dict(),
               'topics': {k: list(v) for k, v in TOPICS.items()}, 'n_frames': truth.n_frames}
    (out / SCENE_FILE).write_text(json.dumps(summary, indent=2) + '\n')
    return out


def _digest(data_dir: pathlib.Path, subject: int, actions: Sequence[int], seed: int,
            model: str) -> str:
    key = [subject, list(actions), seed] + ([] if model == 'pulled' else [model])
    digest = hashlib.sha1(json.dumps(key).encode())
    stat = source.subject_file(data_dir, subject).stat()
    digest.update(f'{stat.st_size}:{int(stat.st_mtime)}'.encode())
    here = pathlib.Path(__file__).resolve()
    makers = [here.parent / f'{name}.py' for name in ('source', 'reference', 'scene', 'convert')]
    writers = [here.parents[2] / 'sim' / f'{name}.py' for name in ('bag', 'truth', 'config')]
    for module in makers + writers:
        digest.update(module.read_bytes())
    return digest.hexdigest()[:12]


def subject_bag(data_dir: pathlib.Path, subject: int, actions: Sequence[int] = ALL_ACTIONS,
                seed: int = 13, progress: Optional[Callable[[int, int], None]] = None,
                perturb: bool = True, model: str = 'pulled') -> pathlib.Path:
    """Return the bag of one subject, converting it into the cache on first use.

    ``perturb`` False: no INFERRED joints; ``model``: their model (see ``write_stream``).
    The cache key covers the subject's file, the actions, the seed (and a model other than
    ``pulled``), the converter's source and the simulator's bag writer, so a changed
    converter never serves a stale bag.

    Raises:
        FileNotFoundError: the subject's file is absent.
    """
    name = f'utd_mhad_s{subject}' + ('' if tuple(actions) == ALL_ACTIONS else
                                     '_a' + '_'.join(str(a) for a in actions))
    name += ('' if perturb else '_tracked') + ('' if model == 'pulled' else f'_{model}')
    entry = f'{name}-{_digest(data_dir, subject, actions, seed, model)}'

    def write(folder: pathlib.Path) -> None:
        write_stream(data_dir, measure_stream(data_dir, subject, actions), folder, seed,
                     progress, perturb, model)
    return cache_entry(entry, write, INFO_FILE)


def read_info(bag: pathlib.Path) -> dict[str, np.ndarray]:
    """Return the arrays of ``real_depth.npz`` beside a converted bag."""
    with np.load(pathlib.Path(bag) / INFO_FILE) as data:
        return {name: data[name] for name in data.files}
