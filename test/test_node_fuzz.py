"""A fuzz stream fed to the running node over DDS: every bad input of issue 7, then good frames.

The corrector runs as ``python -m kinhand_ros.node`` in its own process. Good simulated
frames are published frame by frame (waiting for each frame's outputs), and before every
few of them one kind of bad input is injected. For each kind: the node stays alive with no
traceback in its log, nothing non-finite is ever published, a warning naming the problem
appears in its log, a ``/diagnostics`` counter goes up, and the good frames after it are
corrected exactly as an in-process corrector that never saw the bad input corrects them.

Bad frames carry body ids of their own, so they cannot touch the good body's swing table;
what they may not do is crash, leak a NaN, stall the synchronizer or skew the good frames.
Then random SetParameters / SetParametersAtomically calls while frames stream: the node
survives, and the parameters read back are exactly the ones the results said were set.
SetParametersAtomically is all or nothing: one invalid value and nothing changes.
SetParameters is rclpy's per-parameter service (what ``ros2 param set`` calls): each
parameter is accepted or refused on its own, and a refused one keeps its old value.
"""

import copy
import random
import time
from typing import Optional

import numpy as np
import pytest
import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image

from kinhand_msgs.msg import Skeleton
from kinhand_ros import conversions
from kinhand_ros.bench.messages import with_stamp
from kinhand_ros.bench.stats import rss_bytes
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.joints import TrackingState
from kinhand_ros.node_config import NodeConfig, all_settings
from node_harness import (POINT_TOPICS, Client, NodeProcess, expected_outputs, frames_of,
                          sim_messages, stamp_ns)

GOOD_PER_KIND = 2
WARN_THROTTLE_S = 0.3
SYNC_WAIT_S = 0.1
PERIOD_NS = 33_333_333
BAD_BODY_BASE = 900_000
# Without the body index a frame holds one large best-effort image, not two: a busy machine
# then cannot lose half a frame (which the node would correct differently, from the depth
# band), and the good frames' outputs can be compared exactly.
NODE_ARGS = ('-p', f'warn_throttle_s:={WARN_THROTTLE_S}', '-p', 'diagnostics_period_s:=0.2',
             '-p', f'sync_max_wait_s:={SYNC_WAIT_S}', '-p', "body_index_mode:='off'")

# kind -> (diagnostics key that must go up, text the node's warning must contain)
KINDS = {
    'encoding_rgb8': ('dropped bad_encoding', "'rgb8'"),
    'encoding_8uc1': ('dropped bad_encoding', "'8UC1'"),
    'big_endian': (None, None),  # a big-endian 16UC1 image is valid: it must be decoded
    'float_nan_inf': ('problem depth_nonfinite', 'depth_nonfinite'),
    'size_mismatch': ('dropped size_mismatch', 'step x height'),
    'short_step': ('dropped bad_step', 'shorter than a row'),
    'zero_size': ('dropped zero_size', '0x0'),
    'huge_size': ('dropped too_large', 'exceeds'),
    'all_zero_depth': ('problem depth_all_zero', 'depth_all_zero'),
    'nonfinite_joints': ('problem nonfinite_joint', 'nonfinite_joint'),
    'negative_joints': ('problem joint_behind_camera', 'joint_behind_camera'),
    'not_tracked': ('problem no_tracked_joint', 'no_tracked_joint'),
    'skeleton_without_depth': ('dropped sync.no_depth', 'no_depth'),
    'depth_without_skeleton': ('dropped sync.depth_without_skeleton',
                               'depth_without_skeleton'),
    'duplicate_stamps': ('dropped sync.duplicate_skeleton', 'duplicate_skeleton'),
    'out_of_order': ('problem out_of_order', 'out_of_order'),
    'zero_k': ('problem bad_camera_info', 'CameraInfo ignored'),
    'frame_id_mismatch': ('dropped frame_id_mismatch', 'frame_id'),
    'body_id_churn': ('problem body_id_churn', 'body_id_churn'),
    'truncated_skeleton': ('problem undecodable_skeleton', 'skeleton message ignored'),
}
N_GOOD = 2 + GOOD_PER_KIND * len(KINDS)


