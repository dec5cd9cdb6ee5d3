"""Faults: the node killed mid-stream and started again; swing tables saved and restored.

- SIGKILL mid-stream, then a new node in the same namespace: the client (which keeps its
  publishers and subscriptions, as a driver and a gesture node would) gets outputs again,
  every frame after the restart is corrected exactly as by a corrector that starts cold at
  that frame, and within 2 swing cycles its accuracy against the simulator's ground truth is
  back to that of a node that was never killed, while the table rebuilds.
- With ``state_file`` set, SIGINT saves the tables and the next start loads them: it is warm
  from the first frame (the same outputs as an in-process corrector given that state).
- A corrupt or foreign state file is refused with a clear message, and the node starts cold.
"""

import collections
import itertools
import json
import os
import signal
import subprocess
import sys
from typing import Optional

import numpy as np
import pytest
import rclpy
from rclpy.serialization import deserialize_message

from kinhand_ros import conversions
from kinhand_ros.bench.messages import with_stamp
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.joints import ARMS, Side
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.evaluation import metrics
from kinhand_ros.sim import SCENES
from kinhand_ros.sim.bag import cached_scene, read_truth
from node_harness import (INPUT_TYPES, POINT_TOPICS, REPO, BagMessage, Client, frames_of,
                          read_bag, stamp_ns)

SWING_FRAMES = 36  # the scene's swing period, 1.2 s at 30 Hz
KILL_AT = 30
N_FRAMES = KILL_AT + 2 * SWING_FRAMES + 18
WARM_FRAMES = 6
PERIOD_NS = 33_333_333
_NAMES = itertools.count()


class Corrector:
    """``python -m kinhand_ros.node`` in a fixed namespace, so a restart takes its place."""

    def __init__(self, namespace: str, log_dir) -> None:
        self.namespace = namespace
        self.log_dir = log_dir
        self.process = None
        self.log_path = None

    def start(self, *ros_args: str) -> None:
        self.log_path = self.log_dir / f'node_{next(_NAMES)}.log'
        with open(self.log_path, 'w') as log:
            self.process = subprocess.Popen(
                [sys.executable, '-m', 'kinhand_ros.node', '--ros-args',
                 '-r', f'__ns:={self.namespace}', '-p', "body_index_mode:='off'", *ros_args],
                stdout=log, stderr=subprocess.STDOUT, cwd=REPO,
                env=dict(os.environ, PYTHONUNBUFFERED='1'))

    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def output(self) -> str:
        return self.log_path.read_text() if self.log_path else ''

    def kill(self) -> None:
        if self.alive():
            self.process.send_signal(signal.SIGKILL)
        if self.process is not None:
            self.process.wait(timeout=10)

    def interrupt(self) -> int:
        if self.alive():
            self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(timeout=20)
        finally:
            self.kill()


@pytest.fixture(scope='module')
def scene():
    """The paper's scene (cached on disk): its messages, frames and ground truth.

    The body index is left out (and the node told so): with it, a frame is two large
    best-effort images, and a busy machine can lose one of them, so that the node corrects
    that frame from the depth band instead; the comparisons below must be exact.
    """
    path = cached_scene(SCENES['paper'].replace(n_frames=N_FRAMES), 'restart')
    messages = [m for m in read_bag(path) if m.topic != 'body_index/image_raw']
    return messages, frames_of(messages), read_truth(path)


@pytest.fixture(scope='module')
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def connect(client: Client, corrector: Corrector, camera_info: BagMessage) -> None:
    """Wait until the (re)started node answers: its diagnostics report the CameraInfo."""
    reports = len(client.received['/diagnostics'])

    def ready() -> bool:
        assert corrector.alive(), corrector.output()
        return (len(client.received['/diagnostics']) > reports
                and client.diagnostics().get('intrinsics') == 'CameraInfo')
    assert client.spin_until(lambda: corrector.alive() and 'corrector ready' in
                             corrector.output(), 30.0), corrector.output()
    assert client.publish_until('depth/camera_info', camera_info.raw, ready, 30.0), (
        corrector.output())


