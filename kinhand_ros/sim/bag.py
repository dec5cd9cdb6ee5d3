"""Scenes as rosbag2 (MCAP) bags on the contract's topics, with the truth beside them.

A scene bag is a rosbag2 directory (``metadata.yaml`` and one ``.mcap``) holding, per
depth frame and all with the depth frame's stamp and frame_id ``kinect2_ir_optical_frame``:
``/depth/camera_info``, ``/depth/image_raw`` (16UC1), ``/body_index/image_raw`` (mono8)
and one ``/skeleton`` (kinhand_msgs/msg/Skeleton) per body. ``truth.npz`` and
``scene.json`` sit in the same directory.
"""

import dataclasses
import functools
import hashlib
import json
import os
import pathlib
import shutil
import tempfile
from collections import defaultdict
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Optional

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from kinhand_ros import conversions
from kinhand_ros.bag_types import typestore
from kinhand_ros.core.types import BodySkeleton, Frame, Intrinsics
from kinhand_ros.sim.config import SCENES, SceneConfig
from kinhand_ros.sim.scene import generate, variant_of
from kinhand_ros.sim.truth import TRUTH_FILE, TruthArrays, TruthRecorder

FRAME_ID = 'kinect2_ir_optical_frame'
TOPICS = {
    'camera_info': ('/depth/camera_info', 'sensor_msgs/msg/CameraInfo'),
    'depth': ('/depth/image_raw', 'sensor_msgs/msg/Image'),
    'body_index': ('/body_index/image_raw', 'sensor_msgs/msg/Image'),
    'skeleton': ('/skeleton', 'kinhand_msgs/msg/Skeleton'),
}
SCENE_FILE = 'scene.json'
CACHE_ENV = 'KINHAND_CACHE'
REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]

# Short scenes for the tests: generated once, then cached.
FIXTURES: dict[str, SceneConfig] = {
    'paper_short': SCENES['paper'].replace(n_frames=48, warmup_s=0.5),
    'two_bodies_short': SCENES['two_bodies'].replace(n_frames=24, warmup_s=0.3),
    'crossing_short': SCENES['crossing'].replace(n_frames=30, crossing_start_s=0.2,
                                                 warmup_s=0.2),
}


def _header(stamp_ns: int) -> Any:
    types = typestore().types
    stamp = types['builtin_interfaces/msg/Time'](sec=stamp_ns // 1_000_000_000,
                                                 nanosec=stamp_ns % 1_000_000_000)
    return types['std_msgs/msg/Header'](stamp=stamp, frame_id=FRAME_ID)


def image_message(stamp_ns: int, image: np.ndarray, encoding: str) -> Any:
    """Build a rosbags ``sensor_msgs/msg/Image`` (16UC1 or mono8) from an array."""
    image = np.ascontiguousarray(image)
    height, width = image.shape
    return typestore().types['sensor_msgs/msg/Image'](
        header=_header(stamp_ns), height=height, width=width, encoding=encoding,
        is_bigendian=0, step=width * image.itemsize,
        data=image.view(np.uint8).reshape(-1).copy())


def camera_info_message(stamp_ns: int, intrinsics: Intrinsics) -> Any:
    """Build a rosbags ``sensor_msgs/msg/CameraInfo`` (pinhole, no distortion)."""
    types = typestore().types
    fx, fy, cx, cy = intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy
    return types['sensor_msgs/msg/CameraInfo'](
        header=_header(stamp_ns), height=intrinsics.height, width=intrinsics.width,
        distortion_model='plumb_bob', d=np.zeros(5),
        k=np.array([fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]),
        r=np.eye(3).reshape(-1),
        p=np.array([fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]),
        binning_x=0, binning_y=0,
        roi=types['sensor_msgs/msg/RegionOfInterest'](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))


def skeleton_message(stamp_ns: int, skeleton: BodySkeleton) -> Any:
    """Build a rosbags ``kinhand_msgs/msg/Skeleton``."""
    types = typestore().types
    point, joint = types['geometry_msgs/msg/Point'], types['kinhand_msgs/msg/Joint']
    joints = [joint(position=point(x=float(x), y=float(y), z=float(z)),
                    tracking_state=int(state))
              for (x, y, z), state in zip(skeleton.positions, skeleton.states)]
    return types['kinhand_msgs/msg/Skeleton'](header=_header(stamp_ns),
                                              body_id=int(skeleton.body_id), joints=joints)


def frame_messages(frame: Frame) -> list[tuple[str, Any]]:
    """Return a frame's messages as (topic key, message), in publishing order."""
    messages = [('camera_info', camera_info_message(frame.stamp_ns, frame.intrinsics)),
                ('depth', image_message(frame.stamp_ns, frame.depth.astype(np.uint16),
                                        '16UC1'))]
    if frame.body_index is not None:
        messages.append(('body_index', image_message(frame.stamp_ns, frame.body_index,
                                                     'mono8')))
    messages += [('skeleton', skeleton_message(frame.stamp_ns, skeleton))
                 for skeleton in frame.skeletons]
    return messages


