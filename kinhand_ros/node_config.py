"""The corrector node's own settings, in one frozen dataclass.

Declared like the core's ``CorrectorConfig`` (``kinhand_ros.core.config.setting``), so the
node turns each field into a ROS parameter with a description and a range. Fields whose
metadata has ``read_only`` are topic-like: they shape subscriptions, publishers or timers
when the node starts and cannot be changed at runtime. The core's and the node's field
names share one parameter namespace and never collide (a test checks it).
"""

import dataclasses
import textwrap
from dataclasses import dataclass
from typing import Any, Optional

from kinhand_ros.core.config import Settings, setting
from kinhand_ros.core.types import (KINECT_V2_CX, KINECT_V2_CY, KINECT_V2_FX, KINECT_V2_FY,
                                    KINECT_V2_HEIGHT, KINECT_V2_WIDTH, Intrinsics)

PRIMARY_BODY_POLICIES = ('closest', 'first', 'largest_id', 'smallest_id', 'most_tracked')
BODY_INDEX_MODES = ('auto', 'off')
MARKER_COLOURS = ('red', 'green', 'blue', 'yellow', 'cyan', 'magenta', 'orange', 'white',
                  'gray')


def node_setting(default: Any, description: str, low: Optional[float] = None,
                 high: Optional[float] = None, choices: Optional[tuple[str, ...]] = None,
                 read_only: bool = False) -> Any:
    """Declare a node setting: ``setting()`` plus a ``read_only`` flag.

    Args:
        default: the default value; its type is the parameter's type.
        description: one sentence for ``ros2 param describe``.
        low: inclusive lower bound, or None.
        high: inclusive upper bound, or None.
        choices: for strings, the allowed values.
        read_only: True for topic-like settings fixed at start-up.

    Returns:
        A dataclass field.
    """
    item = setting(default, description, low, high, choices=choices)
    return dataclasses.field(default=default, metadata={**item.metadata, 'read_only': read_only})


# A Kinect v2 tracks up to six bodies.
MAX_TRACKED_BODIES = 6


