"""A deliberately wrong corrector for the evaluation's own test.

It republishes every skeleton as ``skeleton_corrected`` with both hands moved 0.1 m along x,
stamps and frame kept, so it delivers an output for every frame but none of them is right.
"""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from kinhand_msgs.msg import Skeleton

HAND_OFFSET_M = 0.1


def main() -> int:
    rclpy.init(args=sys.argv)
    node = rclpy.create_node('corrector')
    publisher = node.create_publisher(
        Skeleton, 'skeleton_corrected', QoSProfile(depth=10,
                                                   reliability=ReliabilityPolicy.RELIABLE))

    def on_skeleton(message: Skeleton) -> None:
        for joint in (Skeleton.HAND_LEFT, Skeleton.HAND_RIGHT):
            message.joints[joint].position.x += HAND_OFFSET_M
        publisher.publish(message)

    node.create_subscription(Skeleton, 'skeleton', on_skeleton, qos_profile_sensor_data)
    for name in ('depth/image_raw', 'depth/camera_info'):
        # Subscribed so the replay sees a node that takes every input the real one takes.
        from sensor_msgs.msg import CameraInfo, Image
        node.create_subscription(Image if 'image' in name else CameraInfo, name,
                                 lambda _: None, qos_profile_sensor_data)
    from geometry_msgs.msg import PointStamped
    keep = [node.create_publisher(PointStamped, topic, 10)
            for topic in ('hand_left', 'hand_right', 'wrist_left', 'wrist_right')]
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    del keep
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