def parse(raw: bytes, kind: type):
    return deserialize_message(raw, kind)


def send(client: Client, topic: str, payload) -> None:
    """Publish, then give a large image time to leave Fast DDS's 512 KB shared-memory segment
    (the inputs are best effort: a full segment loses samples)."""
    client.publish(topic, payload)
    if topic in ('depth/image_raw', 'body_index/image_raw'):
        client.spin_for(0.01)


class Stream:
    """The node, the client, the good frames and what the node published."""

    def __init__(self, node: NodeProcess, client: Client, good: list) -> None:
        self.node = node
        self.client = client
        self.frames = frames_of(good)
        self.expected = expected_outputs(good)
        self.next_frame = 0
        self.bad_serial = 0
        self.diagnostics: dict[str, str] = {}

    # Publishing.

    def last_stamp(self) -> int:
        return self.frames[self.next_frame - 1][0].stamp_ns

    def good_frame_messages(self, index: int) -> dict[str, object]:
        by_topic = {}
        for message in self.frames[index]:
            kind = Skeleton if message.topic == 'skeleton' else (
                CameraInfo if message.topic == 'depth/camera_info' else Image)
            by_topic[message.topic] = parse(message.raw, kind)
        return by_topic

    def bad_body(self, stamp: int, frame_id: str = 'kinect2_ir_optical_frame') -> Skeleton:
        """The good body's skeleton under a body id of its own, at ``stamp``."""
        self.bad_serial += 1
        skeleton = copy.deepcopy(self.good_frame_messages(self.next_frame - 1)['skeleton'])
        skeleton.body_id = BAD_BODY_BASE + self.bad_serial
        skeleton.header.stamp = conversions.ns_to_stamp(stamp)
        skeleton.header.frame_id = frame_id
        return skeleton

    def bad_depth(self, stamp: int) -> Image:
        depth = copy.deepcopy(self.good_frame_messages(self.next_frame - 1)['depth/image_raw'])
        depth.header.stamp = conversions.ns_to_stamp(stamp)
        return depth

    def publish_frame(self, frame: list, stamp: Optional[int] = None, transform=None) -> int:
        """Publish one frame (re-stamped when ``stamp`` is given) until its outputs come.

        A best-effort sample lost on the way is sent again (the node drops the duplicates).
        """
        stamp = frame[0].stamp_ns if stamp is None else stamp

        def answered() -> bool:
            return any(stamp_ns(msg) == stamp
                       for msg in self.client.received['skeleton_corrected'][-4:])
        for _ in range(10):
            for message in frame:
                payload = message.raw if stamp == message.stamp_ns else with_stamp(
                    message.raw, stamp)
                if transform is not None and message.topic == 'depth/image_raw':
                    payload = transform(parse(payload, Image))
                send(self.client, message.topic, payload)
            if self.client.spin_until(answered, 1.0):
                return stamp
        raise AssertionError(f'no output for frame {stamp}\n{self.node.output()[-3000:]}')

    def publish_good(self, count: int, transform=None) -> set[int]:
        """Publish the next ``count`` good frames, each after the previous one's outputs."""
        stamps = set()
        for _ in range(count):
            stamps.add(self.publish_frame(self.frames[self.next_frame], transform=transform))
            self.next_frame += 1
        return stamps

    def settle(self, seconds: float = 0.3) -> None:
        self.client.spin_for(seconds)

    def fresh_diagnostics(self) -> dict[str, str]:
        """The key/values of a report made after everything published so far was handled."""
        reports = len(self.client.received['/diagnostics'])
        assert self.client.spin_until(
            lambda: len(self.client.received['/diagnostics']) >= reports + 2, 10.0)
        self.diagnostics = self.client.diagnostics()
        return self.diagnostics


def counter(values: dict[str, str], key: str) -> int:
    return int(values.get(key, '0'))


