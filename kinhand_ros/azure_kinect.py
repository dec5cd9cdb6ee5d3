"""Azure Kinect body tracking (K4ABT) to the Kinect v2 skeleton: the pure mapping.

The Azure Kinect ROS driver publishes each body-tracking frame as one
``visualization_msgs/MarkerArray`` on ``body_tracking_data``: one SPHERE marker per joint,
``id = body_id * 100 + joint index`` in the 32-joint K4ABT order. This module turns such a
frame, given as plain arrays (:class:`MarkerFrame`), into :class:`BodySkeleton` values in
the 25-joint Kinect v2 layout that the corrector and ``kinhand_msgs/Skeleton`` use.

Frames and units. The driver converts K4ABT's millimetres to metres and stamps each marker
with ``<tf_prefix>depth_camera_link``. Despite its name, that frame has the depth camera's
own axes, x right, y down, z forward, which is the REP-103 optical convention the contract
asks for; the driver's depth image and body index map carry the same frame id. So the axes
pass unchanged and only ``position_scale`` (metres per unit, 1.0 for the driver) applies.
The output frame id defaults to the markers' own frame id for the same reason: the corrector
needs the skeleton in the frame of the depth image it is paired with, and with this driver
that is the frame the markers already name. Set ``output_frame_id`` only when the depth
image comes from somewhere else under another name for the same optical frame.

Confidence. The upstream driver publishes no per-joint confidence: it colours the markers by
body (``BODY_COLOUR_PALETTE[body_id % 8]``). Some forks encode the K4ABT confidence level in
the colour instead (red NONE, blue LOW, green MEDIUM or HIGH; the recording in
``test/data/azure_kinect_body_tracking`` is one). Confidence maps to tracking states as
NONE -> NOT_TRACKED, LOW -> INFERRED (K4ABT's LOW is a predicted, likely occluded joint),
MEDIUM and HIGH -> TRACKED. Where no confidence is encoded, every reported joint is assumed
TRACKED: the driver publishes only bodies K4ABT tracks, and nothing marks one joint weaker
than another. The corrector then leans on the depth image alone for those joints.

Reading a MarkerArray message into a ``MarkerFrame`` is
``kinhand_ros.conversions.marker_frame_from_msg``; this module never sees a message. The
K4ABT joints, confidence levels and the joint table are in ``kinhand_ros.azure_kinect_joints``.
"""

import dataclasses
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Iterable, Optional

import numpy as np

from kinhand_ros.azure_kinect_joints import (BODY_COLOUR_PALETTE, CONFIDENCE_COLOURS,
                                             CONFIDENCE_STATES, JOINT_SOURCES, JOINT_WEIGHTS,
                                             K4ABT_JOINT_COUNT, Confidence)
from kinhand_ros.core.config import Settings, setting
from kinhand_ros.core.joints import TrackingState
from kinhand_ros.core.types import BodySkeleton

# The driver's marker id packs the body id and the joint index.
BODY_ID_STRIDE = 100

# visualization_msgs/Marker constants the adapter checks (ADD and MODIFY are both 0).
MARKER_ADD = 0
MARKER_POSE_TYPES = frozenset({0, 1, 2, 3, 10})  # ARROW, CUBE, SPHERE, CYLINDER, MESH

# A body index map pixel with this value belongs to no body (K4ABT and Kinect v2 alike).
BODY_INDEX_BACKGROUND = 255


CONFIDENCE_SOURCES = ('auto', 'colour', 'none')


@dataclass(frozen=True)
class AzureKinectConfig(Settings):
    """Settings of the Azure Kinect adapter (the bridge node's parameters)."""

    output_frame_id: str = setting(
        '', 'frame_id of the published skeletons; empty keeps the markers\' frame '
        '(the driver\'s depth_camera_link, the frame of its depth image).')
    confidence_source: str = setting(
        'auto', 'How joint confidence is read: colour (red NONE, blue LOW, green MEDIUM), '
        'none (upstream driver: every joint TRACKED), or auto (none for a body whose markers '
        'all carry its palette colour, else colour).', choices=CONFIDENCE_SOURCES)
    colour_tolerance: float = setting(
        0.2, 'Largest per-channel difference at which a marker colour matches a reference '
        'colour.', 0.0, 0.5)
    position_scale: float = setting(
        1.0, 'Metres per unit of the marker positions (1.0: the driver publishes metres).',
        1e-4, 10.0)


