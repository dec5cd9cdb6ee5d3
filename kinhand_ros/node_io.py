"""The corrector node's wiring: its parameters, its topics and their QoS, transport advice.

The node's settings are declared as ROS parameters from the frozen dataclasses (with
their descriptors and ranges) and read back validated.

Every subscription and publisher is created with rclpy's ``QoSOverridingOptions``
(history, depth and reliability), so a params file can change them without code::

    corrector:
      ros__parameters:
        qos_overrides./depth/image_raw.subscription.reliability: reliable

rclpy declares those parameters (read-only) as each endpoint is created, named after the
fully qualified topic (namespace and remapping applied). ``unused_qos_overrides`` finds
the keys that name no endpoint of the node, so a misspelled topic is reported instead of
being silently ignored.
"""

import dataclasses
import os
import pathlib
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from geometry_msgs.msg import PointStamped
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import (HistoryPolicy, QoSPolicyKind, QoSProfile, ReliabilityPolicy,
                       qos_policy_name_from_kind, qos_profile_sensor_data)
from rclpy.qos_overriding_options import InvalidQosOverridesError, QoSOverridingOptions
from rclpy.subscription import Subscription
from sensor_msgs.msg import CameraInfo, Image
from visualization_msgs.msg import MarkerArray

from kinhand_msgs.msg import CorrectionStatus, Skeleton
from kinhand_ros import conversions
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.types import BodySkeleton, FrameResult
from kinhand_ros.node_config import NodeConfig, all_settings

POINT_TOPICS = ('hand_left', 'hand_right', 'wrist_left', 'wrist_right')
STATUS_TOPIC = 'skeleton_corrected/status'
# Input name (as the handlers and diagnostics call it) -> topic and type.
INPUTS = {'depth': ('depth/image_raw', Image), 'camera_info': ('depth/camera_info', CameraInfo),
          'skeleton': ('skeleton', Skeleton), 'body_index': ('body_index/image_raw', Image)}


def _valid_qos(qos: QoSProfile) -> SetParametersResult:
    """Refuse an overridden QoS that rmw would refuse with a cryptic error (depth < 1)."""
    if qos.history == HistoryPolicy.KEEP_LAST and qos.depth < 1:
        return SetParametersResult(successful=False,
                                   reason=f'depth {qos.depth} with keep_last must be >= 1')
    return SetParametersResult(successful=True)


QOS_OVERRIDES = QoSOverridingOptions.with_default_policies(callback=_valid_qos)
_SETTING_NAMES = frozenset(item.name for _, item in all_settings())
QOS_OVERRIDE_PREFIX = 'qos_overrides.'
PROFILE_NAME = 'fastdds_kinect.xml'


def _read(node: Node, config_type: type) -> Any:
    values = {item.name: node.get_parameter(item.name).value
              for item in dataclasses.fields(config_type)}
    config = config_type(**values)
    reason = config.validate()
    if reason:
        raise ValueError(f'invalid parameter: {reason}')
    return config


def declare_settings(node: Node) -> tuple[CorrectorConfig, NodeConfig]:
    """Declare every setting as a parameter; return both configs read back from them.

    Raises:
        ValueError: a parameter override is invalid (the message says which and why).
    """
    # A node made with automatically_declare_parameters_from_overrides has declared every
    # given value already, without descriptor: declared again here (same value, from the
    # overrides), the settings get their ranges and the QoS keys, when their endpoints are
    # created, their read-only flag.
    for name in list(getattr(node, '_parameter_overrides', {})):
        if node.has_parameter(name) and (name.startswith(QOS_OVERRIDE_PREFIX)
                                         or name in _SETTING_NAMES):
            node.undeclare_parameter(name)
    for _, item in all_settings():
        node.declare_parameter(item.name, item.default, conversions.parameter_descriptor(
            item, bool(item.metadata.get('read_only'))))
    return _read(node, CorrectorConfig), _read(node, NodeConfig)


