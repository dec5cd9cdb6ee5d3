"""After a burst of malformed messages the node keeps processing good frames correctly."""

import numpy as np
import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image

from kinhand_msgs.msg import Skeleton
from kinhand_ros import conversions
from kinhand_ros.core.joints import Joint, TrackingState
from node_harness import (FRAME_ID, POINT_TOPICS, Client, NodeProcess, assert_points_match,
                          expected_outputs, frames_of, replay, sim_messages, stamp_ns)

BURST_START_NS = 1_800_000_000_000_000_000
GOOD_START_NS = BURST_START_NS + 10 * 1_000_000_000
PERIOD_NS = 33_333_333
GOOD_FRAMES = 10


def template():
    """One clean simulated frame: CameraInfo, body index, depth, skeleton (rclpy messages)."""
    kinds = {'depth/camera_info': CameraInfo, 'body_index/image_raw': Image,
             'depth/image_raw': Image, 'skeleton': Skeleton}
    frame = frames_of(sim_messages(1, start_stamp_ns=BURST_START_NS, seed=5))[0]
    return {m.topic: deserialize_message(m.raw, kinds[m.topic]) for m in frame}


def restamp(msg, stamp, frame_id=FRAME_ID):
    msg.header = conversions.make_header(stamp, frame_id)
    return msg


def burst_cases():
    """(name, messages) per malformed case, each with its own stamp and body id."""
    base = template()
    depth_mm = conversions.depth_to_array(base['depth/image_raw'])[0]
    cases = []

    def frame(name, depth=None, skeleton=None, extra=(), frame_id=FRAME_ID):
        index = len(cases)
        stamp = BURST_START_NS + index * PERIOD_NS
        messages = list(extra)
        if depth is not None:
            # With its body index, so the frame is complete as soon as it arrives.
            messages.append(('body_index/image_raw', restamp(index_image(), stamp)))
            messages.append(('depth/image_raw', restamp(depth, stamp)))
        if skeleton is not False:
            body = skeleton if skeleton is not None else deserialize_like(base['skeleton'])
            body.body_id = 900 + index  # body_id churn: every case is a new body
            messages.append(('skeleton', restamp(body, stamp, frame_id)))
        cases.append((name, stamp, messages))

    header = conversions.make_header(0, FRAME_ID)

    def index_image():
        return deserialize_message(serialize_message(base['body_index/image_raw']), Image)

    rgb = Image(height=42, width=51, encoding='rgb8', step=51 * 3)  # small: it is refused
    rgb.data = bytes(42 * 51 * 3)
    frame('rgb8', rgb)
    frame('8UC1', conversions.array_to_image(np.zeros((424, 512), np.uint8), 'mono8', header))
    dict(cases[-1][2])['depth/image_raw'].encoding = '8UC1'
    big = conversions.array_to_image(depth_mm, '16UC1', header)
    big.is_bigendian = 1
    big.data = depth_mm.astype('>u2').tobytes()
    frame('big-endian 16UC1 (valid)', big)
    metres = depth_mm.astype(np.float32) / 1000.0
    metres[::7, ::5] = np.nan
    metres[::11, ::3] = np.inf
    frame('32FC1 with NaN and inf', conversions.array_to_image(metres, '32FC1', header))
    bad_step = conversions.array_to_image(depth_mm, '16UC1', header)
    bad_step.step += 2
    frame('step disagrees with data', bad_step)
    frame('zero size', Image(encoding='16UC1'))
    huge = Image(height=16000, width=16000, step=32000, encoding='16UC1')
    huge.data = bytes(64)
    frame('huge declared size over small data', huge)
    frame('all-zero depth', conversions.array_to_image(np.zeros_like(depth_mm), '16UC1',
                                                       header))
    corrupt = deserialize_like(base['skeleton'])
    corrupt.joints[Joint.HAND_LEFT].position.x = float('nan')
    corrupt.joints[Joint.WRIST_RIGHT].position.z = float('inf')
    corrupt.joints[Joint.ELBOW_LEFT].position.z = -1.0
    frame('NaN, inf and negative joints', conversions.array_to_image(depth_mm, '16UC1', header),
          corrupt)
    untracked = deserialize_like(base['skeleton'])
    for joint in untracked.joints:
        joint.tracking_state = TrackingState.NOT_TRACKED
    frame('every joint NOT_TRACKED', conversions.array_to_image(depth_mm, '16UC1', header),
          untracked)
    frame('skeleton without depth')
    frame('depth without skeleton', conversions.array_to_image(depth_mm, '16UC1', header),
          skeleton=False)
    zero_k = CameraInfo(height=424, width=512, k=[0.0] * 9)
    frame('CameraInfo with a zero K', conversions.array_to_image(depth_mm, '16UC1', header),
          extra=[('depth/camera_info', restamp(zero_k, 0))])
    frame('frame_id disagrees', conversions.array_to_image(depth_mm, '16UC1', header),
          frame_id='some_other_frame')
    return base, depth_mm, cases


def deserialize_like(msg):
    copy = Skeleton(body_id=msg.body_id)
    for target, source in zip(copy.joints, msg.joints):
        target.position.x, target.position.y, target.position.z = (
            source.position.x, source.position.y, source.position.z)
        target.tracking_state = source.tracking_state
    return copy


@pytest.fixture(scope='module')
def good_stream():
    return sim_messages(GOOD_FRAMES, start_stamp_ns=GOOD_START_NS, seed=6)