@dataclass(frozen=True)
class MarkerFrame:
    """One MarkerArray as plain arrays, one row per marker.

    Attributes:
        ids: (N,) int64 marker ids, body_id * 100 + K4ABT joint index.
        positions: (N, 3) float64 marker positions (driver units, metres).
        colours: (N, 4) float64 RGBA in [0, 1].
        stamps_ns: (N,) int64 header stamps, nanoseconds.
        frame_ids: the N header frame ids.
        actions: (N,) int64 marker actions (0 ADD/MODIFY); None means all ADD.
        types: (N,) int64 marker types (2 SPHERE); None means all SPHERE.
    """

    ids: np.ndarray
    positions: np.ndarray
    colours: np.ndarray
    stamps_ns: np.ndarray
    frame_ids: tuple[str, ...]
    actions: Optional[np.ndarray] = None
    types: Optional[np.ndarray] = None

    @classmethod
    def empty(cls) -> 'MarkerFrame':
        """Return a frame without markers (a MarkerArray of a frame with no body)."""
        return cls(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 4)),
                   np.zeros(0, np.int64), ())

    def __len__(self) -> int:
        return int(np.asarray(self.ids).shape[0])


@dataclass(frozen=True)
class AzureBody:
    """One converted body with the header it is published under.

    Attributes:
        skeleton: the body in the Kinect v2 layout, metres, optical axes.
        stamp_ns: the markers' stamp (the depth frame's capture time).
        frame_id: the output frame id.
        confidence_source: 'colour' or 'none', what the states were read from.
    """

    skeleton: BodySkeleton
    stamp_ns: int
    frame_id: str
    confidence_source: str


@dataclass
class ConversionStats:
    """Counts of what the adapter saw and dropped; every malformed marker lands in one."""

    frames: int = 0
    frames_with_body: int = 0
    bodies: int = 0
    markers: int = 0
    not_a_joint: int = 0        # DELETE/DELETEALL actions, line/text/list marker types
    bad_id: int = 0             # negative marker id
    unknown_joint: int = 0      # id % 100 outside the 32 K4ABT joints
    duplicate: int = 0          # the same id twice in one frame (the first is kept)
    non_finite: int = 0         # NaN or infinite position
    missing_joint: int = 0      # Kinect v2 joints left NOT_TRACKED for want of a source
    unknown_colour: int = 0     # colour mode: a colour that encodes no confidence
    mixed_stamps: int = 0       # bodies whose markers disagree on the stamp
    mixed_frames: int = 0       # bodies whose markers disagree on the frame id
    empty_body: int = 0         # bodies with no mappable joint (nothing published)

    def add(self, other: 'ConversionStats') -> None:
        """Add ``other``'s counts to these."""
        for item in dataclasses.fields(self):
            setattr(self, item.name, getattr(self, item.name) + getattr(other, item.name))

    def as_dict(self) -> dict[str, int]:
        """Return the counts by name."""
        return dataclasses.asdict(self)

    def malformed(self) -> int:
        """Return the number of markers dropped as malformed."""
        return self.bad_id + self.unknown_joint + self.duplicate + self.non_finite


@dataclass
class _Markers:
    """The valid markers of one frame, one row each (internal)."""

    body_ids: np.ndarray
    joints: np.ndarray
    positions: np.ndarray
    colours: np.ndarray
    stamps_ns: np.ndarray
    frame_ids: list[str] = field(default_factory=list)


