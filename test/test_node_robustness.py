"""After a burst of malformed messages the node keeps processing good frames correctly."""

from dataclasses import dataclass

import numpy as np
import pytest
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image

from kinhand_msgs.msg import Skeleton
from kinhand_ros import conversions
from kinhand_ros.core.joints import Joint, TrackingState
from kinhand_ros.core.types import Intrinsics
from node_harness import (FRAME_ID, POINT_TOPICS, Client, NodeProcess, assert_points_match,
                          expected_outputs, frames_of, replay, sim_messages, stamp_ns)

BURST_START_NS = 1_800_000_000_000_000_000
GOOD_START_NS = BURST_START_NS + 10 * 1_000_000_000
PERIOD_NS = 33_333_333
GOOD_FRAMES = 10
# The good frames are replayed with a sync wait longer than replay()'s resend interval, so a
# body index lost in transport is sent again before its frame is released without it (as in
# test_node_replay); the burst keeps the default wait, which its timeout cases rely on.
GOOD_SYNC_WAIT_S = 3.0


def template():
    """One clean simulated frame: CameraInfo, body index, depth, skeleton (rclpy messages)."""
    kinds = {'depth/camera_info': CameraInfo, 'body_index/image_raw': Image,
             'depth/image_raw': Image, 'skeleton': Skeleton}
    frame = frames_of(sim_messages(1, start_stamp_ns=BURST_START_NS, seed=5))[0]
    return {m.topic: deserialize_message(m.raw, kinds[m.topic]) for m in frame}


def restamp(msg, stamp, frame_id=FRAME_ID):
    msg.header = conversions.make_header(stamp, frame_id)
    return msg


@dataclass
class Case:
    """One malformed input: its messages, and how to tell that the node has seen it.

    ``seen`` is ('log', text): the node logged ``text``; ('output', None): a corrected
    skeleton of the case's stamp came out; ('diagnostics', key): the counter ``key`` is set.
    """

    name: str
    stamp: int
    messages: list
    seen: tuple


def index_image(base) -> Image:
    return deserialize_message(serialize_message(base['body_index/image_raw']), Image)


def burst_cases():
    """The malformed inputs, each with its own stamp and (churning) body id."""
    base = template()
    depth_mm = conversions.depth_to_array(base['depth/image_raw'])[0]
    header = conversions.make_header(0, FRAME_ID)
    cases = []

    def frame(name, depth=None, skeleton=None, extra=(), frame_id=FRAME_ID, seen=None,
              stamp=None, body_id=None):
        stamp = stamp or BURST_START_NS + len(cases) * PERIOD_NS
        messages = list(extra)
        if depth is not None:
            # With its body index, so the frame is complete as soon as it arrives.
            messages.append(('body_index/image_raw', restamp(index_image(base), stamp)))
            messages.append(('depth/image_raw', restamp(depth, stamp)))
        if skeleton is not False:
            body = skeleton if skeleton is not None else copy_skeleton(base['skeleton'])
            body.body_id = body_id or 900 + len(cases)  # body_id churn: a new body per case
            messages.append(('skeleton', restamp(body, stamp, frame_id)))
        cases.append(Case(name, stamp, messages, seen or ('log', f'frame {stamp}')))

    def depth16(array=depth_mm):
        return conversions.array_to_image(array, '16UC1', header)

    rgb = Image(height=42, width=51, encoding='rgb8', step=51 * 3)  # small: it is refused
    rgb.data = bytes(42 * 51 * 3)
    frame('rgb8', rgb)
    mono = conversions.array_to_image(np.zeros((424, 512), np.uint8), 'mono8', header)
    mono.encoding = '8UC1'
    frame('8UC1', mono)
    big = depth16()
    big.is_bigendian = 1
    big.data = depth_mm.astype('>u2').tobytes()
    frame('big-endian 16UC1 (valid)', big, seen=('output', None))
    metres = depth_mm.astype(np.float32) / 1000.0
    metres[::7, ::5] = np.nan
    metres[::11, ::3] = np.inf
    frame('32FC1 with NaN and inf', conversions.array_to_image(metres, '32FC1', header),
          seen=('output', None))
    bad_step = depth16()
    bad_step.step += 2
    frame('step disagrees with data', bad_step)
    frame('zero size', Image(encoding='16UC1'))
    huge = Image(height=16000, width=16000, step=32000, encoding='16UC1')
    huge.data = bytes(64)
    frame('huge declared size over small data', huge)
    frame('all-zero depth', depth16(np.zeros_like(depth_mm)), seen=('output', None))
    corrupt = copy_skeleton(base['skeleton'])
    corrupt.joints[Joint.HAND_LEFT].position.x = float('nan')
    corrupt.joints[Joint.WRIST_RIGHT].position.z = float('inf')
    corrupt.joints[Joint.ELBOW_LEFT].position.z = -1.0
    frame('NaN, inf and negative joints', depth16(), corrupt)
    untracked = copy_skeleton(base['skeleton'])
    for joint in untracked.joints:
        joint.tracking_state = TrackingState.NOT_TRACKED
    frame('every joint NOT_TRACKED', depth16(), untracked)
    frame('skeleton without depth', seen=('diagnostics', 'dropped sync.no_depth'))
    frame('depth without skeleton', depth16(), skeleton=False,
          seen=('diagnostics', 'dropped sync.depth_without_skeleton'))
    zero_k = restamp(CameraInfo(height=424, width=512, k=[0.0] * 9), 0)
    frame('CameraInfo with a zero K', depth16(), extra=[('depth/camera_info', zero_k)],
          seen=('log', 'CameraInfo ignored'))
    frame('frame_id disagrees', depth16(), frame_id='some_other_frame')
    repeat = next(case for case in cases if case.name == 'all-zero depth')
    cases.append(Case('a frame sent again', repeat.stamp, repeat.messages,
                      ('diagnostics', 'dropped sync.duplicate_depth')))
    late = BURST_START_NS + (len(cases) + 2) * PERIOD_NS
    frame('newer stamp first', depth16(), stamp=late, seen=('output', None), body_id=980)
    frame('older stamp after it', depth16(), stamp=late - PERIOD_NS, seen=('output', None),
          body_id=981)
    return base, depth_mm, cases


