"""Replay an Azure Kinect body-tracking ROS 1 bag over DDS, as the driver would publish it.

Publishes the recording's ``visualization_msgs/MarkerArray`` messages on
``body_tracking_data`` (remappable) at the recorded pace times ``--rate``. The recording in
``test/data/azure_kinect_body_tracking`` has no depth image, so ``--synthetic-depth`` adds
what the driver would send beside the markers, rendered from the skeletons: a
``depth/image_raw`` (512x512, or 320x288 with ``--depth-mode NFOV_2X2BINNED``; ``32FC1``
metres or ``16UC1`` millimetres), its ``depth/camera_info``, and with ``--body-index`` a
``body_index_map/image_raw`` (mono8, ``body_id % 255``, 255 = background), all with the
markers' stamp and frame id. The rendered depth is a stand-in (capsules along the bones in
front of a wall), good for trying the pipeline, not for measuring accuracy.

Usage: ``python -m kinhand_ros.tools.replay_azure BAG [--rate 1.0] [--synthetic-depth]``
"""

import argparse
import functools
import pathlib
import sys
import time
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np

from kinhand_ros.azure_kinect import BODY_INDEX_BACKGROUND, AzureBody, bodies_from_markers
from kinhand_ros.conversions import marker_frame_from_msg
from kinhand_ros.core.joints import Joint
from kinhand_ros.core.types import Intrinsics

MARKER_ARRAY_TYPE = 'visualization_msgs/msg/MarkerArray'

# Stand-ins for the driver's 2x2-binned depth modes (WFOV 512x512, about 120 degrees; NFOV
# 320x288, about 75 degrees). The recording has no calibration, so these are typical
# values, not the device's. A 320x288 32FC1 image (369 KB) fits Fast DDS's default 512 KB
# shared-memory segment; a 512x512 one (1 MB) does not.
DEPTH_MODES = {
    'WFOV_2X2BINNED': Intrinsics(252.0, 252.0, 255.5, 255.5, 512, 512),
    'NFOV_2X2BINNED': Intrinsics(210.0, 210.0, 159.5, 143.5, 320, 288),
}
SYNTHETIC_INTRINSICS = DEPTH_MODES['WFOV_2X2BINNED']
WALL_DEPTH_M = 2.5
# Pause between seeing a subscriber and the first message, so that message is not lost.
SETTLE_S = 0.5
NEAR_CLIP_M = 0.05

# (from, to, radius m) of the solid parts drawn for each body.
BONES = (
    (Joint.SPINE_BASE, Joint.SPINE_MID, 0.13),
    (Joint.SPINE_MID, Joint.SPINE_SHOULDER, 0.13),
    (Joint.SPINE_SHOULDER, Joint.NECK, 0.05),
    (Joint.NECK, Joint.HEAD, 0.08),
    (Joint.SHOULDER_LEFT, Joint.SHOULDER_RIGHT, 0.06),
    (Joint.SHOULDER_LEFT, Joint.ELBOW_LEFT, 0.045),
    (Joint.ELBOW_LEFT, Joint.WRIST_LEFT, 0.035),
    (Joint.WRIST_LEFT, Joint.HAND_TIP_LEFT, 0.03),
    (Joint.SHOULDER_RIGHT, Joint.ELBOW_RIGHT, 0.045),
    (Joint.ELBOW_RIGHT, Joint.WRIST_RIGHT, 0.035),
    (Joint.WRIST_RIGHT, Joint.HAND_TIP_RIGHT, 0.03),
    (Joint.HIP_LEFT, Joint.HIP_RIGHT, 0.09),
    (Joint.HIP_LEFT, Joint.KNEE_LEFT, 0.07),
    (Joint.KNEE_LEFT, Joint.ANKLE_LEFT, 0.05),
    (Joint.HIP_RIGHT, Joint.KNEE_RIGHT, 0.07),
    (Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT, 0.05),
)


@dataclass(frozen=True)
class RecordedArray:
    """One MarkerArray of the recording.

    Attributes:
        bag_time_ns: when it was recorded (receive time).
        msg: the decoded message (a rosbags object; fields as in visualization_msgs).
    """

    bag_time_ns: int
    msg: Any