def write_scene(config: SceneConfig, out: pathlib.Path,
                progress: Optional[Callable[[int, int], None]] = None,
                variants: tuple[tuple[SceneConfig, pathlib.Path], ...] = ()) -> pathlib.Path:
    """Generate a scene and write it as an MCAP bag with ``truth.npz`` beside it.

    Args:
        config: the scene.
        out: the bag directory to create; it must not exist.
        progress: called with (frames done, frames total) after each frame.
        variants: (config, bag directory) of variants of ``config`` (``scene.variant_of``),
            written in the same pass from the same rendering.

    Returns:
        ``out``.
    """
    store = typestore()
    targets = [(config, pathlib.Path(out)), *((c, pathlib.Path(p)) for c, p in variants)]
    recorders = [TruthRecorder(target) for target, _ in targets]
    writers = [Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) for _, path in targets]
    for writer in writers:
        writer.open()
    try:
        connections = [{key: writer.add_connection(topic, msgtype, typestore=store)
                        for key, (topic, msgtype) in TOPICS.items()} for writer in writers]
        scene = generate(config, variants=tuple(c for c, _ in variants))
        for done, sim_frame in enumerate(scene, start=1):
            frames = (sim_frame.frame, *sim_frame.variants)
            for frame, writer, links, recorder in zip(frames, writers, connections, recorders):
                for key, message in frame_messages(frame):
                    data = store.serialize_cdr(message, TOPICS[key][1])
                    writer.write(links[key], frame.stamp_ns, data)
                recorder.add(dataclasses.replace(sim_frame, frame=frame))
            if progress:
                progress(done, config.n_frames)
    finally:
        for writer in writers:
            writer.close()
    for (target, path), recorder in zip(targets, recorders):
        truth = recorder.finish()
        truth.save(path / TRUTH_FILE)
        summary = {'config': target.to_dict(),
                   'topics': {k: list(v) for k, v in TOPICS.items()},
                   'frame_id': FRAME_ID, 'body_ids': [int(b) for b in truth.body_ids],
                   'n_frames': truth.n_frames}
        (path / SCENE_FILE).write_text(json.dumps(summary, indent=2) + '\n')
    return pathlib.Path(out)


@dataclass
class _Pending:
    depth: Optional[np.ndarray] = None
    unit_m: float = 0.001
    body_index: Optional[np.ndarray] = None
    skeletons: list = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        self.skeletons = []


def read_frames(path: pathlib.Path) -> Iterator[Frame]:
    """Read a scene bag back as core Frames, one per depth image, in stamp order.

    The body index map comes without an id mapping (as from a real driver), so
    ``body_index_ids`` is None.

    Args:
        path: the bag directory.

    Yields:
        One Frame per depth stamp, with the skeletons and body index of that stamp.
    """
    store = typestore()
    pending: dict[int, _Pending] = defaultdict(_Pending)
    intrinsics = Intrinsics.kinect_v2()
    with Reader(pathlib.Path(path)) as reader:
        for connection, _, raw in reader.messages():
            message = store.deserialize_cdr(raw, connection.msgtype)
            stamp = conversions.stamp_to_ns(message.header.stamp)
            if connection.topic == TOPICS['camera_info'][0]:
                intrinsics = conversions.camera_info_to_intrinsics(message)
            elif connection.topic == TOPICS['depth'][0]:
                pending[stamp].depth, pending[stamp].unit_m = conversions.depth_to_array(message)
            elif connection.topic == TOPICS['body_index'][0]:
                pending[stamp].body_index = conversions.body_index_to_array(message)
            elif connection.topic == TOPICS['skeleton'][0]:
                pending[stamp].skeletons.append(conversions.skeleton_to_body(message)[0])
            # A frame is complete once a later stamp starts (bags are in stamp order).
            for done in sorted(s for s in pending if s < stamp):
                item = pending.pop(done)
                if item.depth is not None:
                    yield Frame(done, item.depth, item.unit_m, intrinsics,
                                tuple(item.skeletons), item.body_index, None)
    for done in sorted(pending):
        item = pending[done]
        if item.depth is not None:
            yield Frame(done, item.depth, item.unit_m, intrinsics, tuple(item.skeletons),
                        item.body_index, None)


def read_truth(path: pathlib.Path) -> TruthArrays:
    """Read the ground truth beside a scene bag."""
    return TruthArrays.load(pathlib.Path(path) / TRUTH_FILE)