def copy_skeleton(msg):
    copy = Skeleton(body_id=msg.body_id)
    for target, source in zip(copy.joints, msg.joints):
        target.position.x, target.position.y, target.position.z = (
            source.position.x, source.position.y, source.position.z)
        target.tracking_state = source.tracking_state
    return copy


def seen(client: Client, node: NodeProcess, case: Case) -> bool:
    kind, what = case.seen
    if kind == 'log':
        return what in node.output()
    if kind == 'output':
        return case.stamp in {stamp_ns(m) for m in client.received['skeleton_corrected']}
    return int(client.diagnostics().get(what, 0)) > 0


def deliver(client: Client, messages: list, observed, attempts: int = 6,
            wait_s: float = 1.5) -> bool:
    """Send messages (spaced) until ``observed()``; best effort may lose a large sample."""
    for _ in range(attempts):
        for topic, msg in messages:
            client.publish(topic, msg)
            client.spin_for(0.02)
        if client.spin_until(observed, wait_s):
            return True
    return False


@pytest.fixture(scope='module')
def good_stream():
    return sim_messages(GOOD_FRAMES, start_stamp_ns=GOOD_START_NS, seed=6)


@pytest.fixture(scope='module')
def session(tmp_path_factory, good_stream):
    folder = tmp_path_factory.mktemp('robust')
    rclpy.init()
    node = NodeProcess(folder / 'node.log', '-p', 'warn_throttle_s:=0.0', '-p',
                       'diagnostics_period_s:=0.25')
    client = Client('robust_client', node)
    try:
        assert client.wait_for_discovery(), f'no discovery:\n{node.output()}'
        base, depth_mm, cases = burst_cases()
        assert client.publish_until('depth/camera_info', base['depth/camera_info'], lambda: (
            client.diagnostics().get('intrinsics') == 'CameraInfo'
            and client.diagnostics().get('body index paired') == 'True')), node.output()
        for case in cases:
            assert deliver(client, case.messages, lambda: seen(client, node, case)), (
                case.name, node.output())
        # A CameraInfo whose size disagrees with the images: the next frame is skipped...
        wrong = conversions.intrinsics_to_camera_info(
            Intrinsics(365.0, 365.0, 320.0, 240.0, 640, 480), conversions.make_header(0, ''))
        assert deliver(client, [('depth/camera_info', wrong)],
                       lambda: 'CameraInfo says' in node.output() or '640, height=480'
                       in node.output())
        stamp = BURST_START_NS + 100 * PERIOD_NS
        skipped = [('body_index/image_raw', restamp(index_image(base), stamp)),
                   ('depth/image_raw', restamp(conversions.array_to_image(
                       depth_mm, '16UC1', conversions.make_header(0, '')), stamp)),
                   ('skeleton', restamp(copy_skeleton(base['skeleton']), stamp))]
        assert deliver(client, skipped, lambda: f'frame {stamp} skipped: depth image is '
                       '512x424, CameraInfo says 640x480' in node.output()), node.output()
        # ...until a good one comes.
        intrinsics_logged = node.output().count('intrinsics from CameraInfo')
        assert deliver(client, [('depth/camera_info', base['depth/camera_info'])],
                       lambda: node.output().count('intrinsics from CameraInfo')
                       > intrinsics_logged)
        wait = Parameter(name='sync_max_wait_s', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=GOOD_SYNC_WAIT_S))
        response = client.call(SetParameters, 'corrector/set_parameters',
                               SetParameters.Request(parameters=[wait]))
        assert response is not None and response.results[0].successful, node.output()
        replay(client, good_stream)
        client.spin_for(0.6)  # one more diagnostics report
        exit_code = node.interrupt()
        yield client, node, cases, exit_code
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()


