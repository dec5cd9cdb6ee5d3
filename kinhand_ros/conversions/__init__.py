"""The one package that converts ROS messages to and from numpy and the core's types.

Inputs are checked before anything is allocated: a message that cannot be decoded raises
``ConversionError``, whose ``code`` is a short, stable reason for the diagnostics counter
and whose text says what was wrong. Outputs are never non-finite: a value the core could
not produce falls back to the (sanitised) input, or is not published.

One module per kind of message: ``images``, ``camera_info``, ``skeletons``, ``outputs``
(points, corrected skeleton, status, markers), ``cdr`` (the serialized fast path), with
``frames`` (a whole frame in), ``params`` (parameter descriptors), ``state`` (saved state
files) and ``common`` (the error, stamps and headers). Every name is re-exported here, so
callers use ``conversions.X``.
"""

from kinhand_ros.conversions.camera_info import (camera_info_to_intrinsics,
                                                 intrinsics_to_camera_info)
from kinhand_ros.conversions.cdr import (CdrCameraInfo, CdrHeader, CdrImage, CdrSkeleton,
                                         CdrStamp, camera_info_from_cdr, cdr_header,
                                         cdr_header_of,
                                         cdr_without_stamp, image_from_cdr, point_payload,
                                         point_payloads_of,
                                         skeleton_from_cdr, skeleton_payload, status_payload)
from kinhand_ros.conversions.common import (NANOSECONDS, ConversionError, make_header,
                                            ns_to_stamp, stamp_to_ns)
from kinhand_ros.conversions.frames import (DecodedImage, FrameInput, decode_body_index,
                                            decode_depth, frame_from_messages)
from kinhand_ros.conversions.images import (BODY_INDEX_ENCODINGS, DEPTH_ENCODINGS,
                                            MAX_IMAGE_SIDE, array_to_image,
                                            body_index_to_array, check_image_size,
                                            depth_to_array, depth_with_problems,
                                            image_to_array)
from kinhand_ros.conversions.outputs import (ARM_SEGMENT, COLOURS, CORRECTED_HAND,
                                             CORRECTED_WRIST, MARKER_SIDE_OFFSET, RAW_HAND,
                                             RAW_WRIST, MarkerStyle, estimate_is_publishable,
                                             finite_positions, marker_array, point_message,
                                             point_messages, publishable_points,
                                             skeleton_message, status_message)
from kinhand_ros.conversions.params import parameter_descriptor
from kinhand_ros.conversions.skeletons import (MAX_JOINT_COORDINATE_M,
                                               body_to_skeleton_message,
                                               marker_frame_from_msg, select_primary_body,
                                               skeleton_to_body, spine_depth)
from kinhand_ros.conversions.state import STATE_FORMAT, state_from_json, state_to_json

__all__ = [
    'ARM_SEGMENT', 'BODY_INDEX_ENCODINGS', 'COLOURS', 'CORRECTED_HAND', 'CORRECTED_WRIST',
    'CdrCameraInfo', 'CdrHeader', 'CdrImage', 'CdrSkeleton', 'CdrStamp', 'ConversionError',
    'DEPTH_ENCODINGS', 'DecodedImage', 'FrameInput', 'MARKER_SIDE_OFFSET', 'MAX_IMAGE_SIDE',
    'MAX_JOINT_COORDINATE_M', 'MarkerStyle', 'NANOSECONDS', 'RAW_HAND', 'RAW_WRIST',
    'STATE_FORMAT', 'array_to_image', 'body_index_to_array', 'body_to_skeleton_message',
    'camera_info_from_cdr', 'camera_info_to_intrinsics', 'cdr_header', 'cdr_header_of',
    'cdr_without_stamp',
    'check_image_size', 'decode_body_index', 'decode_depth', 'depth_to_array',
    'depth_with_problems', 'estimate_is_publishable',
    'finite_positions', 'frame_from_messages', 'image_from_cdr', 'image_to_array',
    'intrinsics_to_camera_info', 'make_header', 'marker_array', 'marker_frame_from_msg',
    'ns_to_stamp', 'parameter_descriptor', 'point_message', 'point_messages',
    'point_payload', 'point_payloads_of', 'publishable_points', 'select_primary_body',
    'skeleton_from_cdr',
    'skeleton_message', 'skeleton_payload', 'skeleton_to_body', 'spine_depth',
    'state_from_json', 'state_to_json', 'status_message', 'status_payload', 'stamp_to_ns',
]