def candidate_settings(core: CorrectorConfig, settings: NodeConfig,
                       parameters: Sequence[Parameter]) -> tuple[CorrectorConfig, NodeConfig]:
    """Return both configs with ``parameters`` applied (names of neither are ignored)."""
    core_names = {item.name for item in dataclasses.fields(CorrectorConfig)}
    node_names = {item.name for item in dataclasses.fields(NodeConfig)}
    return (core.replace(**{p.name: p.value for p in parameters if p.name in core_names}),
            settings.replace(**{p.name: p.value for p in parameters if p.name in node_names}))


def sensor_qos(depth: int) -> QoSProfile:
    """The contract's input QoS (sensor data: best effort, volatile, keep last) of ``depth``."""
    return QoSProfile(depth=depth, reliability=qos_profile_sensor_data.reliability,
                      durability=qos_profile_sensor_data.durability,
                      history=qos_profile_sensor_data.history)


def output_qos(depth: int) -> QoSProfile:
    """The outputs' QoS: reliable, volatile, keep last ``depth``."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def _overridable(create: Callable[..., Any], topic: str, *args: Any, **kwargs: Any) -> Any:
    """``create(*args, qos_overriding_options=...)``; a bad override value is a ValueError."""
    try:
        return create(*args, qos_overriding_options=QOS_OVERRIDES, **kwargs)
    except (RuntimeError, InvalidQosOverridesError) as error:
        if isinstance(error, RuntimeError) and 'QoS override' not in str(error):
            raise  # rclpy's words for a bad value; this is another failure
            raise
        raise ValueError(f'QoS override for {topic}: {error} (reliability: reliable or '
                         'best_effort; history: keep_last or keep_all; depth: an integer '
                         '> 0)') from error


def incompatible_publisher_warning(topic: str, policy: str) -> str:
    """The warning for a publisher whose QoS the input on ``topic`` cannot take."""
    text = (f'a publisher on {topic} offers a QoS this subscription cannot take ({policy}); '
            'nothing it sends arrives. ')
    if policy == QoSPolicyKind.RELIABILITY.name:
        return text + ('It publishes best effort: remove the reliable override '
                       f'{qos_override_key(topic, "subscription", "reliability")}.')
    return text + f'Check the {QOS_OVERRIDE_PREFIX}{topic}.subscription.* keys.'


def create_inputs(node: Node, handlers: dict[str, Callable[[bytes], None]],
                  settings: NodeConfig) -> dict[str, Subscription]:
    """Subscribe ``handlers[name]`` to each input, serialized (conversions decodes them).

    Returns:
        The subscription of each input name.
    """
    subscriptions = {}
    for name, (topic, kind) in INPUTS.items():
        depth = (settings.skeleton_queue_depth if name == 'skeleton'
                 else settings.input_queue_depth)
        subscription = _overridable(
            node.create_subscription, topic, kind, topic, handlers[name], sensor_qos(depth),
            raw=True, event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
        _watch_incompatible_publishers(node, subscription)
        subscriptions[name] = subscription
    return subscriptions


def _watch_incompatible_publishers(node: Node, subscription: Subscription) -> None:
    """Warn (``incompatible_publisher_warning``) when a publisher's QoS cannot feed it.

    Only a reliable subscription (a reliability override) can refuse a publisher: best
    effort, volatile, with no deadline or liveliness lease, takes any offer. Every event
    handler is one more waitable that rclpy's executor rebuilds into each wait set, in
    Python, between a frame's inputs and its outputs, so the others get none.
    """
    if subscription.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
        return
    topic = subscription.topic_name
    events = SubscriptionEventCallbacks(incompatible_qos=lambda info: (
        node.get_logger().warning(incompatible_publisher_warning(
            topic, qos_policy_name_from_kind(info.last_policy_kind)))),
        use_default_callbacks=False)
    # As rclpy's create_subscription does with the handlers it is given.
    subscription.event_handlers = events.create_event_handlers(
        subscription.callback_group, subscription.handle, topic)
    for handler in subscription.event_handlers:
        node.add_waitable(handler)


@dataclass(frozen=True)
class Outputs:
    """The node's publishers."""

    points: dict[str, Publisher]
    skeleton: Publisher
    status: Publisher
    markers: Publisher
    diagnostics: Publisher


