"""The Azure Kinect adapter's pure mapping, on the real recording and on malformed input."""

import functools
import pathlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinhand_ros.azure_kinect import (AzureKinectConfig, ConversionStats, MarkerFrame,
                                      bodies_from_markers, body_index_ids,
                                      confidence_from_colours)
from kinhand_ros.azure_kinect_joints import (BODY_COLOUR_PALETTE, JOINT_TABLE, JOINT_WEIGHTS,
                                             K4abtJoint)
from kinhand_ros.conversions import marker_frame_from_msg
from kinhand_ros.core.config import validate_value
from kinhand_ros.core.joints import JOINT_COUNT, Joint, TrackingState

# A copy of ../shared/data/azure_kinect_body_tracking (MIT licence, see its README).
RECORDING = (pathlib.Path(__file__).resolve().parent / 'data' / 'azure_kinect_body_tracking'
             / 'body_tracking_data.bag')

BLUE = (0.0, 0.0, 1.0, 1.0)
GREEN = (0.0, 1.0, 0.0, 1.0)
RED = (1.0, 0.0, 0.0, 1.0)
# Recording: K4ABT index -> Kinect v2 joint for the joints that map one to one.
DIRECT = {
    Joint.SPINE_BASE: 0, Joint.NECK: 3, Joint.HEAD: 26,
    Joint.SHOULDER_LEFT: 5, Joint.ELBOW_LEFT: 6, Joint.WRIST_LEFT: 7, Joint.HAND_LEFT: 8,
    Joint.HAND_TIP_LEFT: 9, Joint.THUMB_LEFT: 10,
    Joint.SHOULDER_RIGHT: 12, Joint.ELBOW_RIGHT: 13, Joint.WRIST_RIGHT: 14,
    Joint.HAND_RIGHT: 15, Joint.HAND_TIP_RIGHT: 16, Joint.THUMB_RIGHT: 17,
    Joint.HIP_LEFT: 18, Joint.KNEE_LEFT: 19, Joint.ANKLE_LEFT: 20, Joint.FOOT_LEFT: 21,
    Joint.HIP_RIGHT: 22, Joint.KNEE_RIGHT: 23, Joint.ANKLE_RIGHT: 24, Joint.FOOT_RIGHT: 25,
}
WRIST_AND_HAND = {Joint.WRIST_LEFT: 7, Joint.HAND_LEFT: 8, Joint.WRIST_RIGHT: 14,
                  Joint.HAND_RIGHT: 15}


@functools.lru_cache(maxsize=1)
def recording():
    """The recording's MarkerArrays, decoded once per session."""
    assert RECORDING.is_file(), f'the recording must be at {RECORDING}'
    from kinhand_ros.tools.replay_azure import read_marker_arrays
    return read_marker_arrays(RECORDING)


@functools.lru_cache(maxsize=1)
def converted():
    """(markers by id per array, bodies per array, summed stats) for the whole recording."""
    raw, outputs, total = [], [], ConversionStats()
    for item in recording():
        raw.append({m.id: m for m in item.msg.markers})
        bodies, stats = bodies_from_markers(marker_frame_from_msg(item.msg))
        total.add(stats)
        outputs.append(bodies)
    return raw, outputs, total


def one_body(body_id=3, colour=GREEN, count=32, stamp_ns=5_000_000_123, frame='depth_camera_link',
             seed=0):
    """A synthetic, well-formed driver frame of one body."""
    rng = np.random.default_rng(seed)
    return MarkerFrame(ids=body_id * 100 + np.arange(count),
                       positions=rng.uniform([-0.5, -0.5, 0.8], [0.5, 0.5, 2.5], (count, 3)),
                       colours=np.tile(colour, (count, 1)),
                       stamps_ns=np.full(count, stamp_ns), frame_ids=(frame,) * count)


def with_rows(frame, **changes):
    """A copy of ``frame`` with some rows of some arrays replaced: name=(rows, values)."""
    arrays = {name: np.array(getattr(frame, name)) for name in ('ids', 'positions', 'colours',
                                                                 'stamps_ns')}
    for name, (rows, values) in changes.items():
        arrays[name][rows] = values
    return MarkerFrame(frame_ids=frame.frame_ids, **arrays)


# --- The real recording ------------------------------------------------------------------

