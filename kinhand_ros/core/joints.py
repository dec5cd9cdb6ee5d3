"""Kinect v2 joint layout (SDK ``JointType`` order) and the arm chains used by the core."""

from dataclasses import dataclass
from enum import Enum, IntEnum


class Joint(IntEnum):
    """Kinect v2 SDK ``JointType``; the index into a skeleton's joint arrays."""

    SPINE_BASE = 0
    SPINE_MID = 1
    NECK = 2
    HEAD = 3
    SHOULDER_LEFT = 4
    ELBOW_LEFT = 5
    WRIST_LEFT = 6
    HAND_LEFT = 7
    SHOULDER_RIGHT = 8
    ELBOW_RIGHT = 9
    WRIST_RIGHT = 10
    HAND_RIGHT = 11
    HIP_LEFT = 12
    KNEE_LEFT = 13
    ANKLE_LEFT = 14
    FOOT_LEFT = 15
    HIP_RIGHT = 16
    KNEE_RIGHT = 17
    ANKLE_RIGHT = 18
    FOOT_RIGHT = 19
    SPINE_SHOULDER = 20
    HAND_TIP_LEFT = 21
    THUMB_LEFT = 22
    HAND_TIP_RIGHT = 23
    THUMB_RIGHT = 24


JOINT_COUNT = 25


class TrackingState(IntEnum):
    """Kinect v2 ``TrackingState``."""

    NOT_TRACKED = 0
    INFERRED = 1
    TRACKED = 2


class Side(str, Enum):
    """The person's own side (Kinect convention)."""

    LEFT = 'left'
    RIGHT = 'right'

    @property
    def other(self) -> 'Side':
        """The other side."""
        return Side.RIGHT if self is Side.LEFT else Side.LEFT


@dataclass(frozen=True)
class ArmChain:
    """The joint indices of one arm, shoulder to hand tip."""

    side: Side
    shoulder: int
    elbow: int
    wrist: int
    hand: int
    hand_tip: int
    thumb: int


# The chains hold plain ints: the core indexes its arrays with them many times per arm and
# frame, and numpy takes an int faster than an IntEnum member (about 20 ns an index).
ARMS = {
    Side.LEFT: ArmChain(Side.LEFT, *map(int, (
        Joint.SHOULDER_LEFT, Joint.ELBOW_LEFT, Joint.WRIST_LEFT, Joint.HAND_LEFT,
        Joint.HAND_TIP_LEFT, Joint.THUMB_LEFT))),
    Side.RIGHT: ArmChain(Side.RIGHT, *map(int, (
        Joint.SHOULDER_RIGHT, Joint.ELBOW_RIGHT, Joint.WRIST_RIGHT, Joint.HAND_RIGHT,
        Joint.HAND_TIP_RIGHT, Joint.THUMB_RIGHT))),
}

# The torso joints: their depth is the body's dominant depth (the paper's eq. 1).
SPINE_JOINTS = (Joint.SPINE_BASE, Joint.SPINE_MID, Joint.SPINE_SHOULDER, Joint.NECK)