def stream(client: Client, corrector: Corrector, frames: list[list[BagMessage]],
           restamp_ns: int = 0) -> list[int]:
    """Publish frames one by one, each after the previous one's outputs (resent if lost)."""
    stamps = []
    for frame in frames:
        stamp = frame[0].stamp_ns + restamp_ns

        def answered() -> bool:
            return any(stamp_ns(msg) == stamp
                       for msg in client.received['skeleton_corrected'][-4:])
        for _ in range(10):
            for message in frame:
                raw = with_stamp(message.raw, stamp) if restamp_ns else message.raw
                client.publish(message.topic, raw)
                if message.topic in ('depth/image_raw', 'body_index/image_raw'):
                    client.spin_for(0.01)
            if client.spin_until(answered, 1.0):
                break
        assert answered(), f'no output for frame {stamp}\n{corrector.output()[-3000:]}'
        stamps.append(stamp)
    client.spin_for(0.1)  # the last frame's status follows its skeletons
    return stamps


def received_points(client: Client, topic: str, stamps: list[int]) -> np.ndarray:
    """(len(stamps), 3) positions received on ``topic``, NaN where none came (a miss)."""
    by_stamp = {stamp_ns(msg): (msg.point.x, msg.point.y, msg.point.z)
                for msg in client.received[topic]}
    return np.array([by_stamp.get(stamp, (np.nan,) * 3) for stamp in stamps], dtype=float)


Points = dict[str, dict[int, np.ndarray]]


def corrected_points(messages: list[BagMessage],
                     corrector: Optional[HandCorrector] = None) -> Points:
    """What the node publishes on the point topics for ``messages``, computed in-process
    (conversions and the core, as the node does), by ``corrector`` (a fresh one by default)."""
    corrector = corrector or HandCorrector()
    intrinsics = Intrinsics.kinect_v2()
    points: Points = {topic: {} for topic in POINT_TOPICS}
    for frame in frames_of(messages):
        by_topic = collections.defaultdict(list)
        for message in frame:
            by_topic[message.topic].append(deserialize_message(message.raw,
                                                               INPUT_TYPES[message.topic]))
        for info in by_topic['depth/camera_info']:
            intrinsics = conversions.camera_info_to_intrinsics(info)
        index = (by_topic['body_index/image_raw'] or [None])[0]
        stamp = frame[0].stamp_ns
        decoded = conversions.frame_from_messages(stamp, by_topic['depth/image_raw'][0],
                                                  by_topic['skeleton'], index, intrinsics)
        result = corrector.process(decoded.frame)
        header = conversions.make_header(stamp, decoded.frame_id)
        primary = conversions.select_primary_body(
            [decoded.raws[body.body_id] for body in result.bodies], 'closest')
        for topic, point in conversions.point_messages(header, result.bodies[primary]).items():
            points[topic][stamp] = np.array([point.point.x, point.point.y, point.point.z])
    return points


def expected_points(expected: Points, topic: str, stamps: list[int]) -> np.ndarray:
    by_stamp = expected[topic]
    return np.array([by_stamp.get(stamp, (np.nan,) * 3) for stamp in stamps], dtype=float)


def table_sizes(client: Client, stamps: list[int]) -> list[int]:
    """The left swing-table size in each frame's correction status."""
    by_stamp = {stamp_ns(msg): msg.swing_table_size_left
                for msg in client.received['skeleton_corrected/status']}
    return [by_stamp.get(stamp, -1) for stamp in stamps]


def hand_scores(estimate: dict[Side, np.ndarray], truth, rows: slice) -> tuple[float, float]:
    """Accuracy (%, the paper's 0.02 m criterion) and mean 3D error over both hands."""
    correct, errors = [], []
    for s, side in enumerate((Side.LEFT, Side.RIGHT)):
        centre = truth.hand_centre[rows, 0, s]
        correct.append(metrics.paper_correct(estimate[side], centre))
        errors.append(np.linalg.norm(estimate[side] - centre, axis=1))
    errors = np.concatenate(errors)
    return (100.0 * float(np.mean(np.concatenate(correct))),
            float(np.mean(np.where(np.isfinite(errors), errors, 1.0))))