def test_one_skeleton_per_frame_with_a_body_and_none_for_empty_frames():
    raw, outputs, total = converted()
    frames_with_body = sum(1 for markers in raw if markers)
    assert len(raw) == 933 and frames_with_body == 933 - 60  # the recording's README
    assert sum(len(bodies) for bodies in outputs) == frames_with_body
    assert all(len(bodies) == (1 if markers else 0) for markers, bodies in zip(raw, outputs))
    assert total.frames == 933 and total.frames_with_body == frames_with_body
    assert total.malformed() == 0 and total.missing_joint == 0


def test_positions_equal_the_markers_after_the_mapping():
    raw, outputs, _ = converted()
    checked = 0
    for markers, bodies in zip(raw, outputs):
        for body in bodies:
            body_id = body.skeleton.body_id
            marker = {index: np.array([markers[body_id * 100 + index].pose.position.x,
                                       markers[body_id * 100 + index].pose.position.y,
                                       markers[body_id * 100 + index].pose.position.z])
                      for index in range(32)}
            positions = body.skeleton.positions
            for joint, index in DIRECT.items():
                np.testing.assert_array_equal(positions[joint], marker[index])
            np.testing.assert_allclose(positions[Joint.SPINE_MID],
                                       (marker[1] + marker[2]) / 2, atol=1e-12)
            np.testing.assert_allclose(positions[Joint.SPINE_SHOULDER],
                                       marker[4] + marker[11] - marker[3], atol=1e-12)
            checked += 1
    assert checked == 873


def test_stamp_and_frame_are_the_markers():
    raw, outputs, _ = converted()
    for markers, bodies in zip(raw, outputs):
        for body in bodies:
            header = markers[body.skeleton.body_id * 100].header
            assert body.stamp_ns == header.stamp.sec * 10**9 + header.stamp.nanosec
            assert body.frame_id == header.frame_id == 'kinect2_depth_camera_link'
            assert body.confidence_source == 'colour'


def test_inferred_share_of_wrists_and_hands_matches_the_low_share():
    raw, outputs, _ = converted()
    pairs = [(markers, body) for markers, bodies in zip(raw, outputs) for body in bodies]
    for joint, index in WRIST_AND_HAND.items():
        low = [markers[body.skeleton.body_id * 100 + index].color.b == 1.0
               for markers, body in pairs]
        inferred = [body.skeleton.states[joint] == TrackingState.INFERRED for _, body in pairs]
        assert inferred == low, joint.name
        share = np.mean(inferred)
        assert 0.12 <= share <= 0.24, (joint.name, share)  # the recording's README
    states = np.array([body.skeleton.states for _, body in pairs])
    assert set(np.unique(states)) <= {TrackingState.INFERRED, TrackingState.TRACKED}


def test_recorded_positions_are_finite_metres_in_front_of_the_camera():
    _, outputs, _ = converted()
    positions = np.array([body.skeleton.positions for bodies in outputs for body in bodies])
    assert np.all(np.isfinite(positions))
    upper_body = positions[:, [Joint.SPINE_MID, Joint.HEAD, Joint.HAND_LEFT, Joint.HAND_RIGHT]]
    assert 0.2 < np.median(upper_body[..., 2]) < 1.6  # metres, not millimetres


# --- The table ------------------------------------------------------------------------------

def test_every_kinect_joint_has_one_affine_row():
    assert sorted(joint for joint, _ in JOINT_TABLE) == list(Joint)
    np.testing.assert_allclose(JOINT_WEIGHTS.sum(axis=1), np.ones(JOINT_COUNT))
    assert JOINT_WEIGHTS.shape == (JOINT_COUNT, 32)


def test_a_rigid_motion_of_the_body_moves_every_joint_alike():
    frame = one_body()
    shift = np.array([0.1, -0.2, 0.3])
    moved = MarkerFrame(frame.ids, frame.positions + shift, frame.colours, frame.stamps_ns,
                        frame.frame_ids)
    before, _ = bodies_from_markers(frame)
    after, _ = bodies_from_markers(moved)
    np.testing.assert_allclose(after[0].skeleton.positions,
                               before[0].skeleton.positions + shift, atol=1e-12)


# --- Confidence -----------------------------------------------------------------------------

def test_colours_decode_to_confidence_and_states():
    colours = np.array([RED, BLUE, GREEN, (0.5, 0.5, 0.5, 1.0), (np.nan, 0, 0, 1)])
    np.testing.assert_array_equal(confidence_from_colours(colours, 0.2), [0, 1, 2, -1, -1])
    frame = with_rows(one_body(), colours=([K4abtJoint.WRIST_LEFT, K4abtJoint.HAND_RIGHT,
                                            K4abtJoint.KNEE_LEFT], [BLUE, RED, BLUE]))
    bodies, _ = bodies_from_markers(frame)
    states = bodies[0].skeleton.states
    assert states[Joint.WRIST_LEFT] == TrackingState.INFERRED
    assert states[Joint.HAND_RIGHT] == TrackingState.NOT_TRACKED
    assert states[Joint.KNEE_LEFT] == TrackingState.INFERRED
    assert states[Joint.ELBOW_LEFT] == TrackingState.TRACKED