def create_outputs(node: Node, settings: NodeConfig) -> Outputs:
    """Create every publisher, reliable with ``output_queue_depth`` unless overridden."""
    def publisher(kind: type, topic: str) -> Publisher:
        # No event handlers: rclpy's default ones only log an incompatible subscriber, whose
        # own handlers log it as well; each is a waitable in every wait of the executor
        # (16 of them cost about 0.2 ms a wait, between a frame's inputs and its outputs).
        return _overridable(node.create_publisher, topic, kind, topic,
                            output_qos(settings.output_queue_depth),
                            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
    return Outputs({topic: publisher(PointStamped, topic) for topic in POINT_TOPICS},
                   publisher(Skeleton, 'skeleton_corrected'),
                   publisher(CorrectionStatus, STATUS_TOPIC),
                   publisher(MarkerArray, 'markers'),
                   publisher(DiagnosticArray, '/diagnostics'))


def point_payloads(prefix: bytes, result: FrameResult, raws: dict[int, BodySkeleton],
                   policy: str) -> Optional[list[tuple[str, bytes]]]:
    """The primary body's publishable points, serialized, as (topic, CDR bytes) in
    publishing order; None when the frame has no body.

    Args:
        prefix: ``conversions.cdr_header`` of the frame's output header.
        result: the core's result.
        raws: the frame's input skeleton per body_id.
        policy: the ``primary_body`` parameter.
    """
    primary = conversions.select_primary_body([raws[body.body_id] for body in result.bodies],
                                              policy)
    if primary is None:
        return None
    return conversions.point_payloads_of(prefix, result.bodies[primary])


def publish_extras(outputs: Outputs, settings: NodeConfig, count: Callable[[str], None],
                   stamp: tuple[int, str], prefix: bytes, result: FrameResult,
                   raws: dict[int, BodySkeleton], style: conversions.MarkerStyle) -> None:
    """Publish a frame's corrected skeletons, statuses and markers, after its points.

    Each is built only while someone subscribes: they cost more than the core's last step.
    ``count(topic)`` is called for every message published; ``stamp`` is the frame's stamp
    (ns) and output frame_id, ``prefix`` their ``cdr_header_of``.
    """
    skeletons = settings.publish_skeleton and outputs.skeleton.get_subscription_count() > 0
    statuses = settings.publish_status and outputs.status.get_subscription_count() > 0
    for body in result.bodies:
        if skeletons:
            outputs.skeleton.publish(conversions.skeleton_payload(prefix, body,
                                                                  raws[body.body_id]))
            count('skeleton_corrected')
        if statuses:
            outputs.status.publish(conversions.status_payload(prefix, body))
            count(STATUS_TOPIC)
    if settings.publish_markers and outputs.markers.get_subscription_count() > 0:
        header = conversions.make_header(*stamp)
        outputs.markers.publish(conversions.marker_array(header, result, raws, style))
        count('markers')


def unused_qos_overrides(node: Node) -> list[str]:
    """Return the ``qos_overrides.*`` values given to the node that name none of its topics.

    Call after every endpoint exists. rclpy keeps the given values in the node's
    ``_parameter_overrides`` (there is no public accessor); those it declared are in use.
    """
    given = getattr(node, '_parameter_overrides', {})
    return sorted(name for name in given if name.startswith(QOS_OVERRIDE_PREFIX)
                  and not node.has_parameter(name))


def warn_unused_qos_overrides(node: Node, example_topic: str) -> None:
    """Log a warning for each ``qos_overrides.*`` value that names no topic of ``node``."""
    for name in unused_qos_overrides(node):
        node.get_logger().warning(
            f'{name} names no topic of this node and is ignored: the key takes the fully '
            'qualified topic (namespace and remapping applied), e.g. '
            + qos_override_key(example_topic, 'subscription', 'reliability'))


def qos_override_key(topic: str, endpoint: str, policy: str) -> str:
    """The parameter that overrides ``policy`` of the node's ``endpoint`` on ``topic``."""
    return f'{QOS_OVERRIDE_PREFIX}{topic}.{endpoint}.{policy}'


def fastdds_profile_path() -> pathlib.Path:
    """The installed ``params/fastdds_kinect.xml`` (ament index), else the source tree's."""
    try:
        installed = pathlib.Path(get_package_share_directory('kinhand_ros')) / 'params'
        if (installed / PROFILE_NAME).is_file():
            return installed / PROFILE_NAME
    except (PackageNotFoundError, ValueError):
        pass
    return pathlib.Path(__file__).resolve().parent.parent / 'params' / PROFILE_NAME


def no_publisher_hint(depth_topic: str) -> str:
    """Appended to the no_depth warning while the depth topic has no publisher."""
    return (f': {depth_topic} has no publisher; remap depth/image_raw to the camera\'s depth '
            'topic (-r depth/image_raw:=<topic>)')


def drop_hint(node: Node, reason: str, depth_topic: str) -> str:
    """What to append to the warning of a synchronizer drop for ``reason`` ('' for none)."""
    if reason == 'no_depth' and node.count_publishers(depth_topic) == 0:
        return no_publisher_hint(depth_topic)
    if reason == 'body_index_missing':
        return body_index_loss_hint()
    return ''


def body_index_loss_hint() -> str:
    """Appended to the body_index_missing warning: each such frame waited sync_max_wait_s."""
    return ('; each waited sync_max_wait_s for it. When this keeps happening, the images are '
            'likely lost in transport, like depth images: export FASTRTPS_DEFAULT_PROFILES_FILE='
            f'{fastdds_profile_path()} in every process, or set body_index_mode: off')


def depth_loss_advice(cause: str, frames: int, lost: int, depth_topic: str,
                      depth_publishers: int, node_name: str, sync_tolerance_s: float) -> str:
    """The warning that names the fix for skeleton frames arriving without their depth.

    Args:
        cause: ``'transport'`` (images lost on the way) or ``'stamps'`` (images arrive but
            pair with no skeleton), from ``DepthLossMonitor.check``.
        frames: skeleton frames in the loss window.
        lost: how many of them never got their depth image.
        depth_topic: the depth subscription's fully qualified topic.
        depth_publishers: publishers on ``depth_topic``.
        node_name: the node's fully qualified name (the params file's key).
        sync_tolerance_s: the synchronizer's current tolerance.
    """
    summary = (f'{lost} of the last {frames} skeleton frames ({lost / max(frames, 1):.0%}) got '
               f'no depth image, although {depth_topic} has {depth_publishers} publisher(s)')
    if cause == 'stamps':
        return (f'{summary}: depth images do arrive, but their stamps match no skeleton. The '
                "tracker must stamp each skeleton with its depth frame's stamp, or set "
                f'sync_tolerance_s (now {sync_tolerance_s:g} s) to the largest difference.')
    profile = fastdds_profile_path()
    loaded = os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE', '')
    here = (f' (this node loads {loaded}; the driver must too)'
            if pathlib.Path(loaded).name == PROFILE_NAME else '')
    key = qos_override_key(depth_topic, 'subscription', 'reliability')
    return (f'{summary}: the images are lost in transport. Fast DDS\'s shared-memory segment is '
            '512 KB by default, too small for depth images. Fix, one of: (a) load the '
            f'profile with a 16 MB segment in EVERY process, the camera driver included: '
            f'export FASTRTPS_DEFAULT_PROFILES_FILE={profile}{here}; (b) when the driver '
            f'publishes reliably, a reliable subscription: "{key}: reliable" under '
            f'"{node_name}: ros__parameters:" in the params file; '
            '(c) another RMW in every process: export RMW_IMPLEMENTATION=rmw_cyclonedds_cpp.')
