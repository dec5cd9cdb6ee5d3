"""A camera driver as a new user runs it: best effort, and no Fast DDS profile loaded.

``python test/lossy_camera.py <namespace> <frames> [reliable]`` publishes simulated Kinect
frames at 30 Hz (camera info, depth, body index, skeleton, back to back as a driver sends
them) into ``<namespace>``, once the corrector there subscribes; best effort unless
``reliable`` is given. Started by test_node_depth_loss and transport_loss with
``FASTRTPS_DEFAULT_PROFILES_FILE`` removed from its environment, so Fast DDS keeps its
512 KB shared-memory segment.
"""

import pathlib
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from node_harness import INPUT_TYPES, frames_of, sim_messages  # noqa: E402

RATE_HZ = 30.0
# The order a driver sends a frame in: the depth image first.
ORDER = ('depth/camera_info', 'depth/image_raw', 'body_index/image_raw', 'skeleton')


def main(namespace: str, n_frames: int, reliable: bool = False) -> int:
    rclpy.init()
    node = rclpy.create_node('lossy_camera', namespace=namespace)
    qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE if reliable
                     else ReliabilityPolicy.BEST_EFFORT)
    publishers = {topic: node.create_publisher(kind, topic, qos)
                  for topic, kind in INPUT_TYPES.items()}
    deadline = time.monotonic() + 40.0
    while any(p.get_subscription_count() == 0 for p in publishers.values()):
        if time.monotonic() > deadline:
            print('the corrector never subscribed', flush=True)
            return 1
        rclpy.spin_once(node, timeout_sec=0.1)
    end = time.monotonic() + 1.5  # the node's side of discovery completes
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    frames = frames_of(sim_messages(n_frames, seed=4))
    start = time.monotonic()
    for index, frame in enumerate(frames):
        while time.monotonic() < start + index / RATE_HZ:
            rclpy.spin_once(node, timeout_sec=0.002)
        for message in sorted(frame, key=lambda message: ORDER.index(message.topic)):
            publishers[message.topic].publish(message.raw)
    print(f'sent {len(frames)} frames', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1], int(sys.argv[2]), sys.argv[3:] == ['reliable']))