def test_derived_joint_takes_the_weakest_state_of_its_sources():
    frame = with_rows(one_body(), colours=([K4abtJoint.CLAVICLE_LEFT], [BLUE]))
    bodies, _ = bodies_from_markers(frame)
    assert bodies[0].skeleton.states[Joint.SPINE_SHOULDER] == TrackingState.INFERRED
    assert bodies[0].skeleton.states[Joint.NECK] == TrackingState.TRACKED


@pytest.mark.parametrize('body_id', range(8))
def test_upstream_palette_colour_means_no_confidence_in_auto(body_id):
    frame = one_body(body_id=body_id, colour=BODY_COLOUR_PALETTE[body_id] + (1.0,))
    bodies, _ = bodies_from_markers(frame)
    assert bodies[0].confidence_source == 'none'
    assert np.all(bodies[0].skeleton.states == TrackingState.TRACKED)


def test_confidence_source_can_be_forced():
    frame = one_body(body_id=2, colour=BLUE)  # all blue: ambiguous for body 2
    auto, _ = bodies_from_markers(frame)
    forced, _ = bodies_from_markers(frame, AzureKinectConfig(confidence_source='colour'))
    ignored, _ = bodies_from_markers(with_rows(one_body(colour=BLUE), colours=([0], [RED])),
                                     AzureKinectConfig(confidence_source='none'))
    assert np.all(auto[0].skeleton.states == TrackingState.TRACKED)
    assert np.all(forced[0].skeleton.states == TrackingState.INFERRED)
    assert np.all(ignored[0].skeleton.states == TrackingState.TRACKED)


def test_unknown_colour_in_colour_mode_is_counted_and_tracked():
    frame = with_rows(one_body(colour=BLUE), colours=([7], [(0.5, 0.5, 0.5, 1.0)]))
    bodies, stats = bodies_from_markers(frame, AzureKinectConfig(confidence_source='colour'))
    assert stats.unknown_colour == 1
    assert bodies[0].skeleton.states[Joint.WRIST_LEFT] == TrackingState.TRACKED
    assert bodies[0].skeleton.states[Joint.HAND_LEFT] == TrackingState.INFERRED


# --- Settings, frame and units --------------------------------------------------------------

def test_output_frame_id_and_position_scale():
    frame = one_body()
    default, _ = bodies_from_markers(frame)
    custom, _ = bodies_from_markers(frame, AzureKinectConfig(output_frame_id='cam_optical',
                                                             position_scale=0.001))
    assert default[0].frame_id == 'depth_camera_link'
    assert custom[0].frame_id == 'cam_optical'
    np.testing.assert_allclose(custom[0].skeleton.positions,
                               default[0].skeleton.positions * 0.001)


def test_config_validation():
    assert AzureKinectConfig().validate() is None
    assert 'confidence_source' in AzureKinectConfig(confidence_source='rainbow').validate()
    assert 'position_scale' in AzureKinectConfig(position_scale=0.0).validate()
    assert validate_value('colour_tolerance', 0.7, AzureKinectConfig) is not None
    assert validate_value('output_frame_id', 3, AzureKinectConfig) is not None


def test_body_index_values_map_to_body_ids():
    assert body_index_ids([1, 7, 300]) == {1: 1, 7: 7, 45: 300}
    assert body_index_ids([5, 260]) == {}  # both write 5: ambiguous, left to the core
    assert body_index_ids([]) == {}


# --- Malformed input ------------------------------------------------------------------------

def test_empty_frame_gives_nothing():
    bodies, stats = bodies_from_markers(MarkerFrame.empty())
    assert bodies == [] and stats.frames == 1 and stats.frames_with_body == 0