def inject(stream: Stream, kind: str) -> None:
    """Publish one kind of bad input (several times), stamped around the last good frame."""
    last = stream.last_stamp()
    def publish(topic: str, payload) -> None:
        send(stream.client, topic, payload)
    between = [last + (k + 1) * PERIOD_NS // 8 for k in range(4)]
    if kind in ('encoding_rgb8', 'encoding_8uc1', 'size_mismatch', 'short_step', 'zero_size',
                'huge_size', 'float_nan_inf', 'all_zero_depth'):
        for stamp in between[:3]:
            depth = stream.bad_depth(stamp)
            if kind == 'encoding_rgb8':
                depth.encoding = 'rgb8'
            elif kind == 'encoding_8uc1':
                depth.encoding = '8UC1'
            elif kind == 'size_mismatch':
                depth.data = bytes(depth.data)[:-depth.step // 2]
            elif kind == 'short_step':
                depth.step = depth.width
                depth.data = bytes(depth.data)[:depth.step * depth.height]
            elif kind == 'zero_size':
                depth.height = depth.width = 0
                depth.step = 0
                depth.data = b''
            elif kind == 'huge_size':
                depth.height = depth.width = 4_000_000_000
                depth.step = 4_000_000_000
                depth.data = bytes(64)
            elif kind == 'float_nan_inf':
                metres = np.frombuffer(bytes(depth.data), np.uint16).reshape(
                    depth.height, depth.width).astype(np.float32) / 1000.0
                metres[100:140] = np.nan
                metres[200:230] = np.inf
                metres[300:320] = -np.inf
                depth = conversions.array_to_image(metres, '32FC1', depth.header)
            else:
                depth = conversions.array_to_image(
                    np.zeros((depth.height, depth.width), np.uint16), '16UC1', depth.header)
            publish('depth/image_raw', depth)
            publish('skeleton', stream.bad_body(stamp))
    elif kind in ('nonfinite_joints', 'negative_joints', 'not_tracked'):
        for stamp in between[:3]:
            skeleton = stream.bad_body(stamp)
            for index, joint in enumerate(skeleton.joints):
                if kind == 'nonfinite_joints' and index % 3 == 0:
                    joint.position.x = [np.nan, np.inf, -np.inf][index % 9 // 3]
                elif kind == 'negative_joints' and index % 4 == 0:
                    joint.position.z = -abs(joint.position.z)
                elif kind == 'not_tracked':
                    joint.tracking_state = TrackingState.NOT_TRACKED
            publish('depth/image_raw', stream.bad_depth(stamp))
            publish('skeleton', skeleton)
    elif kind == 'skeleton_without_depth':
        for stamp in between[:2]:
            publish('skeleton', stream.bad_body(stamp))
    elif kind == 'depth_without_skeleton':
        for stamp in between[:2]:
            publish('depth/image_raw', stream.bad_depth(stamp))
    elif kind == 'duplicate_stamps':
        # The last good frame once more, whole: its depth and skeleton are duplicates.
        for message in stream.frames[stream.next_frame - 1]:
            if message.topic in ('depth/image_raw', 'skeleton'):
                publish(message.topic, message.raw)
    elif kind == 'out_of_order':
        # A whole frame stamped between the two previous good frames, arriving late.
        stamp = last - PERIOD_NS // 2
        publish('depth/image_raw', stream.bad_depth(stamp))
        publish('skeleton', stream.bad_body(stamp))
    elif kind == 'zero_k':
        info = stream.good_frame_messages(stream.next_frame - 1)['depth/camera_info']
        info.k = [0.0] * 9
        for _ in range(3):
            publish('depth/camera_info', info)
    elif kind == 'frame_id_mismatch':
        for stamp in between[:2]:
            publish('depth/image_raw', stream.bad_depth(stamp))
            publish('skeleton', stream.bad_body(stamp, frame_id='camera_link'))
    elif kind == 'body_id_churn':
        # A new id in each of many frames, faster than people can come and go.
        for k in range(12):
            stamp = last + (k + 1) * PERIOD_NS // 16
            publish('depth/image_raw', stream.bad_depth(stamp))
            publish('skeleton', stream.bad_body(stamp))
            stream.settle(0.01)
    elif kind == 'truncated_skeleton':
        # Bytes that are no Skeleton at all: a serialized one cut short.
        for stamp in between[:2]:
            publish('depth/image_raw', stream.bad_depth(stamp))
            publish('skeleton', serialize_message(stream.bad_body(stamp))[:40])
    else:
        raise AssertionError(kind)


def to_big_endian(msg: Image) -> Image:
    depth = np.frombuffer(bytes(msg.data), np.uint16).reshape(msg.height, msg.width)
    big = Image(header=msg.header, height=msg.height, width=msg.width, encoding='16UC1',
                is_bigendian=1, step=msg.step)
    big.data = depth.astype('>u2').tobytes()
    return big


def assert_good_points(stream: Stream, stamps: set[int]) -> None:
    """The good frames' points are exactly the reference corrector's, one per frame and side."""
    for topic in POINT_TOPICS:
        got = [(stamp_ns(msg), np.array([msg.point.x, msg.point.y, msg.point.z]))
               for msg in stream.client.received[topic] if stamp_ns(msg) in stamps]
        want = [(stamp, point) for stamp, point in stream.expected.points[topic]
                if stamp in stamps]
        assert [s for s, _ in got] == [s for s, _ in want], topic
        for (_, point), (_, expected) in zip(got, want):
            np.testing.assert_allclose(point, expected, atol=1e-9, err_msg=topic)


def all_published_values_are_finite(client: Client) -> None:
    for topic in POINT_TOPICS:
        for msg in client.received[topic]:
            assert np.all(np.isfinite([msg.point.x, msg.point.y, msg.point.z])), topic
    for msg in client.received['skeleton_corrected']:
        assert np.all(np.isfinite([(j.position.x, j.position.y, j.position.z)
                                   for j in msg.joints]))
    for array in client.received['markers']:
        for marker in array.markers:
            values = [marker.pose.position.x, marker.pose.position.y, marker.pose.position.z]
            values += [c for p in marker.points for c in (p.x, p.y, p.z)]
            assert np.all(np.isfinite(values)), marker


@pytest.fixture(scope='module')
def stream(tmp_path_factory):
    good = [m for m in sim_messages(N_GOOD, seed=5) if m.topic != 'body_index/image_raw']
    log = tmp_path_factory.mktemp('node') / 'node.log'
    rclpy.init()
    # The declared defaults (those of CorrectorConfig), as the in-process reference uses.
    node = NodeProcess(log, *NODE_ARGS, params_file=None)
    client = Client('fuzz_client', node)
    try:
        assert client.wait_for_discovery(body_index=False), f'no discovery:\n{node.output()}'
        def ready() -> bool:
            values = client.diagnostics()
            return values.get('intrinsics') == 'CameraInfo'
        assert client.publish_until('depth/camera_info', good[0].raw, ready), node.output()
        fixture = Stream(node, client, good)
        fixture.publish_good(2)
        yield fixture
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()


@pytest.mark.parametrize('kind', list(KINDS))
def test_bad_input_is_survived_warned_counted_and_good_frames_stay_correct(stream, kind):
    key, text = KINDS[kind]
    before = stream.diagnostics or stream.fresh_diagnostics()
    log_before = len(stream.node.output())
    if kind == 'encoding_8uc1':
        time.sleep(WARN_THROTTLE_S)  # the rgb8 warning (same code) may not mute this one
    rss_before = rss_bytes(stream.node.process.pid)
    if kind == 'big_endian':
        stamps = stream.publish_good(GOOD_PER_KIND, transform=to_big_endian)
    else:
        inject(stream, kind)
        stream.settle(SYNC_WAIT_S + 0.1)  # past the synchronizer's bounded wait
        stamps = stream.publish_good(GOOD_PER_KIND)
    after = stream.fresh_diagnostics()
    log = stream.node.output()
    assert stream.node.alive(), log[-3000:]
    assert 'Traceback' not in log, log[-3000:]
    all_published_values_are_finite(stream.client)
    assert_good_points(stream, stamps)
    if kind == 'huge_size':
        # 4e9 x 4e9 pixels declared over 64 bytes: refused before anything is allocated.
        assert rss_bytes(stream.node.process.pid) - rss_before < 50 * 2 ** 20
    if key is not None:
        assert counter(after, key) > counter(before, key), (key, after)
        assert text in log[log_before:], f'no warning naming {text!r}:\n{log[log_before:]}'
    else:
        assert counter(after, 'frames dropped') == counter(before, 'frames dropped')


def test_a_repeated_problem_is_warned_about_once_per_throttle_period(stream):
    before = stream.fresh_diagnostics()
    log_before = len(stream.node.output())
    time.sleep(WARN_THROTTLE_S)
    last = stream.last_stamp()
    for k in range(8):
        depth = stream.bad_depth(last + k + 1)
        depth.encoding = 'bgr8'
        send(stream.client, 'depth/image_raw', depth)
        send(stream.client, 'skeleton', stream.bad_body(last + k + 1))
    stream.settle(0.2)
    after = stream.fresh_diagnostics()
    drops = counter(after, 'dropped bad_encoding') - counter(before, 'dropped bad_encoding')
    warnings = stream.node.output()[log_before:].count("'bgr8'")
    assert 1 <= warnings < drops, stream.node.output()[log_before:]


# Random parameter sets while frames stream.

WRITABLE = [item for _, item in all_settings() if not item.metadata.get('read_only')]
TYPE_OF = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
           float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
FIELD_OF = {'bool': 'bool_value', 'int': 'integer_value', 'float': 'double_value',
            'str': 'string_value'}
# Settings whose change would stop or reroute the outputs this test watches.
KEEP = {'publish_skeleton', 'publish_points', 'output_frame_id', 'check_frame_id',
        'sync_max_wait_s', 'sync_buffer_frames', 'body_index_mode', 'max_bodies',
        'publish_diagnostics'}


def value_message(value) -> ParameterValue:
    kind = type(value)
    message = ParameterValue(type=TYPE_OF[kind])
    setattr(message, FIELD_OF[kind.__name__], value)
    return message


def value_of(message: ParameterValue):
    return {ParameterType.PARAMETER_BOOL: message.bool_value,
            ParameterType.PARAMETER_INTEGER: message.integer_value,
            ParameterType.PARAMETER_DOUBLE: message.double_value,
            ParameterType.PARAMETER_STRING: message.string_value}.get(message.type)


def random_value(rng: random.Random, item, valid: bool):
    """A value for setting ``item``: within its range (valid) or broken in one of many ways."""
    meta, default = item.metadata, item.default
    low, high = meta.get('low'), meta.get('high')
    if valid:
        if isinstance(default, bool):
            return rng.choice([True, False])
        if isinstance(default, int):
            value = rng.randint(int(low), int(high)) if low is not None else default
            return value | 1 if meta.get('odd') else value
        if isinstance(default, float):
            return rng.uniform(low, high) if low is not None else default
        return rng.choice(meta['choices']) if meta.get('choices') else default
    if isinstance(default, bool):
        return rng.choice([1, 'yes', 0.5])
    if isinstance(default, (int, float)):
        broken = [str(default), float('nan') if isinstance(default, float) else 2.5]
        if high is not None:
            broken.append(type(default)(high + (1 if isinstance(default, int) else 1.0)))
        if low is not None:
            broken.append(type(default)(low - (1 if isinstance(default, int) else 1.0)))
        if meta.get('odd'):
            broken.append(int(low) + 1)
        return rng.choice(broken)
    if meta.get('choices'):
        return rng.choice(['', 'nonsense', 3])
    return 7


def get_values(client: Client, names: list[str]) -> dict:
    response = client.call(GetParameters, 'corrector/get_parameters',
                           GetParameters.Request(names=names))
    assert response is not None and len(response.values) == len(names)
    return {name: value_of(value) for name, value in zip(names, response.values)}


def test_random_parameter_sets_while_streaming_never_crash_or_half_apply(stream):
    rng = random.Random(7)
    client = stream.client
    candidates = [item for item in WRITABLE if item.name not in KEEP]
    names = [item.name for item in candidates]
    model = get_values(client, names)
    assert all(value is not None for value in model.values())
    clip = stream.frames[-4:]
    stamp = stream.frames[-1][0].stamp_ns + 10 ** 10
    for round_index in range(12):
        # Frames keep streaming between (and during) the calls.
        for frame in clip[:2]:
            stamp += PERIOD_NS
            for message in frame:
                send(client, message.topic, with_stamp(message.raw, stamp))
            client.spin_for(0.01)
        chosen = rng.sample(candidates, rng.randint(1, 4))
        invalid = rng.random() < 0.5
        broken = rng.randrange(len(chosen)) if invalid else -1
        values = [random_value(rng, item, index != broken) for index, item in enumerate(chosen)]
        messages = [ParameterMsg(name=item.name, value=value_message(value))
                    for item, value in zip(chosen, values)]
        if round_index % 2:
            response = client.call(SetParametersAtomically,
                                   'corrector/set_parameters_atomically',
                                   SetParametersAtomically.Request(parameters=messages))
            assert response is not None
            assert response.result.successful == (not invalid), (chosen, values,
                                                                 response.result.reason)
            if not invalid:
                model.update({item.name: value for item, value in zip(chosen, values)})
            else:
                assert response.result.reason
        else:
            response = client.call(SetParameters, 'corrector/set_parameters',
                                   SetParameters.Request(parameters=messages))
            assert response is not None and len(response.results) == len(chosen)
            # SetParameters applies each parameter on its own (rclpy's service): exactly the
            # ones reported successful changed, and every refused one kept its value.
            for index, (item, value, result) in enumerate(zip(chosen, values,
                                                              response.results)):
                assert result.successful == (index != broken), (item.name, value,
                                                               result.reason)
                if result.successful:
                    model[item.name] = value
        assert stream.node.alive(), stream.node.output()[-3000:]
        got = get_values(client, names)
        for name in names:
            if isinstance(model[name], float):
                assert got[name] == pytest.approx(model[name], rel=1e-12), name
            else:
                assert got[name] == model[name], name
    # The node still corrects frames, and nothing it published is non-finite.
    for frame in clip:
        stamp += PERIOD_NS
        stream.publish_frame(frame, stamp)
    log = stream.node.output()
    assert 'Traceback' not in log, log[-3000:]
    all_published_values_are_finite(client)


def test_an_atomic_set_with_one_invalid_value_changes_nothing(stream):
    client = stream.client
    names = ['publish_points', 'median_kernel', 'hand_length_m']
    before = get_values(client, names)
    request = SetParametersAtomically.Request(parameters=[
        ParameterMsg(name='publish_points', value=value_message(not before['publish_points'])),
        ParameterMsg(name='hand_length_m', value=value_message(0.3)),
        ParameterMsg(name='median_kernel', value=value_message(4))])
    response = client.call(SetParametersAtomically, 'corrector/set_parameters_atomically',
                           request)
    assert response is not None and not response.result.successful
    assert 'median_kernel' in response.result.reason
    assert get_values(client, names) == before
    # The refused publish_points=False did not reach the node either: points still come.
    stamp = stream.publish_frame(stream.frames[-1], stamp_ns(
        client.received['skeleton_corrected'][-1]) + PERIOD_NS)
    assert client.spin_until(lambda: any(stamp_ns(msg) == stamp for topic in POINT_TOPICS
                                         for msg in client.received[topic][-2:]), 5.0)


def test_writable_settings_cover_both_configs():
    names = {item.name for item in WRITABLE}
    assert 'median_kernel' in names and 'primary_body' in names
    assert 'state_file' not in names and 'input_queue_depth' not in names
    assert {item.name for item in WRITABLE} <= (
        {f for f in CorrectorConfig.__dataclass_fields__}
        | {f for f in NodeConfig.__dataclass_fields__})