def marker_topics(path: pathlib.Path) -> list[str]:
    """Return the recording's MarkerArray topics."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS1_NOETIC)) as reader:
        return sorted({c.topic for c in reader.connections if c.msgtype == MARKER_ARRAY_TYPE})


def read_marker_arrays(path: pathlib.Path, topic: Optional[str] = None
                       ) -> list[RecordedArray]:
    """Read every MarkerArray of a ROS 1 bag, in recorded order.

    Args:
        path: the bag.
        topic: the topic to read; None reads every MarkerArray topic.

    Returns:
        The messages with their bag times.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS1_NOETIC)) as reader:
        connections = [c for c in reader.connections if c.msgtype == MARKER_ARRAY_TYPE
                       and (topic is None or c.topic == topic)]
        return [RecordedArray(bag_time, reader.deserialize(raw, connection.msgtype))
                for connection, bag_time, raw in reader.messages(connections=connections)]


def render_depth(bodies: Sequence[AzureBody], intrinsics: Intrinsics = SYNTHETIC_INTRINSICS
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Render a stand-in depth image and body index map of converted bodies.

    Each bone is a capsule whose depth is its axis' depth minus its bulge; a z-buffer keeps
    the nearest; a wall at 2.5 m fills the rest.

    Args:
        bodies: the bodies of one frame.
        intrinsics: the synthetic camera.

    Returns:
        (H, W) float32 depth in metres and (H, W) uint8 body index map (body_id % 255).
    """
    height, width = intrinsics.height, intrinsics.width
    depth = np.full((height, width), WALL_DEPTH_M, np.float32)
    body_index = np.full((height, width), BODY_INDEX_BACKGROUND, np.uint8)
    for body in bodies:
        positions = body.skeleton.positions
        for start, end, radius in BONES:
            _draw_capsule(depth, body_index, intrinsics, positions[start], positions[end],
                          radius, body.skeleton.body_id % BODY_INDEX_BACKGROUND)
    return depth, body_index


def _draw_capsule(depth: np.ndarray, body_index: np.ndarray, intrinsics: Intrinsics,
                  start: np.ndarray, end: np.ndarray, radius: float, index_value: int) -> None:
    if start[2] < NEAR_CLIP_M or end[2] < NEAR_CLIP_M:
        return
    pixels = intrinsics.project(np.stack([start, end]))
    reach = intrinsics.fx * radius / min(start[2], end[2])
    low = np.floor(pixels.min(axis=0) - reach).astype(int)
    high = np.ceil(pixels.max(axis=0) + reach).astype(int) + 1
    u0, v0 = max(low[0], 0), max(low[1], 0)
    u1, v1 = min(high[0], intrinsics.width), min(high[1], intrinsics.height)
    if u0 >= u1 or v0 >= v1:
        return
    v, u = np.mgrid[v0:v1, u0:u1].astype(np.float64)
    axis = pixels[1] - pixels[0]
    length_sq = max(float(axis @ axis), 1e-9)
    along = np.clip(((u - pixels[0, 0]) * axis[0] + (v - pixels[0, 1]) * axis[1]) / length_sq,
                    0.0, 1.0)
    offset = np.hypot(u - (pixels[0, 0] + along * axis[0]), v - (pixels[0, 1] + along * axis[1]))
    axis_depth = start[2] + along * (end[2] - start[2])
    radius_px = intrinsics.fx * radius / axis_depth
    inside = offset < radius_px
    surface = axis_depth - radius * np.sqrt(np.clip(1.0 - (offset / radius_px) ** 2, 0.0, 1.0))
    window = depth[v0:v1, u0:u1]
    nearer = inside & (surface < window)
    window[nearer] = surface[nearer]
    body_index[v0:v1, u0:u1][nearer] = index_value


# --- Publishing over DDS --------------------------------------------------------------------

def to_ros2_marker_array(msg: Any) -> Any:
    """Copy a decoded (rosbags) MarkerArray into an rclpy ``visualization_msgs`` message."""
    from builtin_interfaces.msg import Duration, Time
    from visualization_msgs.msg import Marker, MarkerArray
    out = MarkerArray()
    for item in msg.markers:
        marker = Marker()
        marker.header.stamp = Time(sec=item.header.stamp.sec, nanosec=item.header.stamp.nanosec)
        marker.header.frame_id = item.header.frame_id
        marker.ns, marker.id = item.ns, item.id
        marker.type, marker.action = item.type, item.action
        for name in ('x', 'y', 'z'):
            setattr(marker.pose.position, name, float(getattr(item.pose.position, name)))
            setattr(marker.scale, name, float(getattr(item.scale, name)))
        for name in ('x', 'y', 'z', 'w'):
            setattr(marker.pose.orientation, name, float(getattr(item.pose.orientation, name)))
        for name in ('r', 'g', 'b', 'a'):
            setattr(marker.color, name, float(getattr(item.color, name)))
        marker.lifetime = Duration(sec=item.lifetime.sec, nanosec=item.lifetime.nanosec)
        marker.frame_locked = bool(item.frame_locked)
        out.markers.append(marker)
    return out


def to_ros2_cdr(msg: Any) -> bytes:
    """Serialise a decoded (rosbags, ROS 1) MarkerArray as a ROS 2 Jazzy one, in CDR.

    rclpy publishers take these bytes as they are, which spares building thousands of
    rclpy Marker objects per replay; the fields copied are those of
    :func:`to_ros2_marker_array`, the rest (points, texture, mesh) are empty as the
    driver leaves them.
    """
    store = _jazzy_store()
    types = store.types
    header_type, time_type = types['std_msgs/msg/Header'], types['builtin_interfaces/msg/Time']
    empty = np.zeros(0, np.uint8)
    markers = []
    for item in msg.markers:
        stamp = time_type(sec=item.header.stamp.sec, nanosec=item.header.stamp.nanosec)
        markers.append(types['visualization_msgs/msg/Marker'](
            header=header_type(stamp=stamp, frame_id=item.header.frame_id),
            ns=item.ns, id=item.id, type=item.type, action=item.action,
            pose=types['geometry_msgs/msg/Pose'](
                position=types['geometry_msgs/msg/Point'](
                    x=item.pose.position.x, y=item.pose.position.y, z=item.pose.position.z),
                orientation=types['geometry_msgs/msg/Quaternion'](
                    x=item.pose.orientation.x, y=item.pose.orientation.y,
                    z=item.pose.orientation.z, w=item.pose.orientation.w)),
            scale=types['geometry_msgs/msg/Vector3'](
                x=item.scale.x, y=item.scale.y, z=item.scale.z),
            color=types['std_msgs/msg/ColorRGBA'](
                r=item.color.r, g=item.color.g, b=item.color.b, a=item.color.a),
            lifetime=types['builtin_interfaces/msg/Duration'](
                sec=item.lifetime.sec, nanosec=item.lifetime.nanosec),
            frame_locked=bool(item.frame_locked), points=[], colors=[], texture_resource='',
            texture=types['sensor_msgs/msg/CompressedImage'](
                header=header_type(stamp=time_type(sec=0, nanosec=0), frame_id=''),
                format='', data=empty),
            uv_coordinates=[], text='', mesh_resource='',
            mesh_file=types['visualization_msgs/msg/MeshFile'](filename='', data=empty),
            mesh_use_embedded_materials=False))
    array = types['visualization_msgs/msg/MarkerArray'](markers=markers)
    return bytes(store.serialize_cdr(array, 'visualization_msgs/msg/MarkerArray'))


@functools.lru_cache(maxsize=1)
def _jazzy_store() -> Any:
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def depth_messages(stamp_ns: int, frame_id: str, depth_m: np.ndarray, body_index: np.ndarray,
                   depth_unit: str, intrinsics: Intrinsics = SYNTHETIC_INTRINSICS
                   ) -> tuple[Any, Any, Any]:
    """Build the driver-like depth Image, CameraInfo and body index Image of one frame."""
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import CameraInfo, Image
    stamp = Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    if depth_unit == '16UC1':
        pixels = np.round(depth_m * 1000.0).astype('<u2')
    else:
        pixels = depth_m.astype('<f4')
    height, width = depth_m.shape
    depth = Image(height=height, width=width, encoding=depth_unit, is_bigendian=0,
                  step=width * pixels.itemsize, data=pixels.tobytes())
    index = Image(height=height, width=width, encoding='mono8', is_bigendian=0, step=width,
                  data=body_index.astype(np.uint8).tobytes())
    info = CameraInfo(height=height, width=width, distortion_model='plumb_bob',
                      d=[0.0] * 5,
                      k=[intrinsics.fx, 0.0, intrinsics.cx, 0.0, intrinsics.fy, intrinsics.cy,
                         0.0, 0.0, 1.0],
                      r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                      p=[intrinsics.fx, 0.0, intrinsics.cx, 0.0, 0.0, intrinsics.fy,
                         intrinsics.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    for msg in (depth, index, info):
        msg.header.stamp = stamp
        msg.header.frame_id = frame_id
    return depth, info, index


def _parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='python -m kinhand_ros.tools.replay_azure',
                                     description=__doc__.split('\n')[0])
    parser.add_argument('bag', type=pathlib.Path, help='the ROS 1 bag')
    parser.add_argument('--topic', default=None,
                        help='MarkerArray topic in the bag (default: the only one)')
    parser.add_argument('--rate', type=float, default=1.0, help='pace factor (2 = twice)')
    parser.add_argument('--limit', type=int, default=0, help='stop after N arrays (0: all)')
    parser.add_argument('--synthetic-depth', action='store_true',
                        help='also publish a rendered depth/image_raw and depth/camera_info')
    parser.add_argument('--body-index', action='store_true',
                        help='also publish body_index_map/image_raw (needs --synthetic-depth)')
    parser.add_argument('--depth-unit', choices=('32FC1', '16UC1'), default='32FC1')
    parser.add_argument('--depth-mode', choices=sorted(DEPTH_MODES), default='WFOV_2X2BINNED',
                        help='size and intrinsics of the synthetic depth image')
    parser.add_argument('--wait-s', type=float, default=10.0,
                        help='wait up to this long for a subscriber before starting')
    return parser.parse_args(argv)


def _publish_depth(item: RecordedArray, args: argparse.Namespace, depth_pub: Any, info_pub: Any,
                   index_pub: Any) -> None:
    """Render and publish the synthetic depth (and body index) of one recorded array."""
    bodies, _ = bodies_from_markers(marker_frame_from_msg(item.msg))
    stamp_ns = bodies[0].stamp_ns if bodies else item.bag_time_ns
    frame_id = bodies[0].frame_id if bodies else ''
    intrinsics = DEPTH_MODES[args.depth_mode]
    depth, index = render_depth(bodies, intrinsics)
    depth_msg, info_msg, index_msg = depth_messages(
        stamp_ns, frame_id, depth, index, args.depth_unit, intrinsics)
    depth_pub.publish(depth_msg)
    info_pub.publish(info_msg)
    if index_pub is not None:
        index_pub.publish(index_msg)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Replay the bag; returns 0, or 1 when the bag has no usable MarkerArray topic."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, Image
    from visualization_msgs.msg import MarkerArray

    argv = list(sys.argv if argv is None else argv)
    ros_args = rclpy.utilities.remove_ros_args(argv)
    args = _parse(ros_args[1:])
    topics = marker_topics(args.bag) if args.topic is None else [args.topic]
    if len(topics) != 1:
        print(f'need exactly one MarkerArray topic, found {topics}; pass --topic',
              file=sys.stderr)
        return 1
    recording = read_marker_arrays(args.bag, topics[0])
    if args.limit > 0:
        recording = recording[:args.limit]

    rclpy.init(args=argv)
    node = rclpy.create_node('replay_azure')
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    markers_pub = node.create_publisher(MarkerArray, 'body_tracking_data', reliable)
    depth_pub = info_pub = index_pub = None
    if args.synthetic_depth:
        depth_pub = node.create_publisher(Image, 'depth/image_raw', reliable)
        info_pub = node.create_publisher(CameraInfo, 'depth/camera_info', reliable)
        if args.body_index:
            index_pub = node.create_publisher(Image, 'body_index_map/image_raw', reliable)
    published = 0
    try:
        deadline = time.monotonic() + args.wait_s
        while markers_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if markers_pub.get_subscription_count():
            time.sleep(SETTLE_S)  # the subscriber's side of the match completes a bit later
        node.get_logger().info(
            f'replaying {len(recording)} arrays from {topics[0]} on '
            f'{markers_pub.topic_name} at {args.rate}x')
        start_wall = time.monotonic()
        start_bag = recording[0].bag_time_ns if recording else 0
        for item in recording:
            due = start_wall + (item.bag_time_ns - start_bag) / 1e9 / args.rate
            while time.monotonic() < due:
                time.sleep(min(0.01, max(due - time.monotonic(), 0.0)))
            if depth_pub is not None:
                _publish_depth(item, args, depth_pub, info_pub, index_pub)
            markers_pub.publish(to_ros2_cdr(item.msg))
            published += 1
        time.sleep(0.5)  # let the last messages leave before the publishers go
        node.get_logger().info(f'published {published} arrays')
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