def _as_arrays(frame: MarkerFrame) -> tuple[np.ndarray, ...]:
    count = len(frame)
    ids = np.asarray(frame.ids, dtype=np.int64).reshape(count)
    positions = np.asarray(frame.positions, dtype=np.float64).reshape(count, 3)
    colours = np.asarray(frame.colours, dtype=np.float64).reshape(count, 4)
    stamps = np.asarray(frame.stamps_ns, dtype=np.int64).reshape(count)
    actions = (np.zeros(count, np.int64) if frame.actions is None
               else np.asarray(frame.actions, dtype=np.int64).reshape(count))
    types = (np.full(count, 2, np.int64) if frame.types is None
             else np.asarray(frame.types, dtype=np.int64).reshape(count))
    return ids, positions, colours, stamps, actions, types


def _valid_markers(frame: MarkerFrame, stats: ConversionStats) -> _Markers:
    """Drop malformed markers, counting each by its reason."""
    ids, positions, colours, stamps, actions, types = _as_arrays(frame)
    frame_ids = list(frame.frame_ids)
    if len(frame_ids) != len(ids):
        frame_ids = (frame_ids + [''] * len(ids))[:len(ids)]
    stats.markers += len(ids)

    is_joint = (actions == MARKER_ADD) & np.isin(types, list(MARKER_POSE_TYPES))
    stats.not_a_joint += int(np.count_nonzero(~is_joint))
    keep = is_joint

    good_id = ids >= 0
    stats.bad_id += int(np.count_nonzero(keep & ~good_id))
    keep &= good_id

    body_ids = ids // BODY_ID_STRIDE
    joints = ids % BODY_ID_STRIDE
    known = joints < K4ABT_JOINT_COUNT
    stats.unknown_joint += int(np.count_nonzero(keep & ~known))
    keep &= known

    # The first marker of each id wins; later ones with the same id are duplicates.
    candidates = np.flatnonzero(keep)
    _, first = np.unique(ids[candidates], return_index=True)
    unique_mask = np.zeros(len(ids), bool)
    unique_mask[candidates[first]] = True
    stats.duplicate += int(np.count_nonzero(keep & ~unique_mask))
    keep &= unique_mask

    finite = np.all(np.isfinite(positions), axis=1)
    stats.non_finite += int(np.count_nonzero(keep & ~finite))
    keep &= finite

    rows = np.flatnonzero(keep)
    return _Markers(body_ids[rows], joints[rows], positions[rows], colours[rows],
                    stamps[rows], [frame_ids[i] for i in rows])


def _colour_matches(colours: np.ndarray, reference: tuple[float, float, float],
                    tolerance: float) -> np.ndarray:
    """Return (N,) bool: the RGB of ``colours`` is within ``tolerance`` of ``reference``."""
    with np.errstate(invalid='ignore'):
        return np.all(np.abs(colours[:, :3] - np.asarray(reference)) <= tolerance, axis=1)


def confidence_from_colours(colours: np.ndarray, tolerance: float) -> np.ndarray:
    """Decode the confidence-colouring forks' marker colours.

    Args:
        colours: (N, 4) RGBA.
        tolerance: largest per-channel difference to a reference colour.

    Returns:
        (N,) int64 ``Confidence`` values, -1 where the colour encodes none.
    """
    colours = np.asarray(colours, dtype=np.float64).reshape(-1, 4)
    confidence = np.full(len(colours), -1, np.int64)
    for reference, level in CONFIDENCE_COLOURS:
        confidence[(confidence < 0) & _colour_matches(colours, reference, tolerance)] = level
    return confidence


def body_confidence_source(body_id: int, colours: np.ndarray, config: AzureKinectConfig
                           ) -> str:
    """Decide whether one body's marker colours encode confidence.

    Args:
        body_id: the body's id.
        colours: (N, 4) RGBA of its markers.
        config: the adapter settings.

    Returns:
        'colour' or 'none'. In 'auto', a body whose markers all carry its upstream palette
        colour reads as 'none'. That is ambiguous only for an all-blue body 2 or an all-red
        body 0 or 8 from a confidence fork (every joint LOW or NONE), which then reads as
        TRACKED; an all-green body reads TRACKED either way.
    """
    if config.confidence_source != 'auto':
        return config.confidence_source
    palette = BODY_COLOUR_PALETTE[body_id % len(BODY_COLOUR_PALETTE)]
    if len(colours) and np.all(_colour_matches(colours, palette, config.colour_tolerance)):
        return 'none'
    return 'colour'


