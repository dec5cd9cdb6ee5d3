"""Results out: the hand and wrist points, the corrected skeleton, the status and the RViz
markers, as rclpy messages (``cdr`` writes the same messages serialized)."""

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PointStamped
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from kinhand_msgs.msg import CorrectionStatus, Skeleton
from kinhand_ros.conversions.common import NANOSECONDS
from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Side, TrackingState
from kinhand_ros.core.types import BodyResult, BodySkeleton, FrameResult, JointEstimate, Method

COLOURS = {'red': (0.9, 0.1, 0.1), 'green': (0.1, 0.8, 0.2), 'blue': (0.15, 0.35, 0.95),
           'yellow': (0.95, 0.85, 0.1), 'cyan': (0.1, 0.85, 0.9),
           'magenta': (0.85, 0.2, 0.85), 'orange': (1.0, 0.55, 0.0),
           'white': (1.0, 1.0, 1.0), 'gray': (0.55, 0.55, 0.55)}

# Marker ids within a body's namespace: side offset + slot. Stable across frames, so RViz
# replaces markers in place and lifetimes clear the ones no longer sent.
MARKER_SIDE_OFFSET = {Side.LEFT: 0, Side.RIGHT: 10}
RAW_HAND, RAW_WRIST, CORRECTED_HAND, CORRECTED_WRIST, ARM_SEGMENT = range(5)


@dataclass(frozen=True)
class MarkerStyle:
    """How markers are drawn."""

    lifetime_s: float = 0.5
    scale_m: float = 0.04
    raw_colour: str = 'red'
    corrected_colour: str = 'green'
    alpha: float = 0.9


def estimate_is_publishable(estimate: Optional[JointEstimate]) -> bool:
    """Return True when an estimate exists, did not fail and is finite."""
    return (estimate is not None and estimate.method != Method.FAILED
            and bool(np.isfinite(estimate.position).all()))


def point_message(header: Header, position: np.ndarray) -> PointStamped:
    """Return a PointStamped at ``position`` (metres)."""
    return PointStamped(header=header, point=Point(x=float(position[0]), y=float(position[1]),
                                                   z=float(position[2])))


def finite_positions(result: BodyResult, raw: BodySkeleton) -> np.ndarray:
    """Return the corrected positions, with the raw one wherever a row is not finite."""
    positions = np.asarray(result.positions, dtype=np.float64)
    if positions.shape != (JOINT_COUNT, 3):
        return raw.positions.copy()
    good = np.all(np.isfinite(positions), axis=1)
    return np.where(good[:, None], positions, raw.positions)


def skeleton_message(header: Header, result: BodyResult, raw: BodySkeleton) -> Skeleton:
    """Return the corrected ``kinhand_msgs/Skeleton`` of one body.

    Corrected joints replace the raw ones; every other joint and every tracking state is
    the (sanitised) input's.
    """
    msg = Skeleton(header=header, body_id=int(result.body_id))
    positions = finite_positions(result, raw)
    for index, joint in enumerate(msg.joints):
        joint.position = Point(x=float(positions[index, 0]), y=float(positions[index, 1]),
                               z=float(positions[index, 2]))
        joint.tracking_state = int(raw.states[index])
    return msg


def status_message(header: Header, result: BodyResult) -> CorrectionStatus:
    """Return the ``kinhand_msgs/CorrectionStatus`` (method and reason per joint) of one body."""
    msg = CorrectionStatus(header=header, body_id=int(result.body_id))
    methods = np.asarray(result.methods, dtype=np.uint8)
    if methods.shape == (JOINT_COUNT,):
        msg.methods = methods
    reasons = [''] * JOINT_COUNT
    for side, arm in result.arms.items():
        chain = ARMS[side]
        reasons[chain.wrist] = arm.wrist.reason
        reasons[chain.hand] = arm.hand.reason
    msg.reasons = reasons
    for side, arm in result.arms.items():
        setattr(msg, f'swing_table_size_{side.value}', int(arm.swing_table_size))
        setattr(msg, f'hand_pixels_{side.value}', int(arm.hand_pixel_count))
    return msg