@pytest.fixture(scope='module')
def session(tmp_path_factory, good_stream):
    folder = tmp_path_factory.mktemp('robust')
    rclpy.init()
    node = NodeProcess(folder / 'node.log', '-p', 'warn_throttle_s:=0.0')
    client = Client('robust_client', node)
    try:
        assert client.wait_for_discovery(), f'no discovery:\n{node.output()}'
        base, depth_mm, cases = burst_cases()
        assert client.publish_until('depth/camera_info', base['depth/camera_info'], lambda: (
            client.diagnostics().get('intrinsics') == 'CameraInfo'
            and client.diagnostics().get('body index paired') == 'True')), node.output()
        for _, _, messages in cases:
            for topic, msg in messages:
                client.publish(topic, msg)
                client.spin_for(0.02)
            client.spin_for(0.05)
        # Duplicates and out-of-order stamps: the all-zero case again, then two new stamps
        # sent newest first.
        for _, _, messages in [case for case in cases if case[0] == 'all-zero depth']:
            for topic, msg in messages:
                client.publish(topic, msg)
                client.spin_for(0.02)
        late = BURST_START_NS + (len(cases) + 2) * PERIOD_NS
        early = late - PERIOD_NS
        for stamp, body_id in ((late, 980), (early, 981)):
            client.publish('body_index/image_raw', restamp(deserialize_message(
                serialize_message(base['body_index/image_raw']), Image), stamp))
            client.spin_for(0.02)
            client.publish('depth/image_raw', restamp(
                conversions.array_to_image(depth_mm, '16UC1', conversions.make_header(0, '')),
                stamp))
            client.spin_for(0.02)
            skeleton = deserialize_like(base['skeleton'])
            skeleton.body_id = body_id
            client.publish('skeleton', restamp(skeleton, stamp))
            client.spin_for(0.05)
        # A CameraInfo whose size disagrees with the images: the next frame is skipped.
        wrong = conversions.intrinsics_to_camera_info(
            conversions.camera_info_to_intrinsics(base['depth/camera_info']).__class__(
                365.0, 365.0, 320.0, 240.0, 640, 480), conversions.make_header(0, FRAME_ID))
        client.publish('depth/camera_info', wrong)
        client.spin_for(0.3)
        stamp = late + PERIOD_NS
        client.publish('body_index/image_raw', restamp(deserialize_message(
            serialize_message(base['body_index/image_raw']), Image), stamp))
        client.spin_for(0.02)
        client.publish('depth/image_raw', restamp(
            conversions.array_to_image(depth_mm, '16UC1', conversions.make_header(0, '')),
            stamp))
        client.spin_for(0.02)
        skeleton = deserialize_like(base['skeleton'])
        skeleton.body_id = 990
        client.publish('skeleton', restamp(skeleton, stamp))
        assert client.spin_until(lambda: int(client.diagnostics().get(
            'dropped camera_info_size_mismatch', 0)) > 0, 10.0), client.diagnostics()
        client.publish('depth/camera_info', base['depth/camera_info'])
        client.spin_for(0.3)
        burst_diagnostics = dict(client.diagnostics())
        good_start = {len(client.received[topic]) for topic in POINT_TOPICS}
        replay(client, good_stream)
        exit_code = node.interrupt()
        yield client, node, cases, burst_diagnostics, good_start, exit_code
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()


def test_every_bad_input_is_counted_by_its_reason(session):
    client, _, _, _, _, _ = session
    values = client.diagnostics()
    for key in ('dropped bad_encoding', 'dropped size_mismatch', 'dropped zero_size',
                'dropped frame_id_mismatch', 'dropped camera_info_size_mismatch',
                'dropped sync.no_depth', 'dropped sync.depth_without_skeleton',
                'dropped sync.duplicate_depth', 'dropped sync.duplicate_skeleton',
                'dropped sync.duplicate_body_index',
                'problem bad_camera_info', 'problem nonfinite_joint',
                'problem joint_behind_camera', 'problem no_tracked_joint'):
        assert int(values.get(key, 0)) >= 1, (key, values)
    assert int(values['dropped bad_encoding']) == 2  # rgb8 and 8UC1
    assert int(values['dropped size_mismatch']) == 2  # bad step and huge declared size


def test_bad_inputs_are_logged_and_never_crash(session):
    _, node, _, _, _, exit_code = session
    output = node.output()
    for words in ("encoding 'rgb8'", "encoding '8UC1'", 'image size is 0x0', 'data has 64 bytes',
                  "frame_id 'some_other_frame'", 'CameraInfo ignored',
                  'nonfinite_joint', 'depth image is 512x424, CameraInfo says 640x480'):
        assert words in output, words
    assert 'Traceback' not in output
    assert exit_code == 0, output


def test_decodable_bad_frames_give_finite_outputs(session):
    client, _, cases, _, _, _ = session
    stamps = {stamp for _, stamp, _ in cases}
    published = {stamp_ns(msg) for topic in POINT_TOPICS for msg in client.received[topic]}
    by_name = {name: stamp for name, stamp, _ in cases}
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
    client, _, _, _, _, _ = session
    expected = expected_outputs(good_stream)
    for topic in POINT_TOPICS:
        assert len(expected.points[topic]) == GOOD_FRAMES, topic
    good = {frame[0].stamp_ns for frame in frames_of(good_stream)}
    assert_points_match(client, expected, stamps=good)
