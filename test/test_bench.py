"""Smoke run of the benchmarks at tiny sizes: the structure is complete and every figure is
finite. Timings are never asserted (they belong to BENCHMARKS.md, not to CI)."""

import dataclasses
import json
import math
import os
import time

import numpy as np
import pytest
import rclpy
import yaml
from geometry_msgs.msg import PointStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message

from kinhand_ros import conversions
from kinhand_ros.bench import frames, messages, passthrough, stats
from kinhand_ros.bench.__main__ import main
from kinhand_ros.bench.passthrough import PassThroughNode
from kinhand_ros.node_io import POINT_TOPICS
from kinhand_ros.bench.report import markdown, range_rows, rows
from kinhand_ros.bench.run import BODY_COUNTS, PIXEL_SIZES, QUICK, TRANSPORTS
from kinhand_ros.bench.share import OVERRIDDEN_TOPICS, override_params, pooled, round_frames
from kinhand_ros.bench.transport import stay_private
from kinhand_ros.core.joints import Joint
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.evaluation.replay import input_publishers
from kinhand_ros.sim import SceneConfig
from kinhand_ros.sim.config import CAMERAS


def _numbers(value, path='figures'):
    """Every number in a nested structure, with where it sits."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield path, value
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _numbers(item, f'{path}.{key}')
    elif isinstance(value, (list, tuple)):
        for index, item in enumerate(value):
            yield from _numbers(item, f'{path}[{index}]')


@pytest.fixture(scope='module')
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('bench') / 'bench.json'
    assert main(['--quick', '--json', str(out)]) == 0
    return json.loads(out.read_text())


def test_every_section_is_measured(quick_run):
    for section in ('machine', 'core', 'core_paced', 'bodies', 'bodies_paced', 'pixels',
                    'ranges', 'node', 'offline'):
        assert section in quick_run, section
    assert set(quick_run['bodies']) == {str(count) for count in BODY_COUNTS}
    assert set(quick_run['pixels']) == {f'{w}x{h}' for w, h in PIXEL_SIZES}
    assert set(quick_run['ranges']) == set(frames.CAMERA_SIZES)
    for scenes in quick_run['ranges'].values():
        assert set(scenes) == {f'{d:g}' for d in QUICK.range_distances} | {'mix6'}
    assert set(quick_run['node']) == set(QUICK.transports) == set(TRANSPORTS)
    for item in quick_run['node'].values():
        assert 'error' not in item, item.get('error')
        assert {'at_30hz', 'ladder', 'max_rate_hz'} <= set(item['latency'])
    shipped, default = quick_run['node']['large_shm'], quick_run['node']['default']
    assert set(shipped['memory']['rss_mib']) == {str(c) for c in QUICK.memory}
    assert set(shipped['share']) == {f'{d:g}' for d in QUICK.share_distances}
    assert 'reliable_override' in default and 'share' not in default
    assert 'error' not in quick_run['offline']


def test_every_figure_is_finite_and_none_is_missing(quick_run):
    # JSON writes NaN as null: a None anywhere is a figure that was not measured.
    def nulls(value, path='figures'):
        if value is None:
            yield path
        elif isinstance(value, dict):
            for key, item in value.items():
                yield from nulls(item, f'{path}.{key}')
        elif isinstance(value, list):
            for index, item in enumerate(value):
                yield from nulls(item, f'{path}[{index}]')
    # Except where the default transport lost frames: no best rate without loss when even
    # 30 Hz lost some, and no latency for a run that lost every frame.
    expected = []
    for name, item in quick_run['node'].items():
        runs = {'latency.at_30hz': item['latency']['at_30hz']}
        if 'reliable_override' in item:
            runs['reliable_override.at_30hz'] = item['reliable_override']['at_30hz']
        if runs['latency.at_30hz']['lost'] > 0:
            expected.append(f'figures.node.{name}.latency.max_rate_run')
        at_30 = runs['latency.at_30hz']
        if at_30['lost'] == at_30['frames']:
            # Nothing reached the node: its /diagnostics has no core time to report.
            expected.append(f'figures.node.{name}.latency.node_core_time_p50_ms')
        expected += [f'figures.node.{name}.{where}.{summary}.{figure}'
                     for where, run in runs.items() if run['lost'] == run['frames']
                     for summary in ('latency', 'latency_dds')
                     for figure in ('median_ms', 'p99_ms', 'mean_ms')]
    assert sorted(nulls(quick_run)) == sorted(expected)
    numbers = dict(_numbers(quick_run))
    assert all(math.isfinite(value) for value in numbers.values())


def test_the_quick_run_really_ran(quick_run):
    core = quick_run['core']
    assert core['core']['n'] == QUICK.core_frames - QUICK.core_warmup
    assert core['core']['median_ms'] > 0 and core['median_blur']['median_ms'] > 0
    paced = quick_run['core_paced']
    assert paced['core']['n'] == QUICK.core_frames - QUICK.core_warmup
    assert paced['control']['after_idle_us'] > 0 and paced['control']['warm_us'] > 0
    six, one = quick_run['bodies']['6'], quick_run['bodies']['1']
    assert six['bodies'] == 6.0
    # One body is the per-frame part plus one body; six are the per-frame part plus six.
    assert six['frame_part_ms'] + six['per_extra_body_ms'] == pytest.approx(
        one['core']['median_ms'])
    assert six['frame_part_ms'] + 6 * six['per_extra_body_ms'] == pytest.approx(
        six['core']['median_ms'])
    assert quick_run['pixels']['1024x1024']['pixels'] == 1024 * 1024
    node = quick_run['node']['large_shm']
    at_30 = node['latency']['at_30hz']
    assert at_30['frames'] == QUICK.node_sustained
    assert at_30['latency']['n'] > 0 and at_30['node_cpu'] > 0
    assert all(value > 50 for value in node['memory']['rss_mib'].values())
    assert quick_run['offline']['frames'] == QUICK.offline_frames


def test_every_range_cell_timed_its_own_size(quick_run):
    timed = QUICK.range_frames * (QUICK.range_plays - 1)
    for size, scenes in quick_run['ranges'].items():
        width, height = (int(side) for side in size.split('x'))
        for name, item in scenes.items():
            assert item['pixels'] == width * height, (size, name)
            assert item['core']['n'] == timed and item['median_blur']['n'] == timed
            assert item['bodies'] == (6.0 if name == 'mix6' else 1.0), (size, name)
            assert item['arms'] > 0 and 0 <= item['hands_from_depth'] <= 1


def test_the_share_compares_the_corrector_with_the_pass_through(quick_run):
    for item in quick_run['node']['large_shm']['share'].values():
        mine, floor = item['corrector'], item['passthrough']
        for run in (mine, floor):
            assert run['frames'] == QUICK.node_sustained and run['latency']['n'] > 0
            assert run['rounds'] == QUICK.share_rounds
            assert 'latency_samples_s' not in run
        assert item['share_p99_ms'] == pytest.approx(
            mine['latency']['p99_ms'] - floor['latency']['p99_ms'])
        assert item['p99_ratio'] == pytest.approx(
            mine['latency']['p99_ms'] / floor['latency']['p99_ms'])


def test_the_share_rounds_split_the_frames_and_pool_the_samples():
    assert round_frames(300, 4) == [75, 75, 75, 75]
    assert round_frames(7, 3) == [3, 2, 2]
    assert round_frames(2, 4) == [1, 1]
    runs = [{'rate_hz': 30.0, 'achieved_hz': hz, 'frames': frames, 'lost': lost,
             'latency_samples_s': samples, 'latency_dds_samples_s': samples,
             'node_cpu': cpu, 'bench_cpu': 0.1}
            for hz, frames, lost, samples, cpu in ((29.0, 2, 1, [0.001, 0.002], 0.2),
                                                   (30.0, 1, 0, [0.009], 0.5))]
    pool = pooled(runs)
    assert pool['frames'] == 3 and pool['lost'] == 1 and pool['rounds'] == 2
    assert pool['latency']['n'] == 3 and pool['latency']['median_ms'] == pytest.approx(2.0)
    assert pool['achieved_hz'] == 29.0 and pool['node_cpu'] == pytest.approx(0.3)


def test_the_reliable_override_reports_what_the_node_applied(quick_run):
    override = quick_run['node']['default']['reliable_override']
    reliability = override['subscription_reliability']
    # Every input the override names was found on the graph, with the node's QoS.
    assert set(reliability) == set(OVERRIDDEN_TOPICS)
    assert set(reliability.values()) <= {'reliable', 'best_effort'}, reliability
    assert override['override_applied'] == all(v == 'reliable' for v in reliability.values())
    assert override['at_30hz']['frames'] == QUICK.node_sustained
    row = next(value for name, value, _, _ in rows(quick_run) if 'overridden' in name)
    assert ('NOT APPLIED' in row) != override['override_applied']


def test_the_table_has_a_row_per_figure_with_a_verdict_for_each_target(quick_run):
    table = rows(quick_run)
    verdicts = [verdict for _, _, target, verdict in table if target]
    sizes = len(frames.CAMERA_SIZES)
    # core ratio, six walking bodies, two larger resized sizes, every range cell (one row),
    # six mixed bodies per size, loss under the shipped profile and under the override, the
    # share per distance, memory, offline rate and offline ratio.
    assert len(verdicts) == 1 + 1 + 2 + 1 + sizes + 2 + len(QUICK.share_distances) + 1 + 2
    assert all(verdict in ('met', '**missed**') for verdict in verdicts)
    grid = range_rows(quick_run)
    assert grid[0] == ['distance', *frames.CAMERA_SIZES]
    assert len(grid) == 1 + len(QUICK.range_distances) + 1
    assert all(cell.split()[1] in ('met', '**missed**') for row in grid[1:] for cell in row[1:])
    text = markdown(quick_run)
    assert text.startswith('| figure | value | target |')
    assert '| distance | 320x240 | 512x424 | 640x576 |' in text
    assert 'nproc' in text


def test_the_override_params_file_names_the_ros_parameters(tmp_path):
    def flatten(tree, prefix=''):
        for key, value in tree.items():
            name = f'{prefix}.{key}' if prefix else key
            yield from flatten(value, name) if isinstance(value, dict) else [(name, value)]
    loaded = yaml.safe_load(override_params(tmp_path / 'override.yaml').read_text())
    parameters = dict(flatten(loaded['corrector']['ros__parameters']))
    assert parameters == {f'qos_overrides.{topic}.subscription.reliability': 'reliable'
                          for topic in OVERRIDDEN_TOPICS}


def test_the_pass_through_publishes_the_raw_hands_and_wrists_of_a_complete_frame():
    frame = frames.paper_frames(1)[0]
    serialized = messages.serialize_frame(frame)
    context = rclpy.Context()
    rclpy.init(context=context)
    received = {}
    try:
        node = PassThroughNode(context=context)
        feeder = rclpy.create_node('kinhand_bench_test_feeder', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.add_node(feeder)
        publishers = input_publishers(feeder, messages.TOPIC_TYPES)
        for topic in ('hand_left', 'wrist_right'):
            feeder.create_subscription(PointStamped, topic,
                                       lambda msg, topic=topic: received.setdefault(topic, msg),
                                       10)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and not all(
                p.get_subscription_count() for p in publishers.values()):
            executor.spin_once(timeout_sec=0.05)
        for topic, raw in serialized.messages:
            publishers[topic].publish(raw)
        while time.monotonic() < deadline and len(received) < 2:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        node.destroy_node()
        feeder.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    assert set(received) == {'hand_left', 'wrist_right'}
    body = frame.skeletons[0]
    for topic, joint in (('hand_left', Joint.HAND_LEFT), ('wrist_right', Joint.WRIST_RIGHT)):
        point = received[topic].point
        assert [point.x, point.y, point.z] == pytest.approx(body.positions[joint])
        assert received[topic].header.stamp.sec * 10**9 + received[
            topic].header.stamp.nanosec == frame.stamp_ns


def test_the_pass_through_has_no_event_handlers_as_the_corrector_has_none():
    # Each handler is a waitable in every executor wait: rclpy's defaults would slow the
    # pass-through alone and flatter the corrector's share.
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = PassThroughNode(context=context)
        inputs = [s for s in node.subscriptions if s.topic_name.lstrip('/') in (
            'depth/image_raw', 'depth/camera_info', 'skeleton', 'body_index/image_raw')]
        outputs = [p for p in node.publishers if p.topic_name.lstrip('/') in (
            *POINT_TOPICS, 'skeleton_corrected')]
        assert len(inputs) == 4 and len(outputs) == len(POINT_TOPICS) + 1
        assert [s.event_handlers for s in inputs] == [[]] * 4
        assert [p.event_handlers for p in outputs] == [[]] * len(outputs)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_the_pass_through_reads_a_repeated_camera_info_once_as_the_corrector(monkeypatch):
    # The corrector skips a CameraInfo that repeats the last but for its stamp: a
    # pass-through that decoded every one would spend on the critical path what the
    # corrector does not, and flatter its share.
    frame = frames.paper_frames(1)[0]
    serialized = messages.serialize_frame(frame)
    context = rclpy.Context()
    rclpy.init(context=context)
    read = []
    decode = passthrough.conversions.camera_info_from_cdr
    monkeypatch.setattr(passthrough.conversions, 'camera_info_from_cdr',
                        lambda raw: read.append(raw) or decode(raw))
    try:
        node = PassThroughNode(context=context)
        for stamp in range(1, 4):
            node._on_camera_info(dict(serialized.stamped(stamp * 10**9))['depth/camera_info'])
        assert len(read) == 1, 'the same intrinsics, restamped: read once'
        moved = dataclasses.replace(frame.intrinsics, cx=frame.intrinsics.cx + 1.0)
        info = conversions.intrinsics_to_camera_info(moved, conversions.make_header(5, 'x'))
        node._on_camera_info(bytes(serialize_message(info)))
        assert len(read) == 2, 'new intrinsics are read'
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_the_sim_cameras_render_their_own_size():
    assert SceneConfig().intrinsics == Intrinsics.kinect_v2()  # the default is unchanged
    assert CAMERAS['kinect_v1'] == Intrinsics(285.63, 285.63, 159.0, 120.0, 320, 240)
    for camera, intrinsics in CAMERAS.items():
        clip = frames.standing_frames(2.0, camera, 2)
        assert clip[0].depth.shape == (intrinsics.height, intrinsics.width), camera
        assert clip[0].intrinsics == intrinsics
        # The person is there: their spine projects onto their own body index.
        uv = np.rint(intrinsics.project(clip[0].skeletons[0].positions[Joint.SPINE_MID]))
        assert clip[0].body_index[int(uv[1]), int(uv[0])] != 255, camera
    with pytest.raises(ValueError, match='camera'):
        SceneConfig(camera='kinect_v3').validate()


def test_restamping_changes_only_the_stamp():
    frame = frames.paper_frames(1)[0]
    serialized = messages.serialize_frame(frame)
    topics = [topic for topic, _ in serialized.messages]
    assert topics[-1] == 'skeleton' and 'depth/image_raw' in topics
    stamp = 1_234_567_890_123_456_789
    for (_, raw), (_, moved) in zip(serialized.messages, serialized.stamped(stamp)):
        assert messages.stamp_of(raw) == frame.stamp_ns
        assert messages.stamp_of(moved) == stamp
        assert len(moved) == len(raw) and moved[12:] == raw[12:]


def test_resized_frames_see_the_same_scene():
    frame = frames.paper_frames(1)[0]
    big = frames.resize_frame(frame, 1024, 1024)
    assert big.depth.shape == (1024, 1024) and big.body_index.shape == (1024, 1024)
    joints = frame.skeletons[0].positions
    small_uv = np.rint(frame.intrinsics.project(joints)).astype(int)
    big_uv = np.rint(big.intrinsics.project(joints)).astype(int)
    inside = ((small_uv >= 0) & (small_uv < [512, 424])).all(axis=1)
    inside &= ((big_uv >= 0) & (big_uv < [1024, 1024])).all(axis=1)
    assert inside.sum() > 10
    # Every joint lands on the same body index in both sizes.
    small = frame.body_index[small_uv[inside, 1], small_uv[inside, 0]]
    large = big.body_index[big_uv[inside, 1], big_uv[inside, 0]]
    assert np.mean(small == large) > 0.9


def test_process_accounting_reads_this_process():
    assert stats.cpu_seconds(os.getpid()) > 0
    assert stats.rss_bytes(os.getpid()) > 10 * 2**20
    summary = stats.summarize([0.001, 0.002, 0.003])
    assert summary['median_ms'] == pytest.approx(2.0) and summary['n'] == 3
    assert math.isnan(stats.summarize([])['median_ms'])


def test_a_benchmark_keeps_to_a_domain_of_its_own_unless_given_one(monkeypatch):
    monkeypatch.delenv('ROS_DOMAIN_ID', raising=False)
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    stay_private()
    assert 1 <= int(os.environ['ROS_DOMAIN_ID']) <= 100
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    monkeypatch.setenv('ROS_DOMAIN_ID', '0')
    stay_private()
    assert os.environ['ROS_DOMAIN_ID'] == '0', "the caller's domain is kept"
