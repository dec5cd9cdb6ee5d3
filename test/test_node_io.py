"""node_io: the QoS profiles, the settings read from parameters, the transport advice."""

import pathlib

import rclpy
from rclpy.event_handler import EventHandler
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from kinhand_ros import node_io
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.node_config import NodeConfig

REPO = pathlib.Path(__file__).resolve().parent.parent


def test_inputs_are_sensor_data_and_outputs_reliable():
    sensor = node_io.sensor_qos(5)
    assert (sensor.reliability, sensor.durability, sensor.history, sensor.depth) == (
        ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE, HistoryPolicy.KEEP_LAST, 5)
    output = node_io.output_qos(10)
    assert (output.reliability, output.depth) == (ReliabilityPolicy.RELIABLE, 10)


def test_overrides_offer_history_depth_and_reliability():
    assert {kind.name for kind in node_io.QOS_OVERRIDES.policy_kinds} == {
        'HISTORY', 'DEPTH', 'RELIABILITY'}
    assert node_io.qos_override_key('/depth/image_raw', 'subscription', 'reliability') == \
        'qos_overrides./depth/image_raw.subscription.reliability'


def test_candidate_settings_apply_only_the_names_each_config_owns():
    core, node = node_io.candidate_settings(CorrectorConfig(), NodeConfig(), [
        Parameter('median_kernel', value=7), Parameter('primary_body', value='first'),
        Parameter('qos_overrides./skeleton.subscription.depth', value=3)])
    assert core == CorrectorConfig().replace(median_kernel=7)
    assert node == NodeConfig().replace(primary_body='first')


def test_the_profile_is_found_installed_else_in_the_source_tree(monkeypatch, tmp_path):
    installed = node_io.fastdds_profile_path()
    assert installed.is_file() and installed.name == 'fastdds_kinect.xml'
    assert 'share/kinhand_ros/params' in str(installed)  # make setup installed it
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))  # a prefix without the package
    assert node_io.fastdds_profile_path() == REPO / 'params' / 'fastdds_kinect.xml'


def test_transport_advice_names_the_three_fixes(monkeypatch):
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE', raising=False)
    text = node_io.depth_loss_advice('transport', 90, 30, '/cam/depth/image_raw', 1,
                                     '/cam/corrector', 0.0)
    assert text.startswith('30 of the last 90 skeleton frames (33%) got no depth image, '
                           'although /cam/depth/image_raw has 1 publisher(s)')
    assert f'export FASTRTPS_DEFAULT_PROFILES_FILE={node_io.fastdds_profile_path()};' in text
    assert ('"qos_overrides./cam/depth/image_raw.subscription.reliability: reliable" under '
            '"/cam/corrector: ros__parameters:"') in text
    assert 'export RMW_IMPLEMENTATION=rmw_cyclonedds_cpp' in text
    monkeypatch.setenv('FASTRTPS_DEFAULT_PROFILES_FILE', '/opt/x/fastdds_kinect.xml')
    assert '(this node loads /opt/x/fastdds_kinect.xml; the driver must too)' in \
        node_io.depth_loss_advice('transport', 90, 30, '/d', 1, '/corrector', 0.0)


def test_stamp_advice_names_the_tracker_and_the_tolerance_not_the_transport():
    text = node_io.depth_loss_advice('stamps', 60, 60, '/depth/image_raw', 1, '/corrector',
                                     0.005)
    assert 'their stamps match no skeleton' in text and 'sync_tolerance_s (now 0.005 s)' in text
    assert 'FASTRTPS' not in text


def test_the_drop_hints_name_the_remapping_and_the_profile():
    assert 'remap depth/image_raw' in node_io.no_publisher_hint('/depth/image_raw')
    hint = node_io.body_index_loss_hint()
    assert f'FASTRTPS_DEFAULT_PROFILES_FILE={node_io.fastdds_profile_path()}' in hint
    assert 'body_index_mode: off' in hint


def test_settings_and_qos_overrides_work_with_automatic_declaration_too():
    """A node made with automatically_declare_parameters_from_overrides (as some containers
    do) still gets the settings' ranges, and the QoS keys still apply, read-only."""
    import rclpy
    from rclpy.qos import ReliabilityPolicy

    from kinhand_ros.node import CorrectorNode
    key = 'qos_overrides./depth/image_raw.subscription.reliability'
    rclpy.init()
    node = None
    try:
        for automatic in (False, True):
            node = CorrectorNode(
                automatically_declare_parameters_from_overrides=automatic,
                allow_undeclared_parameters=automatic,
                parameter_overrides=[Parameter('median_kernel', value=7),
                                     Parameter(key, value='reliable')])
            assert node.get_parameter('median_kernel').value == 7
            assert node.describe_parameter('median_kernel').integer_range[0].to_value == 15
            assert node.describe_parameter(key).read_only, automatic
            assert node.get_parameter(key).value == 'reliable'
            reliabilities = {sub.topic_name: sub.qos_profile.reliability
                             for sub in node.subscriptions}
            assert reliabilities['/depth/image_raw'] == ReliabilityPolicy.RELIABLE
            assert reliabilities['/depth/camera_info'] == ReliabilityPolicy.BEST_EFFORT
            node.destroy_node()
            node = None
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def test_a_bad_qos_override_value_is_a_value_error_naming_the_topic_and_the_rule():
    import pytest
    import rclpy

    from kinhand_ros.node import CorrectorNode
    rclpy.init()
    try:
        for policy, value, words in (('depth', -1, 'depth -1 with keep_last must be >= 1'),
                                     ('depth', 0, 'depth 0 with keep_last must be >= 1'),
                                     ('history', 'keep_some', '`keep_some`')):
            key = f'qos_overrides./skeleton.subscription.{policy}'
            with pytest.raises(ValueError) as raised:
                CorrectorNode(parameter_overrides=[Parameter(key, value=value)])
            assert str(raised.value).startswith('QoS override for skeleton:'), raised.value
            assert words in str(raised.value) and 'depth: an integer > 0' in str(raised.value)
    finally:
        rclpy.try_shutdown()


def test_only_a_reliable_input_waits_for_incompatible_publishers():
    context = rclpy.Context()
    rclpy.init(context=context)
    overrides = [Parameter('qos_overrides./skeleton.subscription.reliability',
                           value='reliable')]
    node = Node('io_events', context=context, parameter_overrides=overrides,
                start_parameter_services=False)
    try:
        inputs = node_io.create_inputs(node, {name: lambda raw: None
                                              for name in node_io.INPUTS}, NodeConfig())
        handlers = {name: sub.event_handlers for name, sub in inputs.items()}
        assert {name: len(found) for name, found in handlers.items()} == {
            'depth': 0, 'camera_info': 0, 'skeleton': 1, 'body_index': 0}
        (skeleton_handler,) = handlers['skeleton']
        assert isinstance(skeleton_handler, EventHandler)
        assert skeleton_handler in list(node.waitables)
        # A best-effort input takes any publisher's offer: it gets no waitable for it.
        assert inputs['depth'].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert node.destroy_subscription(inputs['skeleton'])
        assert skeleton_handler not in list(node.waitables)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
