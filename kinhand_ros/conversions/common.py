"""What every conversion shares: the error it raises, and stamps and headers."""

from typing import Any

from builtin_interfaces.msg import Time
from std_msgs.msg import Header

NANOSECONDS = 1_000_000_000


class ConversionError(ValueError):
    """A message that cannot be converted.

    Attributes:
        code: short machine-readable reason, e.g. ``'bad_encoding'``.
    """

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code


# Stamps and headers.

def stamp_to_ns(stamp: Any) -> int:
    """Return a ``builtin_interfaces/Time`` (rclpy or rosbags) as integer nanoseconds."""
    return int(stamp.sec) * NANOSECONDS + int(stamp.nanosec)


def ns_to_stamp(stamp_ns: int) -> Time:
    """Return integer nanoseconds as a ``builtin_interfaces/Time``."""
    return Time(sec=int(stamp_ns // NANOSECONDS), nanosec=int(stamp_ns % NANOSECONDS))


def make_header(stamp_ns: int, frame_id: str) -> Header:
    """Return a Header with the input frame's stamp and frame_id."""
    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame_id)