def publishable_points(result: BodyResult) -> dict[str, np.ndarray]:
    """Return the ``hand_<side>`` and ``wrist_<side>`` positions of one body that can be
    published, in publishing order."""
    points = {}
    for side, arm in result.arms.items():
        for joint_name, estimate in (('hand', arm.hand), ('wrist', arm.wrist)):
            if estimate_is_publishable(estimate):
                points[f'{joint_name}_{side.value}'] = estimate.position
    return points


def point_messages(header: Header, result: BodyResult) -> dict[str, PointStamped]:
    """Return the ``hand_<side>`` and ``wrist_<side>`` points of one body that can be published."""
    return {topic: point_message(header, position)
            for topic, position in publishable_points(result).items()}


def _colour(name: str, alpha: float) -> ColorRGBA:
    red, green, blue = COLOURS.get(name, COLOURS['white'])
    return ColorRGBA(r=red, g=green, b=blue, a=float(alpha))


def _duration(seconds: float) -> Duration:
    nanoseconds = int(round(seconds * NANOSECONDS))
    return Duration(sec=nanoseconds // NANOSECONDS, nanosec=nanoseconds % NANOSECONDS)


def _marker(header: Header, namespace: str, marker_id: int, kind: int, style: MarkerStyle,
            colour: str, points: Sequence[np.ndarray]) -> Marker:
    marker = Marker(header=header, ns=namespace, id=marker_id, type=kind, action=Marker.ADD)
    marker.lifetime = _duration(style.lifetime_s)
    marker.color = _colour(colour, style.alpha)
    marker.pose.orientation.w = 1.0
    if kind == Marker.SPHERE:
        marker.pose.position = Point(x=float(points[0][0]), y=float(points[0][1]),
                                     z=float(points[0][2]))
        marker.scale.x = marker.scale.y = marker.scale.z = float(style.scale_m)
    else:
        marker.scale.x = float(style.scale_m) / 4.0
        marker.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
    return marker


def _raw_is_drawable(raw: BodySkeleton, joint: int) -> bool:
    return bool(raw.states[joint] != TrackingState.NOT_TRACKED and raw.positions[joint, 2] > 0)


def marker_array(header: Header, result: FrameResult, raws: dict[int, BodySkeleton],
                 style: MarkerStyle) -> MarkerArray:
    """Return the RViz markers of a frame: raw and corrected hand and wrist, arm segment.

    One namespace per body (``body_<id>``), stable ids per side and slot, and the style's
    lifetime, so markers of a body that left vanish by themselves.
    """
    array = MarkerArray()
    for body in result.bodies:
        raw = raws.get(int(body.body_id))
        if raw is None:
            continue
        namespace = f'body_{int(body.body_id)}'
        for side, arm in body.arms.items():
            chain = ARMS[side]
            offset = MARKER_SIDE_OFFSET[side]
            for slot, joint in ((RAW_HAND, chain.hand), (RAW_WRIST, chain.wrist)):
                if _raw_is_drawable(raw, joint):
                    array.markers.append(_marker(header, namespace, offset + slot,
                                                 Marker.SPHERE, style, style.raw_colour,
                                                 [raw.positions[joint]]))
            segment = [raw.positions[chain.elbow]] if _raw_is_drawable(raw, chain.elbow) else []
            for slot, estimate in ((CORRECTED_WRIST, arm.wrist), (CORRECTED_HAND, arm.hand)):
                if estimate_is_publishable(estimate):
                    array.markers.append(_marker(header, namespace, offset + slot,
                                                 Marker.SPHERE, style, style.corrected_colour,
                                                 [estimate.position]))
                    segment.append(estimate.position)
            if len(segment) >= 2:
                array.markers.append(_marker(header, namespace, offset + ARM_SEGMENT,
                                             Marker.LINE_STRIP, style, style.corrected_colour,
                                             segment))
    return array