@dataclass(frozen=True)
class NodeConfig(Settings):
    """Settings of the corrector node (times in seconds, lengths in metres)."""

    # Synchronisation of skeleton, depth and body index by stamp.
    sync_tolerance_s: float = node_setting(
        0.0, 'Largest stamp difference paired as one frame; 0 pairs exact stamps only.',
        0.0, 0.05)
    sync_max_wait_s: float = node_setting(
        0.2, 'A frame that is still incomplete after this wait is released as it is, or '
        'dropped when its depth image never came.', 0.01, 5.0)
    sync_buffer_frames: int = node_setting(
        30, 'Stamps held per input while waiting for their partners; the oldest is dropped '
        'beyond this.', 2, 300)
    body_index_mode: str = node_setting(
        'auto', 'auto: pair the body index image when its topic has a publisher; off: ignore '
        'it.', choices=BODY_INDEX_MODES)
    check_frame_id: bool = node_setting(
        True, 'Skip a frame whose skeleton and depth frame_ids are both set and differ.')
    output_frame_id: str = node_setting(
        '', 'frame_id written on every output; empty keeps the input frame_id.')

    churn_window_s: float = node_setting(
        2.0, 'Window of the body_id churn check.', 0.1, 60.0)
    churn_max_new_ids: int = node_setting(
        6, 'More new body ids than this within churn_window_s is reported as body_id_churn.',
        1, 1000)

    # Which outputs are published.
    primary_body: str = node_setting(
        'closest', 'Which body the hand_*/wrist_* points follow: closest (smallest spine '
        'depth), first (first in the frame), largest_id, smallest_id, most_tracked.',
        choices=PRIMARY_BODY_POLICIES)
    publish_points: bool = node_setting(
        True, 'Publish hand_left, hand_right, wrist_left and wrist_right for the primary body.')
    publish_skeleton: bool = node_setting(
        True, 'Publish skeleton_corrected for every body (built only while someone '
        'subscribes).')
    publish_status: bool = node_setting(
        True, 'Publish skeleton_corrected/status (kinhand_msgs/CorrectionStatus) for every '
        'body (built only while someone subscribes).')
    publish_markers: bool = node_setting(
        True, 'Publish the markers MarkerArray (built only while someone subscribes).')
    publish_diagnostics: bool = node_setting(
        True, 'Publish /diagnostics.')

    # Markers.
    marker_lifetime_s: float = node_setting(
        0.5, 'Lifetime of every marker; stale markers vanish after it.', 0.0, 60.0)
    marker_scale_m: float = node_setting(
        0.04, 'Diameter of the joint spheres; the arm segment is a quarter of it.', 0.005, 0.5)
    marker_raw_colour: str = node_setting(
        'red', 'Colour of the tracker\'s raw hand and wrist.', choices=MARKER_COLOURS)
    marker_corrected_colour: str = node_setting(
        'green', 'Colour of the corrected hand, wrist and arm segment.', choices=MARKER_COLOURS)
    marker_alpha: float = node_setting(
        0.9, 'Opacity of every marker.', 0.0, 1.0)

    # Diagnostics.
    diagnostics_period_s: float = node_setting(
        1.0, 'Period of /diagnostics.', 0.1, 60.0, read_only=True)
    diagnostics_window_s: float = node_setting(
        5.0, 'Window over which input rates and core time percentiles are computed.',
        0.5, 600.0)
    warn_throttle_s: float = node_setting(
        5.0, 'The same warning is logged at most once per this period.', 0.0, 3600.0)
    depth_loss_warn_share: float = node_setting(
        0.1, 'Share of skeleton frames without their depth image (over diagnostics_window_s, '
        'while the depth topic has a publisher) that logs how to fix the transport.',
        0.01, 1.0)
    depth_loss_repeat_s: float = node_setting(
        600.0, 'That advice is repeated at most once per this period.', 1.0, 86400.0)

    # Quality of service (topic-like).
    input_queue_depth: int = node_setting(
        5, 'History depth of the sensor-data (best effort) input subscriptions; the skeleton '
        'subscription holds 6 times as many, one message per body.', 1, 100,
        read_only=True)
    output_queue_depth: int = node_setting(
        10, 'History depth of the reliable output publishers.', 1, 1000, read_only=True)

    # Intrinsics used until the first valid CameraInfo arrives (Kinect v2 512x424 depth).
    default_fx: float = node_setting(
        KINECT_V2_FX, 'Focal length x (pixels) until a CameraInfo arrives.', 1.0, 10000.0)
    default_fy: float = node_setting(
        KINECT_V2_FY, 'Focal length y (pixels) until a CameraInfo arrives.', 1.0, 10000.0)
    default_cx: float = node_setting(
        KINECT_V2_CX, 'Principal point x (pixels) until a CameraInfo arrives.', 0.0, 10000.0)
    default_cy: float = node_setting(
        KINECT_V2_CY, 'Principal point y (pixels) until a CameraInfo arrives.', 0.0, 10000.0)
    default_width: int = node_setting(
        KINECT_V2_WIDTH, 'Depth image width until a CameraInfo arrives.', 1, 8192)
    default_height: int = node_setting(
        KINECT_V2_HEIGHT, 'Depth image height until a CameraInfo arrives.', 1, 8192)

    # Swing-table persistence (topic-like: read at start, written at shutdown).
    state_file: str = node_setting(
        '', 'File the swing tables are loaded from at start and saved to at shutdown; empty '
        'disables it.', read_only=True)

    @property
    def sync_tolerance_ns(self) -> int:
        """``sync_tolerance_s`` in nanoseconds."""
        return int(round(self.sync_tolerance_s * 1e9))

    @property
    def sync_max_wait_ns(self) -> int:
        """``sync_max_wait_s`` in nanoseconds."""
        return int(round(self.sync_max_wait_s * 1e9))

    @property
    def skeleton_queue_depth(self) -> int:
        """History depth of the skeleton input: one Skeleton per body per frame, so it holds
        as many frames as the images' queue does, for as many bodies as a Kinect tracks."""
        return self.input_queue_depth * MAX_TRACKED_BODIES

    def default_intrinsics(self) -> Intrinsics:
        """Return the intrinsics to use until a CameraInfo arrives."""
        return Intrinsics(self.default_fx, self.default_fy, self.default_cx, self.default_cy,
                          self.default_width, self.default_height)


def is_read_only(name: str) -> bool:
    """Return True when node setting ``name`` is topic-like (fixed at start-up)."""
    fields = {item.name: item for item in dataclasses.fields(NodeConfig)}
    return name in fields and bool(fields[name].metadata.get('read_only'))


