"""A pass-through node: the corrector's floor over DDS, for the node's own share of latency.

    python -m kinhand_ros.bench.passthrough [--ros-args ...]

A benchmark tool, not a shipped node. It subscribes to the corrector's inputs with the same
QoS (sensor data, the same queue depths), decodes them with the same ``conversions`` CDR
readers, pairs them with the same ``StampSynchronizer`` (the same settings, the same 20 ms
poll of its bounded waits and of whether the body index has a publisher), and, as soon as a
frame is complete, publishes the raw tracker's hands and wrists of the frame's first body on
``hand_*``/``wrist_*`` (PointStamped, serialized as the corrector's are) and every raw
skeleton on ``skeleton_corrected``. No core, no correction. The corrector's end-to-end
latency less this node's, measured in the same run over the same transport, is what the
corrector itself adds (the core, the conversion to a frame, its outputs).
"""

import gc
import sys
import time
from typing import Any, Optional

import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image

from kinhand_msgs.msg import Skeleton
from kinhand_ros import conversions
from kinhand_ros.core.joints import ARMS, Side
from kinhand_ros.node import SYNC_POLL_PERIOD_S
from kinhand_ros.node_io import POINT_TOPICS, output_qos, sensor_qos
from kinhand_ros.node_config import NodeConfig
from kinhand_ros.sync import StampSynchronizer, SyncedFrame

NODE_NAME = 'passthrough'
# topic -> the raw skeleton's joint published on it.
POINT_JOINTS = {f'{kind}_{side.name.lower()}': int(getattr(ARMS[side], kind))
                for kind in ('hand', 'wrist') for side in Side}


class PassThroughNode(Node):
    """Pairs the corrector's inputs as it does and publishes the raw hands and wrists."""

    def __init__(self, settings: NodeConfig = NodeConfig(), **kwargs: Any) -> None:
        """Connect every topic with the corrector's QoS and synchronizer settings.

        Args:
            settings: the corrector's settings whose QoS and synchronizer are mirrored.
            **kwargs: passed to ``rclpy.node.Node`` (a context, for instance).
        """
        super().__init__(NODE_NAME, **kwargs)
        self._settings = settings
        self._sync = StampSynchronizer(settings.sync_tolerance_ns, settings.sync_max_wait_ns,
                                       settings.sync_buffer_frames)
        self.frames_published = 0
        self._camera_info_key: Optional[bytes] = None
        inputs = sensor_qos(settings.input_queue_depth)
        # No event handlers, as the corrector's inputs and outputs (node_io): each is one more
        # waitable in every wait of the executor, and rclpy's defaults would give this node
        # 20 against the corrector's 2, a handicap the share would credit to the corrector.
        quiet_input = SubscriptionEventCallbacks(use_default_callbacks=False)
        quiet_output = PublisherEventCallbacks(use_default_callbacks=False)
        self.create_subscription(Image, 'depth/image_raw', self._on_depth, inputs, raw=True,
                                 event_callbacks=quiet_input)
        self.create_subscription(CameraInfo, 'depth/camera_info', self._on_camera_info,
                                 inputs, raw=True, event_callbacks=quiet_input)
        self.create_subscription(Skeleton, 'skeleton', self._on_skeleton,
                                 sensor_qos(settings.skeleton_queue_depth), raw=True,
                                 event_callbacks=quiet_input)
        self._body_index_sub = self.create_subscription(
            Image, 'body_index/image_raw', self._on_body_index, inputs, raw=True,
            event_callbacks=quiet_input)
        outputs = output_qos(settings.output_queue_depth)
        self._point_pubs = {topic: self.create_publisher(PointStamped, topic, outputs,
                                                         event_callbacks=quiet_output)
                            for topic in POINT_TOPICS}
        self._skeleton_pub = self.create_publisher(Skeleton, 'skeleton_corrected', outputs,
                                                   event_callbacks=quiet_output)
        self.create_timer(SYNC_POLL_PERIOD_S, self._on_poll)

    def _on_depth(self, raw: bytes) -> None:
        msg = conversions.image_from_cdr(raw)
        self._publish(self._sync.add_depth(conversions.stamp_to_ns(msg.header.stamp), raw,
                                           time.monotonic_ns()))

    def _on_body_index(self, raw: bytes) -> None:
        msg = conversions.image_from_cdr(raw)
        self._publish(self._sync.add_body_index(conversions.stamp_to_ns(msg.header.stamp), raw,
                                                time.monotonic_ns()))

    def _on_skeleton(self, raw: bytes) -> None:
        msg = conversions.skeleton_from_cdr(raw)
        self._publish(self._sync.add_skeleton(conversions.stamp_to_ns(msg.header.stamp),
                                              int(msg.body_id), (raw, msg),
                                              time.monotonic_ns()))

    def _on_camera_info(self, raw: bytes) -> None:
        # As the corrector: a CameraInfo that repeats the last one but for its stamp is not
        # read again (until 2026-12-22 this node decoded every one, about 45 us a frame
        # on the critical path that the corrector does not spend, which flattered its share).
        key = conversions.cdr_without_stamp(raw)
        if key is not None and key == self._camera_info_key:
            return
        conversions.camera_info_from_cdr(raw)
        self._camera_info_key = key

    def _on_poll(self) -> None:
        expect = (self._settings.body_index_mode == 'auto'
                  and self._body_index_sub.get_publisher_count() > 0)
        self._sync.expect_body_index = expect
        self._publish(self._sync.poll(time.monotonic_ns()))

    def _publish(self, frames: list[SyncedFrame]) -> None:
        for synced in frames:
            if synced.skeletons and self.context.ok():
                self._publish_frame(synced)

    def _publish_frame(self, synced: SyncedFrame) -> None:
        _, first = synced.skeletons[0]
        prefix = conversions.cdr_header_of(synced.stamp_ns, first.header.frame_id)
        for topic, joint in POINT_JOINTS.items():
            self._point_pubs[topic].publish(
                conversions.point_payload(prefix, first.positions[joint]))
        for raw, _ in synced.skeletons:
            self._skeleton_pub.publish(raw)
        self.frames_published += 1


def main(args: Optional[list[str]] = None) -> int:
    """Run the pass-through node until SIGINT/SIGTERM; return the exit code."""
    rclpy.init(args=args)
    node = PassThroughNode()
    gc.freeze()  # as the corrector does: its start-up objects out of the full collections
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
