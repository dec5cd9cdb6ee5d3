"""A whole synchronised frame in: its messages decoded into the core's ``Frame``.

The node decodes each image as it arrives (``decode_depth``, ``decode_body_index``), so
that the frame's last message, usually its skeleton, finds the pixels ready; a refused
image keeps its error until its frame is assembled, which reports it as before.
"""

from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

import numpy as np

from kinhand_ros.conversions.common import ConversionError
from kinhand_ros.conversions.images import (body_index_to_array, check_image_size,
                                            depth_with_problems)
from kinhand_ros.conversions.skeletons import skeleton_to_body
from kinhand_ros.core.types import BodySkeleton, Frame, Intrinsics


@dataclass(frozen=True)
class DecodedImage:
    """An image decoded on arrival, or the reason it was refused.

    Attributes:
        array: the pixels in native byte order (None when refused).
        unit: metres (or units) per value.
        problems: what was repaired (``depth_with_problems``'s codes).
        frame_id: the image's header frame_id.
        error: the refusal (``image_to_array``'s), raised when its frame is assembled.
    """

    array: Optional[np.ndarray]
    unit: float
    problems: tuple[str, ...]
    frame_id: str
    error: Optional[ConversionError] = None

    def pixels(self) -> np.ndarray:
        """The array; raises the refusal (a fresh ConversionError of the same code)."""
        if self.error is not None:
            raise ConversionError(self.error.code, str(self.error))
        return self.array


def decode_depth(msg: Any) -> DecodedImage:
    """Decode a depth Image now; a refused one keeps its error (never raises)."""
    frame_id = str(msg.header.frame_id)
    try:
        depth, unit, problems = depth_with_problems(msg)
    except ConversionError as error:
        return DecodedImage(None, 0.0, (), frame_id, error)
    return DecodedImage(depth, unit, tuple(problems), frame_id)


def decode_body_index(msg: Any) -> DecodedImage:
    """Decode a body index Image now; a refused one keeps its error (never raises)."""
    frame_id = str(msg.header.frame_id)
    try:
        return DecodedImage(body_index_to_array(msg), 1.0, (), frame_id)
    except ConversionError as error:
        return DecodedImage(None, 0.0, (), frame_id, error)


AnyImage = Union[DecodedImage, Any]


@dataclass(frozen=True)
class FrameInput:
    """A frame decoded from its messages, ready for the core.

    Attributes:
        frame: the core's input.
        raws: the sanitised input skeleton per body_id (for markers and fallbacks).
        frame_id: the input frame_id (the depth image's, else the skeletons').
        problems: codes of problems that were repaired or tolerated (one per kind and body).
    """

    frame: Frame
    raws: dict[int, BodySkeleton]
    frame_id: str
    problems: tuple[str, ...]


def frame_from_messages(stamp_ns: int, depth_msg: AnyImage, skeleton_msgs: Sequence[Any],
                        body_index_msg: Optional[AnyImage], intrinsics: Intrinsics,
                        check_frame_id: bool = True) -> FrameInput:
    """Decode one synchronised frame's messages into the core's ``Frame``.

    A bad body index image is left out (reported in ``problems``); the core then finds the
    body from the depth band around the skeleton.

    Args:
        stamp_ns: the frame's stamp.
        depth_msg: the depth Image, or its ``decode_depth``.
        skeleton_msgs: the frame's Skeleton messages, one per body.
        body_index_msg: the body index Image, or its ``decode_body_index``, or None.
        intrinsics: the depth image's intrinsics (from CameraInfo or the defaults).
        check_frame_id: refuse skeletons whose frame_id differs from the depth's.

    Returns:
        The frame and what was found on the way.

    Raises:
        ConversionError: the depth image cannot be decoded, its size disagrees with the
            intrinsics, a frame_id disagrees, or no skeleton is usable.
    """
    decoded_depth = (depth_msg if isinstance(depth_msg, DecodedImage)
                     else decode_depth(depth_msg))
    depth = decoded_depth.pixels()
    unit, problems = decoded_depth.unit, list(decoded_depth.problems)
    check_image_size(intrinsics, depth)
    depth_frame_id = decoded_depth.frame_id
    bodies = []
    for msg in skeleton_msgs:
        skeleton_frame_id = str(msg.header.frame_id)
        if (check_frame_id and depth_frame_id and skeleton_frame_id
                and skeleton_frame_id != depth_frame_id):
            raise ConversionError('frame_id_mismatch', f'skeleton frame_id '
                                  f'{skeleton_frame_id!r} is not the depth image\'s '
                                  f'{depth_frame_id!r}')
        body, body_problems = skeleton_to_body(msg)
        bodies.append(body)
        problems.extend(body_problems)
    if not bodies:
        raise ConversionError('no_skeleton', 'the frame has no skeleton')
    body_index = None
    if body_index_msg is not None:
        decoded_index = (body_index_msg if isinstance(body_index_msg, DecodedImage)
                         else decode_body_index(body_index_msg))
        try:
            body_index = decoded_index.pixels()
            check_image_size(intrinsics, body_index, 'body index')
        except ConversionError as error:
            problems.append(f'body_index_{error.code}')
            body_index = None
    frame_id = depth_frame_id or str(skeleton_msgs[0].header.frame_id)
    frame = Frame(stamp_ns=stamp_ns, depth=depth, depth_unit_m=unit, intrinsics=intrinsics,
                  skeletons=tuple(bodies), body_index=body_index)
    return FrameInput(frame, {body.body_id: body for body in bodies}, frame_id,
                      tuple(problems))
