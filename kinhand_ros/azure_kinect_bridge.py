"""Node ``azure_kinect_bridge``: Azure Kinect body tracking markers in, Skeletons out.

Subscribes ``body_tracking_data`` (``visualization_msgs/MarkerArray`` from the Azure Kinect
ROS driver, sensor-data QoS) and publishes one ``kinhand_msgs/Skeleton`` per body on
``skeleton`` (reliable, depth 10), stamped with the markers' stamp. The mapping itself is
``kinhand_ros.azure_kinect``; this module only wires it to ROS.

Run: ``python -m kinhand_ros.azure_kinect_bridge --ros-args -r body_tracking_data:=...``
"""

import dataclasses
import sys
from typing import Any, Optional, Sequence

import rclpy
from kinhand_msgs.msg import Skeleton
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from visualization_msgs.msg import MarkerArray

from kinhand_ros.azure_kinect import (AzureBody, AzureKinectConfig, ConversionStats,
                                      bodies_from_markers)
from kinhand_ros.conversions import (body_to_skeleton_message, make_header,
                                     marker_frame_from_msg, parameter_descriptor)

INPUT_TOPIC = 'body_tracking_data'
OUTPUT_TOPIC = 'skeleton'
OUTPUT_QUEUE_DEPTH = 10
SUMMARY_PERIOD_S = 10.0
WARN_THROTTLE_S = 5.0
# The counters of ConversionStats that mean input was dropped (worth a warning).
_DROPS = ('bad_id', 'unknown_joint', 'duplicate', 'non_finite', 'empty_body')


def skeleton_msg(body: AzureBody) -> Skeleton:
    """Return the ``kinhand_msgs/Skeleton`` of one converted body, with the markers' stamp."""
    return body_to_skeleton_message(body.skeleton, make_header(body.stamp_ns, body.frame_id))


# The depth of the sensor-data input queue: topic-like, fixed when the node starts.
QUEUE_DEPTH_DESCRIPTOR = ParameterDescriptor(
    name='input_queue_depth', read_only=True,
    description='History depth of the best-effort body_tracking_data subscription.',
    integer_range=[IntegerRange(from_value=1, to_value=100, step=0)])
DEFAULT_INPUT_QUEUE_DEPTH = 5


class AzureKinectBridge(Node):
    """Converts the Azure Kinect driver's body markers into kinhand_msgs/Skeleton."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare the parameters and connect the topics.

        Raises:
            ValueError: a parameter override is invalid (the message says which and why).
        """
        super().__init__('azure_kinect_bridge', **kwargs)
        defaults = AzureKinectConfig()
        values = {}
        for item in dataclasses.fields(AzureKinectConfig):
            values[item.name] = self.declare_parameter(
                item.name, getattr(defaults, item.name), parameter_descriptor(item)).value
        queue_depth = self.declare_parameter('input_queue_depth', DEFAULT_INPUT_QUEUE_DEPTH,
                                             QUEUE_DEPTH_DESCRIPTOR).value
        config = defaults.replace(**values)
        reason = config.validate()
        if reason:
            raise ValueError(f'invalid parameter: {reason}')
        self._config = config
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._stats = ConversionStats()
        self._reported = ConversionStats()
        self._publisher = self.create_publisher(
            Skeleton, OUTPUT_TOPIC,
            QoSProfile(depth=OUTPUT_QUEUE_DEPTH, reliability=ReliabilityPolicy.RELIABLE))
        input_qos = QoSProfile(depth=max(1, min(int(queue_depth), 100)),
                               reliability=qos_profile_sensor_data.reliability,
                               durability=qos_profile_sensor_data.durability,
                               history=qos_profile_sensor_data.history)
        self._subscription = self.create_subscription(
            MarkerArray, INPUT_TOPIC, self._on_markers, input_qos)
        self._timer = self.create_timer(SUMMARY_PERIOD_S, self.report)
        self.get_logger().info(
            f'converting {self.resolve_topic_name(INPUT_TOPIC)} -> '
            f'{self.resolve_topic_name(OUTPUT_TOPIC)} (confidence_source='
            f'{config.confidence_source}, output_frame_id={config.output_frame_id!r})')

    @property
    def stats(self) -> ConversionStats:
        """The counts since start."""
        return self._stats

    def _on_set_parameters(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        owned = {item.name for item in dataclasses.fields(AzureKinectConfig)}
        changes = {p.name: p.value for p in parameters if p.name in owned}
        if not changes:
            return SetParametersResult(successful=True)
        candidate = self._config.replace(**changes)
        reason = candidate.validate()
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        self._config = candidate
        return SetParametersResult(successful=True)

    def _on_markers(self, msg: MarkerArray) -> None:
        bodies, stats = bodies_from_markers(marker_frame_from_msg(msg), self._config)
        self._stats.add(stats)
        if stats.malformed() or stats.empty_body:
            drops = ', '.join(f'{name} {count}' for name, count in stats.as_dict().items()
                              if count and name in _DROPS)
            self.get_logger().warning(f'dropped malformed markers: {drops}',
                                      throttle_duration_sec=WARN_THROTTLE_S)
        for body in bodies:
            self._publisher.publish(skeleton_msg(body))

    def report(self, force: bool = False) -> None:
        """Log the counts since start (when they changed, or always with ``force``)."""
        stats = self._stats
        if stats == self._reported and not force:
            return
        self._reported = dataclasses.replace(stats)
        # After Ctrl-C the context is gone: log to the console only, not to /rosout.
        logger = (self.get_logger() if self.context.ok()
                  else rclpy.logging.get_logger(f'{self.get_name()}.exit'))
        logger.info(
            f'{stats.frames} frames, {stats.frames_with_body} with a body, '
            f'{stats.bodies} skeletons published, {stats.malformed()} malformed markers '
            f'dropped')


def main(args: Optional[list[str]] = None) -> int:
    """Run the node until Ctrl-C or shutdown; returns 0, or 2 for invalid parameters."""
    rclpy.init(args=args)
    node: Optional[AzureKinectBridge] = None
    code = 0
    try:
        node = AzureKinectBridge()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, InvalidParameterValueException, InvalidParameterTypeException) as error:
        rclpy.logging.get_logger('azure_kinect_bridge').fatal(f'cannot start: {error}')
        code = 2
    finally:
        if node is not None:
            node.report(force=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main(sys.argv))