def test_every_bad_input_is_counted_by_its_reason(session):
    client, _, _, _ = session
    values = client.diagnostics()
    for key in ('dropped bad_encoding', 'dropped size_mismatch', 'dropped zero_size',
                'dropped frame_id_mismatch', 'dropped camera_info_size_mismatch',
                'dropped sync.no_depth', 'dropped sync.depth_without_skeleton',
                'dropped sync.duplicate_depth', 'dropped sync.duplicate_skeleton',
                'dropped sync.duplicate_body_index',
                'problem bad_camera_info', 'problem nonfinite_joint',
                'problem joint_behind_camera', 'problem no_tracked_joint',
                'problem depth_nonfinite', 'problem depth_all_zero', 'problem out_of_order',
                'problem body_id_churn'):
        assert int(values.get(key, 0)) >= 1, (key, values)
    assert int(values['dropped bad_encoding']) == 2  # rgb8 and 8UC1
    assert int(values['dropped size_mismatch']) == 2  # bad step and huge declared size


def test_bad_inputs_are_logged_and_never_crash(session):
    _, node, _, exit_code = session
    output = node.output()
    for words in ("encoding 'rgb8'", "encoding '8UC1'", 'image size is 0x0', 'data has 64 bytes',
                  "frame_id 'some_other_frame'", 'CameraInfo ignored',
                  'nonfinite_joint', 'depth image is 512x424, CameraInfo says 640x480',
                  'skeletons dropped: their depth image never arrived (no_depth)',
                  'depth images ignored: their stamp was already received'):
        assert words in output, words
    assert 'Traceback' not in output
    assert exit_code == 0, output


def test_decodable_bad_frames_give_finite_outputs(session):
    client, _, cases, _ = session
    stamps = {case.stamp for case in cases}
    published = {stamp_ns(msg) for topic in POINT_TOPICS for msg in client.received[topic]}
    by_name = {case.name: case.stamp for case in cases}
    for name in ('big-endian 16UC1 (valid)', '32FC1 with NaN and inf',
                 'NaN, inf and negative joints'):
        assert by_name[name] in published, name
    for name in ('rgb8', '8UC1', 'zero size', 'step disagrees with data', 'frame_id disagrees'):
        assert by_name[name] not in published, name
    for topic in POINT_TOPICS:
        for msg in client.received[topic]:
            assert np.all(np.isfinite([msg.point.x, msg.point.y, msg.point.z]))
    for msg in client.received['skeleton_corrected']:
        assert np.all(np.isfinite([(j.position.x, j.position.y, j.position.z)
                                   for j in msg.joints]))
    assert stamps & {stamp_ns(m) for m in client.received['skeleton_corrected']}


def test_good_frames_after_the_burst_are_processed_correctly(session, good_stream):
    client, _, _, _ = session
    expected = expected_outputs(good_stream)
    for topic in POINT_TOPICS:
        assert len(expected.points[topic]) == GOOD_FRAMES, topic
    good = {frame[0].stamp_ns for frame in frames_of(good_stream)}
    assert_points_match(client, expected, stamps=good)