def all_settings() -> list[tuple[type, dataclasses.Field]]:
    """Return every (config class, field) the node declares as a parameter, core first."""
    from kinhand_ros.core.config import CorrectorConfig
    return ([(CorrectorConfig, item) for item in dataclasses.fields(CorrectorConfig)]
            + [(NodeConfig, item) for item in dataclasses.fields(NodeConfig)])


def _yaml_value(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return text if 'e' not in text else f'{value:.12f}'.rstrip('0')
    return "'" + str(value).replace("'", "''") + "'"


def _yaml_comment(item: dataclasses.Field, read_only: bool) -> str:
    meta = item.metadata
    notes = []
    if meta.get('low') is not None or meta.get('high') is not None:
        notes.append(f'range [{meta.get("low")}, {meta.get("high")}]')
    if meta.get('odd'):
        notes.append('odd')
    if meta.get('choices'):
        notes.append('one of ' + ', '.join(meta['choices']))
    if read_only:
        notes.append('read-only at runtime')
    suffix = f' ({"; ".join(notes)})' if notes else ''
    return f'{meta.get("description", "")}{suffix}'


# Commented-out examples of rclpy's QoS override keys: (comment, key, value).
QOS_OVERRIDE_EXAMPLES = (
    ('Depth input reliable, where the camera driver publishes reliably (a best-effort '
     'publisher then no longer connects): a fix for depth images lost in transport.',
     'qos_overrides./depth/image_raw.subscription.reliability', 'reliable'),
    ('History depth of the depth input (default: input_queue_depth).',
     'qos_overrides./depth/image_raw.subscription.depth', '5'),
    ('History depth of the skeleton input (default: 6 x input_queue_depth).',
     'qos_overrides./skeleton.subscription.depth', '30'),
    ('Body index input reliable, like the depth (same driver).',
     'qos_overrides./body_index/image_raw.subscription.reliability', 'reliable'),
    ('Corrected skeletons best effort, for a consumer that prefers the newest over every '
     'one.', 'qos_overrides./skeleton_corrected.publisher.reliability', 'best_effort'),
    ('Keep every hand point until it is sent (keep_all; default keep_last).',
     'qos_overrides./hand_left.publisher.history', 'keep_all'),
    ('History depth of /diagnostics (default: output_queue_depth).',
     'qos_overrides./diagnostics.publisher.depth', '10'),
)


def _qos_override_lines() -> list[str]:
    lines = ['    # --- QoS overrides (rclpy QoSOverridingOptions; read-only, applied at start) ---']
    lines.extend(textwrap.wrap(
        'Every subscription and publisher takes its history, depth and reliability from '
        'qos_overrides.<topic>.<subscription|publisher>.<policy>, where <topic> is the fully '
        'qualified topic: with the node in a namespace /ns, /ns/depth/image_raw; remapped, '
        'the new name. A key naming no topic of the node is reported at start. Uncomment '
        'to use:', 99, initial_indent='    # ', subsequent_indent='    #   '))
    for comment, key, value in QOS_OVERRIDE_EXAMPLES:
        lines.extend(textwrap.wrap(comment, 99, initial_indent='    # ',
                                   subsequent_indent='    #   '))
        lines.append(f'    # {key}: {value}')
    return lines


def render_params_yaml() -> str:
    """Return ``params/corrector.yaml``: every parameter with its default and a comment."""
    lines = ['# Parameters of the kinhand_ros corrector node, with their defaults.',
             '# Load: python -m kinhand_ros.node --ros-args --params-file params/corrector.yaml',
             '# Regenerate after a setting changes: python -m kinhand_ros.node_config',
             'corrector:', '  ros__parameters:']
    section = None
    for config_type, item in all_settings():
        if config_type is not section:
            section = config_type
            title = ('correction core (kinhand_ros.core.config.CorrectorConfig)'
                     if config_type is not NodeConfig else 'node (kinhand_ros.node_config)')
            lines.append(f'    # --- {title} ---')
        read_only = bool(item.metadata.get('read_only'))
        lines.extend(textwrap.wrap(_yaml_comment(item, read_only), 99,
                                   initial_indent='    # ', subsequent_indent='    #   '))
        lines.append(f'    {item.name}: {_yaml_value(item.default)}')
    return '\n'.join(lines + _qos_override_lines()) + '\n'


if __name__ == '__main__':
    import pathlib
    target = pathlib.Path(__file__).resolve().parent.parent / 'params' / 'corrector.yaml'
    target.write_text(render_params_yaml())
    print(f'wrote {target}')