def wrist_error(estimate: dict[Side, np.ndarray], truth, rows: slice) -> float:
    errors = [np.linalg.norm(estimate[side] - truth.joints[rows, 0, ARMS[side].wrist], axis=1)
              for side in (Side.LEFT, Side.RIGHT)]
    errors = np.concatenate(errors)
    return float(np.mean(np.where(np.isfinite(errors), errors, 1.0)))


def test_killed_mid_stream_it_reconnects_and_recovers_within_two_swing_cycles(
        scene, ros, tmp_path):
    messages, frames, truth = scene
    uninterrupted = corrected_points(messages)
    cold = corrected_points([m for frame in frames[KILL_AT:] for m in frame])
    corrector = Corrector(f'/kh_restart_{os.getpid()}', tmp_path)
    corrector.start()
    client = Client('restart_client', corrector)
    try:
        assert client.wait_for_discovery(body_index=False), corrector.output()
        connect(client, corrector, frames[0][0])
        stream(client, corrector, frames[:KILL_AT])
        corrector.kill()
        assert corrector.process.returncode == -signal.SIGKILL
        corrector.start()
        connect(client, corrector, frames[0][0])
        stamps = stream(client, corrector, frames[KILL_AT:])
        log = corrector.output()
        assert 'Traceback' not in log, log
        # Every frame after the restart: exactly a cold corrector's output.
        for topic in ('hand_left', 'hand_right', 'wrist_left', 'wrist_right'):
            np.testing.assert_allclose(received_points(client, topic, stamps),
                                       expected_points(cold, topic, stamps), atol=1e-9,
                                       err_msg=topic)
        # The table was really rebuilt: it starts (nearly) empty and grows again.
        sizes = table_sizes(client, stamps)
        assert sizes[0] <= 2 and sizes[-1] >= 10, sizes
        # After two swing cycles, as accurate as the node that never went down.
        rows = slice(KILL_AT + 2 * SWING_FRAMES, N_FRAMES)
        window = stamps[2 * SWING_FRAMES:]
        restarted = {side: received_points(client, f'hand_{side.value}', window)
                     for side in Side}
        never_killed = {side: expected_points(uninterrupted, f'hand_{side.value}', window)
                        for side in Side}
        accuracy, error = hand_scores(restarted, truth, rows)
        reference_accuracy, reference_error = hand_scores(never_killed, truth, rows)
        print(f'after 2 swing cycles: accuracy {accuracy:.1f}% (never killed '
              f'{reference_accuracy:.1f}%), mean hand error {error * 1e3:.1f} mm '
              f'({reference_error * 1e3:.1f} mm)')
        assert accuracy >= reference_accuracy - 10.0
        assert error <= reference_error + 0.005
        restarted_wrists = {side: received_points(client, f'wrist_{side.value}', window)
                            for side in Side}
        never_killed_wrists = {side: expected_points(uninterrupted, f'wrist_{side.value}',
                                                     window) for side in Side}
        assert (wrist_error(restarted_wrists, truth, rows)
                <= wrist_error(never_killed_wrists, truth, rows) + 0.005)
    finally:
        client.destroy()
        corrector.kill()