def cache_dir() -> pathlib.Path:
    """Return the fixture cache folder (``$KINHAND_CACHE`` or ``<repo>/.cache/kinhand``)."""
    return pathlib.Path(os.environ.get(CACHE_ENV, REPO_ROOT / '.cache' / 'kinhand'))


def config_digest(config: SceneConfig) -> str:
    """Return a short hash of a scene config and the simulator's source (the cache key).

    Hashing the source means a changed simulator never serves a stale cached fixture.
    """
    digest = hashlib.sha1(json.dumps(config.to_dict(), sort_keys=True).encode())
    for source in sorted(pathlib.Path(__file__).resolve().parent.glob('*.py')):
        digest.update(source.read_bytes())
    return digest.hexdigest()[:12]


def cached_scene(config: SceneConfig, name: str = 'scene',
                 progress: Optional[Callable[[int, int], None]] = None) -> pathlib.Path:
    """Return the bag of ``config``, generating it into the cache on first use.

    The bag is written to a temporary folder and renamed into place, so an interrupted or
    concurrent run never leaves a half-written bag in the cache.

    Args:
        config: the scene.
        name: the cache entry's name (its folder is ``<name>-<digest>``).
        progress: called with (frames done, frames total) while generating.
    """
    return cache_entry(f'{name}-{config_digest(config)}',
                       lambda staging: write_scene(config, staging, progress))


def cache_entry(entry: str, write: Callable[[pathlib.Path], Any],
                done_file: str = TRUTH_FILE) -> pathlib.Path:
    """Return ``cache_dir() / entry``, writing it with ``write(folder)`` on first use.

    ``entry`` is ``<name>-<digest>``; ``write`` must create the folder it is given, and the
    entry counts as complete once ``done_file`` is in it. The folder is written under a
    temporary name and renamed into place (an interrupted or concurrent run never leaves a
    half-written entry), and older versions of the same name are removed.
    """
    target = cache_dir() / entry
    name = entry.rsplit('-', 1)[0]
    if (target / done_file).is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = pathlib.Path(tempfile.mkdtemp(prefix=f'.{name}-', dir=target.parent))
    try:
        write(staging / 'bag')
        try:
            os.rename(staging / 'bag', target)
        except OSError:
            if not (target / done_file).is_file():
                raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    # Versions of this entry from an older source or config are never used again.
    for stale in target.parent.glob(f'{name}-*'):
        if stale != target and len(stale.name) == len(target.name):
            shutil.rmtree(stale, ignore_errors=True)
    return target


def cached_scenes(scenes: tuple[tuple[str, SceneConfig], ...],
                  progress: Optional[Callable[[int, int], None]] = None
                  ) -> dict[str, pathlib.Path]:
    """Return the bags of several scenes, generating the missing ones into the cache.

    Scenes that are variants of an earlier missing one (``scene.variant_of``) are generated
    in the same pass, from one rendering.

    Args:
        scenes: (cache name, config) pairs.
        progress: called with (frames done, frames total) while generating.
    """
    entries = {name: f'{name}-{config_digest(config)}' for name, config in scenes}
    missing = [(name, config) for name, config in scenes
               if not (cache_dir() / entries[name] / TRUTH_FILE).is_file()]
    while missing:
        base = missing[0][1]
        batch = [missing[0], *((name, config) for name, config in missing[1:]
                               if variant_of(config, base))]
        cache_dir().mkdir(parents=True, exist_ok=True)
        staging = pathlib.Path(tempfile.mkdtemp(prefix='.variants-', dir=cache_dir()))
        try:
            staged = {name: staging / f'bag{index}' for index, (name, _) in enumerate(batch)}
            write_scene(base, staged[batch[0][0]], progress,
                        tuple((config, staged[name]) for name, config in batch[1:]))
            for name, _ in batch:  # each written bag is moved into its own cache entry
                cache_entry(entries[name], functools.partial(os.rename, staged[name]))
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        done = {name for name, _ in batch}
        missing = [(name, config) for name, config in missing if name not in done]
    return {name: cache_dir() / entry for name, entry in entries.items()}


def fixture_bag(name: str, progress: Optional[Callable[[int, int], None]] = None
                ) -> pathlib.Path:
    """Return the path of a cached scene bag, generating it once.

    Args:
        name: a key of ``FIXTURES`` (short test scenes) or of ``SCENES`` (full length).
        progress: called with (frames done, frames total) while generating.

    Raises:
        KeyError: for an unknown name.
    """
    if name in FIXTURES:
        return cached_scene(FIXTURES[name], name, progress)
    if name in SCENES:
        return cached_scene(SCENES[name], name, progress)
    raise KeyError(f'unknown fixture {name!r}; known: {", ".join([*FIXTURES, *SCENES])}')