def _mode(values: list, stats_field: str, stats: ConversionStats) -> Any:
    counts = Counter(values)
    if len(counts) > 1:
        setattr(stats, stats_field, getattr(stats, stats_field) + 1)
    return counts.most_common(1)[0][0]


def _body_skeleton(body_id: int, markers: _Markers, rows: np.ndarray,
                   config: AzureKinectConfig, stats: ConversionStats
                   ) -> Optional[AzureBody]:
    """Map one body's valid markers onto the Kinect v2 layout."""
    joints = markers.joints[rows]
    source_positions = np.zeros((K4ABT_JOINT_COUNT, 3))
    source_positions[joints] = markers.positions[rows] * config.position_scale
    present = np.zeros(K4ABT_JOINT_COUNT, bool)
    present[joints] = True

    colours = markers.colours[rows]
    source = body_confidence_source(body_id, colours, config)
    source_states = np.full(K4ABT_JOINT_COUNT, TrackingState.TRACKED, np.int64)
    if source == 'colour':
        confidence = confidence_from_colours(colours, config.colour_tolerance)
        stats.unknown_colour += int(np.count_nonzero(confidence < 0))
        state_of = np.array([CONFIDENCE_STATES[level] for level in Confidence], np.int64)
        source_states[joints] = np.where(confidence >= 0, state_of[np.maximum(confidence, 0)],
                                         TrackingState.TRACKED)
    source_states[~present] = TrackingState.NOT_TRACKED

    missing = np.any(JOINT_SOURCES & ~present[None, :], axis=1)
    positions = JOINT_WEIGHTS @ source_positions
    positions[missing] = 0.0
    states = np.where(JOINT_SOURCES, source_states[None, :], TrackingState.TRACKED).min(axis=1)
    states[missing] = TrackingState.NOT_TRACKED
    stats.missing_joint += int(np.count_nonzero(missing))
    if np.all(missing):
        stats.empty_body += 1
        return None

    stamp_ns = int(_mode(markers.stamps_ns[rows].tolist(), 'mixed_stamps', stats))
    frame_id = config.output_frame_id or _mode(
        [markers.frame_ids[i] for i in rows], 'mixed_frames', stats)
    skeleton = BodySkeleton(int(body_id), positions, states.astype(np.uint8))
    return AzureBody(skeleton, stamp_ns, frame_id, source)


def bodies_from_markers(frame: MarkerFrame, config: AzureKinectConfig = AzureKinectConfig()
                        ) -> tuple[list[AzureBody], ConversionStats]:
    """Convert one driver frame's markers into Kinect v2 skeletons, one per body.

    Args:
        frame: the markers of one MarkerArray.
        config: the adapter settings.

    Returns:
        The bodies sorted by body id (empty for a frame with no body) and the counts of this
        frame. Malformed markers are dropped and counted, never raised.
    """
    stats = ConversionStats(frames=1)
    markers = _valid_markers(frame, stats)
    bodies = []
    for body_id in np.unique(markers.body_ids):
        rows = np.flatnonzero(markers.body_ids == body_id)
        body = _body_skeleton(int(body_id), markers, rows, config, stats)
        if body is not None:
            bodies.append(body)
    stats.bodies = len(bodies)
    stats.frames_with_body = int(bool(bodies))
    return bodies, stats


def body_index_ids(body_ids: Iterable[int]) -> dict[int, int]:
    """Map the driver's body index map values to body ids.

    The driver writes ``body_id % 255`` into ``body_index_map/image_raw`` (255 is the
    background), not the Kinect v2 0-5 slot index. Pass the result as
    ``Frame.body_index_ids``. A value two bodies share is left out, so the core falls back
    to matching those pixels by the skeletons' projections.

    Args:
        body_ids: the ids of the bodies in the frame.

    Returns:
        {index map value: body_id}.
    """
    owners: dict[int, set[int]] = {}
    for body_id in body_ids:
        owners.setdefault(int(body_id) % BODY_INDEX_BACKGROUND, set()).add(int(body_id))
    return {value: ids.pop() for value, ids in owners.items() if len(ids) == 1}