def test_nan_position_is_dropped_counted_and_not_tracked():
    frame = with_rows(one_body(), positions=([K4abtJoint.WRIST_RIGHT, K4abtJoint.NECK],
                                             [[np.nan, 0, 1], [0, np.inf, 1]]))
    bodies, stats = bodies_from_markers(frame)
    skeleton = bodies[0].skeleton
    assert stats.non_finite == 2
    assert np.all(np.isfinite(skeleton.positions))
    for joint in (Joint.WRIST_RIGHT, Joint.NECK, Joint.SPINE_SHOULDER):
        assert skeleton.states[joint] == TrackingState.NOT_TRACKED
        np.testing.assert_array_equal(skeleton.positions[joint], np.zeros(3))
    assert stats.missing_joint == 3


def test_unknown_joint_index_and_negative_id_are_counted():
    frame = with_rows(one_body(count=34), ids=([32, 33], [340 + 55, -7]))
    bodies, stats = bodies_from_markers(frame)
    assert stats.unknown_joint == 1 and stats.bad_id == 1
    assert len(bodies) == 1 and stats.malformed() == 2


def test_duplicate_ids_keep_the_first():
    base = one_body()
    duplicate = MarkerFrame(np.append(base.ids, base.ids[7]),
                            np.vstack([base.positions, [[9.0, 9.0, 9.0]]]),
                            np.vstack([base.colours, [RED]]), np.append(base.stamps_ns, 1),
                            base.frame_ids + ('other',))
    bodies, stats = bodies_from_markers(duplicate)
    assert stats.duplicate == 1 and stats.mixed_stamps == 0
    np.testing.assert_array_equal(bodies[0].skeleton.positions[Joint.WRIST_LEFT],
                                  base.positions[7])


def test_delete_markers_are_not_joints():
    base = one_body(count=3)
    frame = MarkerFrame(base.ids, base.positions, base.colours, base.stamps_ns, base.frame_ids,
                        actions=np.array([0, 3, 0]), types=np.array([2, 2, 8]))
    bodies, stats = bodies_from_markers(frame)
    assert stats.not_a_joint == 2
    assert bodies[0].skeleton.states[Joint.SPINE_BASE] == TrackingState.TRACKED
    assert bodies[0].skeleton.states[Joint.SPINE_MID] == TrackingState.NOT_TRACKED


def test_body_with_only_unmapped_joints_gives_nothing():
    frame = MarkerFrame(np.array([427, 428]), np.ones((2, 3)), np.tile(GREEN, (2, 1)),
                        np.zeros(2, np.int64), ('f', 'f'))
    bodies, stats = bodies_from_markers(frame)
    assert bodies == [] and stats.empty_body == 1 and stats.frames_with_body == 0


def test_several_bodies_sorted_with_their_own_stamps():
    first, second = one_body(body_id=12, stamp_ns=7, seed=1), one_body(body_id=4, stamp_ns=9)
    frame = MarkerFrame(np.concatenate([first.ids, second.ids]),
                        np.vstack([first.positions, second.positions]),
                        np.vstack([first.colours, second.colours]),
                        np.concatenate([first.stamps_ns, second.stamps_ns]),
                        first.frame_ids + second.frame_ids)
    bodies, stats = bodies_from_markers(frame)
    assert [b.skeleton.body_id for b in bodies] == [4, 12]
    assert [b.stamp_ns for b in bodies] == [9, 7]
    assert stats.bodies == 2


def test_mixed_stamps_take_the_most_common_and_are_counted():
    frame = with_rows(one_body(stamp_ns=100), stamps_ns=([0, 1], [200, 300]))
    bodies, stats = bodies_from_markers(frame)
    assert bodies[0].stamp_ns == 100 and stats.mixed_stamps == 1


@settings(max_examples=60, deadline=None)
@given(ids=st.lists(st.integers(-300, 1200), min_size=0, max_size=80),
       values=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32),
                       min_size=7, max_size=7))
def test_arbitrary_markers_never_crash_or_give_nan(ids, values):
    count = len(ids)
    rng = np.random.default_rng(count)
    positions = rng.uniform(-3, 3, (count, 3))
    colours = rng.uniform(0, 1, (count, 4))
    if count:
        positions[rng.integers(0, count, 3), rng.integers(0, 3, 3)] = values[:3]
        colours[rng.integers(0, count, 4), rng.integers(0, 4, 4)] = values[3:]
    frame = MarkerFrame(np.array(ids, np.int64), positions, colours,
                        rng.integers(0, 10, count), ('f',) * count)
    bodies, stats = bodies_from_markers(frame)
    for body in bodies:
        assert np.all(np.isfinite(body.skeleton.positions))
        assert set(np.unique(body.skeleton.states)) <= {0, 1, 2}
    assert stats.markers == count
    assert len({b.skeleton.body_id for b in bodies}) == len(bodies)
