"""QoS overrides from a params file, over real DDS: the node's endpoints take them.

The node runs in its own process with a params file holding ``qos_overrides.*`` keys for
one input and one output; a client node reads the QoS of the node's endpoints from the
DDS graph. The endpoints without an override in the same node are the control: they keep
the node's defaults (inputs best effort, outputs reliable).
"""

import pathlib

import pytest
import rclpy
import yaml
from rcl_interfaces.srv import DescribeParameters, GetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

from node_harness import OUTPUT_TYPES, Client, NodeProcess, replay, sim_messages

# ``{ns}`` is the node's namespace: the keys take the fully qualified topic.
OVERRIDES = {
    'qos_overrides.{ns}/depth/image_raw.subscription.reliability': 'reliable',
    'qos_overrides.{ns}/depth/image_raw.subscription.depth': 3,
    'qos_overrides.{ns}/markers.publisher.reliability': 'best_effort',
    'qos_overrides.{ns}/markers.publisher.depth': 2,
    # Not namespaced: names no topic of this node, so it is reported and ignored.
    'qos_overrides./depth/image_raw.subscription.reliability': 'reliable',
}


class OverriddenNode(NodeProcess):
    """The node started with ``overrides`` added to its params file (``{ns}`` filled in)."""

    def __init__(self, log_path: pathlib.Path, overrides: dict, *ros_args: str) -> None:
        self._overrides = overrides
        super().__init__(log_path, *ros_args)

    def _namespaced(self, params_file: pathlib.Path) -> pathlib.Path:
        target = super()._namespaced(params_file)
        document = yaml.safe_load(target.read_text())
        document[f'{self.namespace}/corrector']['ros__parameters'].update(
            {key.format(ns=self.namespace): value for key, value in self._overrides.items()})
        target.write_text(yaml.safe_dump(document))
        return target


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    folder = tmp_path_factory.mktemp('qos')
    rclpy.init()
    node = OverriddenNode(folder / 'node.log', OVERRIDES, '-p', 'sync_max_wait_s:=3.0')
    # Its reliable reader could not match the best-effort markers writer.
    client = Client('qos_client', node, outputs=tuple(t for t in OUTPUT_TYPES if t != 'markers'))
    try:
        assert client.wait_for_discovery(), f'no discovery:\n{node.output()}'
        yield client, node
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()


def endpoint_qos(client: Client, topic: str, kind: str):
    """The QoS profile of the corrector's ``kind`` ('subscription'/'publisher') on ``topic``."""
    query = (client.node.get_subscriptions_info_by_topic if kind == 'subscription'
             else client.node.get_publishers_info_by_topic)
    name = f'{client.process.namespace}/{topic.lstrip("/")}' if not topic.startswith('/') \
        else topic
    found = []

    def listed() -> bool:
        found[:] = [info for info in query(name) if info.node_name == 'corrector'
                    and info.node_namespace == client.process.namespace]
        return bool(found)
    assert client.spin_until(listed, 20.0), f'no {kind} of the corrector on {name}'
    return found[0].qos_profile


def test_overridden_endpoints_take_the_params_file_qos_and_the_others_keep_theirs(session):
    client, _ = session
    assert endpoint_qos(client, 'depth/image_raw', 'subscription').reliability == \
        ReliabilityPolicy.RELIABLE
    assert endpoint_qos(client, 'markers', 'publisher').reliability == \
        ReliabilityPolicy.BEST_EFFORT
    # The controls, in the same node: no override, the node's defaults.
    for topic in ('depth/camera_info', 'skeleton', 'body_index/image_raw'):
        assert endpoint_qos(client, topic, 'subscription').reliability == \
            ReliabilityPolicy.BEST_EFFORT, topic
    for topic in ('hand_left', 'skeleton_corrected', 'skeleton_corrected/status'):
        assert endpoint_qos(client, topic, 'publisher').reliability == \
            ReliabilityPolicy.RELIABLE, topic


def test_the_overrides_are_read_only_parameters_with_the_given_values(session):
    client, node = session
    ns = node.namespace
    names = [f'qos_overrides.{ns}/depth/image_raw.subscription.reliability',
             f'qos_overrides.{ns}/depth/image_raw.subscription.depth',
             f'qos_overrides.{ns}/markers.publisher.depth',
             f'qos_overrides.{ns}/depth/camera_info.subscription.reliability',
             f'qos_overrides.{ns}/depth/camera_info.subscription.depth',
             'qos_overrides./diagnostics.publisher.depth']
    response = client.call(GetParameters, 'corrector/get_parameters',
                           GetParameters.Request(names=names))
    assert response is not None
    values = [value.string_value or value.integer_value for value in response.values]
    # Overridden, then the defaults (input_queue_depth 5, output_queue_depth 10).
    assert values == ['reliable', 3, 2, 'best_effort', 5, 10]
    described = client.call(DescribeParameters, 'corrector/describe_parameters',
                            DescribeParameters.Request(names=names))
    assert described is not None
    assert all(descriptor.read_only for descriptor in described.descriptors)


def test_a_reliable_override_refuses_best_effort_publishers_and_frames_still_flow(session):
    client, _ = session
    best_effort = client.node.create_publisher(
        Image, 'depth/image_raw', QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
    try:
        client.spin_for(2.0)
        # A best-effort writer cannot feed a reliable reader: the override is what decides.
        assert best_effort.get_subscription_count() == 0
        assert client.publishers['depth/image_raw'].get_subscription_count() == 1
    finally:
        client.node.destroy_publisher(best_effort)
    assert (f'a publisher on {client.process.namespace}/depth/image_raw offers a QoS this '
            'subscription cannot take (RELIABILITY); nothing it sends arrives. It publishes '
            'best effort: remove the reliable override qos_overrides.'
            f'{client.process.namespace}/depth/image_raw.subscription.reliability.') \
        in client.process.output()
    messages = sim_messages(4, seed=8)
    replay(client, messages)
    stamps = {message.stamp_ns for message in messages}
    corrected = {msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                 for msg in client.received['skeleton_corrected']}
    assert stamps <= corrected


def test_a_key_naming_no_topic_of_the_node_is_reported(session):
    _, node = session
    output = node.output()
    assert ('qos_overrides./depth/image_raw.subscription.reliability names no topic of this '
            'node and is ignored') in output
    assert f'e.g. qos_overrides.{node.namespace}/depth/image_raw.subscription.reliability' \
        in output


def test_an_invalid_override_value_stops_the_start_with_the_allowed_values(tmp_path):
    node = OverriddenNode(tmp_path / 'node.log', {
        'qos_overrides.{ns}/skeleton.subscription.reliability': 'sometimes'})
    try:
        assert node.process.wait(timeout=60) == 2
    finally:
        node.kill()
    output = node.output()
    assert 'cannot start: QoS override for skeleton' in output
    assert 'reliability: reliable or best_effort' in output
    assert 'Traceback' not in output
