"""Skeletons in and out: ``kinhand_msgs/Skeleton`` (rclpy, rosbags or CDR) to and from
``BodySkeleton``, the primary body, and the Azure Kinect's body tracking markers."""

from typing import Any, Optional, Sequence

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import Header

from kinhand_msgs.msg import Skeleton
from kinhand_ros.azure_kinect import MarkerFrame
from kinhand_ros.conversions.cdr import CdrSkeleton
from kinhand_ros.conversions.common import ConversionError
from kinhand_ros.core.joints import JOINT_COUNT, SPINE_JOINTS, TrackingState
from kinhand_ros.core.types import BodySkeleton

# Joint coordinates beyond this (metres) are corrupt, not a person in front of a camera.
MAX_JOINT_COORDINATE_M = 100.0
# Plain ints: an IntEnum member's lookup costs more than the comparison it feeds.
_NOT_TRACKED, _TRACKED = int(TrackingState.NOT_TRACKED), int(TrackingState.TRACKED)


def skeleton_to_body(msg: Any) -> tuple[BodySkeleton, list[str]]:
    """Convert a ``kinhand_msgs/Skeleton`` into a ``BodySkeleton``, sanitised.

    A joint with a non-finite or absurd position becomes (0, 0, 0) NOT_TRACKED; a tracked
    joint at or behind the camera (z <= 0) and an unknown tracking state become
    NOT_TRACKED. Each kind of problem found is reported once.

    Returns:
        The body, and the problem codes found (empty for a clean message).

    Raises:
        ConversionError: ``bad_joint_count`` when the message does not hold 25 joints.
    """
    if isinstance(msg, CdrSkeleton):
        clean = _clean_body(msg)
        if clean is not None:
            return clean, []
        positions = msg.positions.copy()
        states = msg.states.astype(np.int64)
    else:
        joints = list(msg.joints)
        if len(joints) != JOINT_COUNT:
            raise ConversionError('bad_joint_count', f'{len(joints)} joints, expected '
                                  f'{JOINT_COUNT}')
        positions = np.array([(j.position.x, j.position.y, j.position.z) for j in joints],
                             dtype=np.float64)
        states = np.array([j.tracking_state for j in joints], dtype=np.int64)
    problems = []
    # |x| <= limit is False for NaN and inf: one test finds the non-finite and absurd rows.
    sane = (np.abs(positions) <= MAX_JOINT_COORDINATE_M).all(axis=1)
    if not sane.all():
        corrupt = ~sane
        problems.append('nonfinite_joint')
        positions[corrupt] = 0.0
        states[corrupt] = _NOT_TRACKED
    if states.min() < _NOT_TRACKED or states.max() > _TRACKED:
        problems.append('bad_tracking_state')
        states[(states < _NOT_TRACKED) | (states > _TRACKED)] = _NOT_TRACKED
    tracked = states != _NOT_TRACKED
    behind = tracked & (positions[:, 2] <= 0.0)
    if behind.any():
        problems.append('joint_behind_camera')
        states[behind] = _NOT_TRACKED
        tracked &= ~behind
    if not tracked.any():
        problems.append('no_tracked_joint')
    return BodySkeleton(int(msg.body_id), positions, states.astype(np.uint8)), problems


def _clean_body(msg: CdrSkeleton) -> Optional[BodySkeleton]:
    """The body of a skeleton that needs no repair (every joint sane, every state known,
    no tracked joint at or behind the camera, one tracked at least), else None: the same
    body ``skeleton_to_body`` builds, found with fewer array operations."""
    limit, any_tracked = MAX_JOINT_COORDINATE_M, False
    # 25 joints in Python floats: each numpy call costs more than the whole loop at 30 Hz,
    # when every frame starts on cold caches. A NaN fails every comparison.
    for (x, y, z), state in zip(msg.positions.tolist(), msg.states.tolist()):
        if not (abs(x) <= limit and abs(y) <= limit and abs(z) <= limit) or state > _TRACKED:
            return None
        if state != _NOT_TRACKED:
            if not z > 0.0:
                return None
            any_tracked = True
    if not any_tracked:
        return None
    return BodySkeleton(int(msg.body_id), msg.positions.copy(), msg.states.copy())


def body_to_skeleton_message(body: BodySkeleton, header: Header) -> Skeleton:
    """Return the ``kinhand_msgs/Skeleton`` of a ``BodySkeleton``."""
    msg = Skeleton(header=header, body_id=int(body.body_id))
    for index, joint in enumerate(msg.joints):
        joint.position = Point(x=float(body.positions[index, 0]),
                               y=float(body.positions[index, 1]),
                               z=float(body.positions[index, 2]))
        joint.tracking_state = int(body.states[index])
    return msg


def spine_depth(body: BodySkeleton) -> float:
    """Return the mean depth of a body's tracked spine joints (inf when none)."""
    spine = list(SPINE_JOINTS)
    tracked = body.states[spine] != TrackingState.NOT_TRACKED
    if not tracked.any():
        return float('inf')
    return float(np.mean(body.positions[spine][tracked, 2]))


def select_primary_body(bodies: Sequence[BodySkeleton], policy: str) -> Optional[int]:
    """Return the index of the primary body among ``bodies`` by ``policy``, or None.

    Policies: ``closest`` (smallest spine depth), ``first``, ``largest_id``, ``smallest_id``,
    ``most_tracked`` (most TRACKED joints). Ties go to the earlier body.
    """
    if not bodies:
        return None
    if policy == 'first' or len(bodies) == 1:
        return 0
    keys = {'closest': lambda body: spine_depth(body),
            'largest_id': lambda body: -body.body_id,
            'smallest_id': lambda body: body.body_id,
            'most_tracked': lambda body: -int(np.sum(body.states == TrackingState.TRACKED))}
    key = keys.get(policy, keys['closest'])
    return min(range(len(bodies)), key=lambda index: (key(bodies[index]), index))


# Azure Kinect body tracking markers in (duck-typed: rclpy or rosbags MarkerArray).

def marker_frame_from_msg(msg: Any) -> MarkerFrame:
    """Read a ``visualization_msgs/MarkerArray`` (rclpy or rosbags object) into arrays.

    Args:
        msg: an object with ``markers``, each with ``id``, ``action``, ``type``,
            ``header.stamp.sec/nanosec``, ``header.frame_id``, ``pose.position`` and
            ``color``.

    Returns:
        The markers as a :class:`MarkerFrame`.
    """
    markers = list(msg.markers)
    if not markers:
        return MarkerFrame.empty()
    return MarkerFrame(
        ids=np.array([m.id for m in markers], np.int64),
        positions=np.array([(m.pose.position.x, m.pose.position.y, m.pose.position.z)
                            for m in markers], np.float64),
        colours=np.array([(m.color.r, m.color.g, m.color.b, m.color.a) for m in markers],
                         np.float64),
        stamps_ns=np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                            for m in markers], np.int64),
        frame_ids=tuple(m.header.frame_id for m in markers),
        actions=np.array([m.action for m in markers], np.int64),
        types=np.array([m.type for m in markers], np.int64))