def test_tables_saved_at_sigint_are_loaded_at_start_and_warm_from_the_first_frame(
        scene, ros, tmp_path):
    messages, frames, _ = scene
    state_file = tmp_path / 'tables.json'
    corrector = Corrector(f'/kh_state_{os.getpid()}', tmp_path)
    corrector.start('-p', f'state_file:={state_file}')
    client = Client('state_client', corrector)
    try:
        assert client.wait_for_discovery(body_index=False), corrector.output()
        connect(client, corrector, frames[0][0])
        assert 'no swing tables in' in corrector.output()
        stream(client, corrector, frames[:KILL_AT])
        assert corrector.interrupt() == 0, corrector.output()
        assert 'swing tables saved to' in corrector.output()
        document = json.loads(state_file.read_text())
        assert document['format'] == conversions.STATE_FORMAT
        state = document['state']
        assert state['bodies'], 'nothing was saved'

        corrector.start('-p', f'state_file:={state_file}')
        connect(client, corrector, frames[0][0])
        assert 'swing tables loaded from' in corrector.output(), corrector.output()
        # Later frames of the same person, stamped after the saved run.
        later = frames[KILL_AT:KILL_AT + WARM_FRAMES]
        shift = 10 ** 10
        stamps = stream(client, corrector, later, restamp_ns=shift)
        reference = HandCorrector()
        reference.load_state(state)
        restamped = [BagMessage(m.topic, m.stamp_ns + shift, with_stamp(m.raw, m.stamp_ns
                                                                          + shift))
                     for frame in later for m in frame]
        warm = corrected_points(restamped, reference)
        for topic in ('hand_left', 'hand_right', 'wrist_left', 'wrist_right'):
            np.testing.assert_allclose(received_points(client, topic, stamps),
                                       expected_points(warm, topic, stamps), atol=1e-9,
                                       err_msg=topic)
        cold_sizes = [size for size in table_sizes(client, stamps)]
        saved = max(len(arm['table']['entries']) for body in state['bodies'].values()
                    for arm in body.values())
        assert cold_sizes[0] >= min(saved, 10), (cold_sizes, saved)
        assert corrector.interrupt() == 0
    finally:
        client.destroy()
        corrector.kill()


CORRUPT = {
    'truncated': lambda good: good[:len(good) // 2],
    'foreign_format': lambda good: json.dumps({'format': 'someone_else.calibration',
                                               'state': {'version': 1, 'bodies': {}}}),
    'other_version': lambda good: good.replace('"version": 1', '"version": 99'),
    'wrong_shapes': lambda good: json.dumps({'format': conversions.STATE_FORMAT,
                                             'state': {'version': 1, 'bodies': [1, 2, 3]}}),
}


def test_a_corrupt_or_foreign_state_file_is_refused_and_the_node_starts_cold(
        scene, ros, tmp_path):
    """Each kind of bad file in a node of its own, all started at once."""
    messages, frames, _ = scene
    corrector = HandCorrector()
    corrected_points([m for frame in frames[:KILL_AT] for m in frame], corrector)
    good = conversions.state_to_json(corrector.save_state())
    assert '"version": 1' in good and corrector.table_sizes()
    nodes, clients = {}, {}
    try:
        for kind, corrupt in CORRUPT.items():
            state_file = tmp_path / f'{kind}.json'
            state_file.write_text(corrupt(good))
            nodes[kind] = Corrector(f'/kh_corrupt_{os.getpid()}_{kind}', tmp_path)
            nodes[kind].start('-p', f'state_file:={state_file}')
        for kind, node in nodes.items():
            clients[kind] = Client(f'corrupt_client_{kind}', node)
        later = frames[KILL_AT:KILL_AT + 2]
        cold = corrected_points([m for frame in later for m in frame])
        for kind, node in nodes.items():
            client = clients[kind]
            assert client.wait_for_discovery(body_index=False), node.output()
            connect(client, node, frames[0][0])
            log = node.output()
            assert f'refused swing-table file {tmp_path / f"{kind}.json"}' in log, log
            assert 'starting with empty tables' in log, log
            stamps = stream(client, node, later)
            for topic in ('hand_left', 'wrist_left'):
                np.testing.assert_allclose(received_points(client, topic, stamps),
                                           expected_points(cold, topic, stamps), atol=1e-9,
                                           err_msg=f'{kind}: {topic}')
        for kind, node in nodes.items():
            assert node.interrupt() == 0, node.output()
            assert 'Traceback' not in node.output(), node.output()
    finally:
        for client in clients.values():
            client.destroy()
        for node in nodes.values():
            node.kill()
