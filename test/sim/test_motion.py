"""The desk motions: a still person 0.8-1.5 m away, keyframed arms, a hand bent at the wrist."""

import numpy as np
import pytest

from kinhand_ros.core.joints import ARMS, Joint, Side, TrackingState
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.sim import generate
from kinhand_ros.sim.motion import (DESK_PLACE, MOTIONS, REST, WRIST_BEND_MAX_DEG, arm_key,
                                    desk_scene, motion_pose)
from kinhand_ros.sim.person import FOREARM, HAND, HAND_PART, UPPER_ARM, BodyPlan, Part
from kinhand_ros.sim.scene import part_label
from kinhand_ros.sim.tracker import ENTER_OVERLAP



def _plan(posture):
    distance = DESK_PLACE[posture][1]
    return BodyPlan(body_id=1, slot=0, height_m=1.75, start_x_m=0.0, start_z_m=distance,
                    velocity=(0.0, 0.0), heading_deg=0.0, stop_z_m=distance, phase=0.0)


def _bend_deg(joints, side):
    arm = ARMS[side]
    fore = joints[arm.wrist] - joints[arm.elbow]
    hand = joints[arm.hand_tip] - joints[arm.wrist]
    cosine = fore @ hand / (np.linalg.norm(fore) * np.linalg.norm(hand))
    return float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))


@pytest.mark.parametrize('motion', sorted(MOTIONS))
@pytest.mark.parametrize('posture', ['sitting', 'standing'])
def test_a_desk_person_stays_still_with_rigid_arms(motion, posture):
    config = desk_scene(motion, posture)
    times = np.arange(0.0, 2.0 * MOTIONS[motion].period_s, 1.0 / 30.0)
    poses = [motion_pose(_plan(posture), config, t).joints for t in times]
    first = poses[0]
    for joints in poses:
        # The torso does not move; the pelvis is 0.8-1.5 m from the camera.
        for joint in (Joint.SPINE_BASE, Joint.SPINE_MID, Joint.HEAD, Joint.KNEE_LEFT):
            assert np.array_equal(joints[joint], first[joint])
        for side, arm in ARMS.items():
            assert np.linalg.norm(joints[arm.elbow] - joints[arm.shoulder]) == \
                pytest.approx(UPPER_ARM * 1.75)
            assert np.linalg.norm(joints[arm.wrist] - joints[arm.elbow]) == \
                pytest.approx(FOREARM * 1.75)
            assert np.linalg.norm(joints[arm.hand_tip] - joints[arm.wrist]) == \
                pytest.approx(HAND * 1.75)
            assert _bend_deg(joints, side) <= WRIST_BEND_MAX_DEG + 1e-6
    # Smooth: no joint moves faster than 2.4 m/s (8 cm a frame at 30 Hz).
    steps = np.linalg.norm(np.diff(np.array(poses), axis=0), axis=2)
    assert steps.max() < 0.08
    # The head and the hands stay in the image, the hands 0.5 m or more from the camera
    # (the Kinect v2's near limit).
    intrinsics = Intrinsics.kinect_v2()
    for joints in poses:
        points = joints[[Joint.HEAD, *(arm.hand_tip for arm in ARMS.values())]]
        u, v = intrinsics.project(points).T
        assert np.all((u >= 10) & (u < intrinsics.width - 10))
        assert np.all((v >= 5) & (v < intrinsics.height - 5))
        assert np.all(points[:, 2] >= 0.6)
    # The arms move (nothing is frozen at a keyframe for the whole loop).
    hands = np.array([[joints[arm.hand] for arm in ARMS.values()] for joints in poses])
    assert np.ptp(hands, axis=0).max() > 0.1


def test_keyframes_are_reached_and_the_loop_closes():
    for motion in MOTIONS.values():
        for side in Side:
            for key in motion.arm(side):
                eased = arm_key(motion, side, key.time_s)
                assert eased.upper == pytest.approx(key.upper)
                assert eased.fore == pytest.approx(key.fore)
                assert eased.wrist_deg == pytest.approx(key.wrist_deg)
            start, end = arm_key(motion, side, 0.0), arm_key(motion, side, motion.period_s - 1e-9)
            assert end.fore == pytest.approx(start.fore, abs=1e-6)


def test_the_wrist_motion_bends_the_hand_by_70_degrees_both_ways():
    config = desk_scene('wrist')
    times = np.arange(0.0, MOTIONS['wrist'].period_s, 1.0 / 30.0)
    for side in Side:
        bends = [_bend_deg(motion_pose(_plan('sitting'), config, t).joints, side) for t in times]
        assert max(bends) == pytest.approx(WRIST_BEND_MAX_DEG, abs=1.0)
        key_bends = [key.wrist_deg for key in MOTIONS['wrist'].arm(side)]
        assert min(key_bends) == -WRIST_BEND_MAX_DEG and max(key_bends) == WRIST_BEND_MAX_DEG


@pytest.fixture(scope='module')
def desk_frames():
    frames = {}
    for motion in ('cross', 'wave', 'face'):
        config = desk_scene(motion, n_frames=75).replace(warmup_s=0.3)
        frames[motion] = list(generate(config, labels=True))
    return frames


def test_desk_scenes_keep_the_person_in_view_at_desk_distance(desk_frames):
    for frames in desk_frames.values():
        for sim in frames:
            assert len(sim.frame.skeletons) == 1
            body = next(iter(sim.truth.bodies.values()))
            assert 0.8 <= body.joints[Joint.SPINE_BASE, 2] <= 1.5
            pelvis_depth = np.median(sim.frame.depth[sim.frame.body_index == 0]) / 1000.0
            assert 0.8 <= pelvis_depth <= 1.5
            head_uv = sim.frame.intrinsics.project(body.joints[Joint.HEAD])
            assert 0 <= head_uv[1] < sim.frame.intrinsics.height


def test_hands_in_front_of_the_body_are_inferred_in_desk_motions(desk_frames):
    # One row per scored hand: hand state, wrist state, in front of the body or hidden.
    rows = np.array([(skeleton.states[ARMS[side].hand], skeleton.states[ARMS[side].wrist],
                      hand.front_overlap >= ENTER_OVERLAP or hand.hidden, sim.truth.warmup)
                     for frames in desk_frames.values() for sim in frames
                     for skeleton in sim.frame.skeletons
                     for side, hand in sim.truth.bodies[skeleton.body_id].hands.items()])
    hand_state, wrist_state, in_front, warmup = rows.T
    assert np.all(hand_state[warmup == 1] == TrackingState.TRACKED)
    scored = warmup == 0
    flagged = scored & (in_front == 1)
    assert np.all(hand_state[flagged] == TrackingState.INFERRED)
    assert np.all(wrist_state[flagged] == TrackingState.INFERRED)
    # Crossed arms and a hand at the face are in front of the body; a wave is beside it.
    assert np.count_nonzero(hand_state[scored] == TrackingState.INFERRED) > 60
    assert np.count_nonzero(hand_state[scored] == TrackingState.TRACKED) > 30


def test_the_visible_hand_centre_of_a_moving_hand_lies_on_its_pixels(desk_frames):
    inside, checked = 0, 0
    for frames in desk_frames.values():
        for sim in frames:
            intrinsics = sim.frame.intrinsics
            for body in sim.truth.bodies.values():
                for side, hand in body.hands.items():
                    mask = sim.labels == part_label(body.slot, HAND_PART[side])
                    assert mask.sum() == hand.visible_pixels
                    if hand.visible_pixels < 40:
                        continue
                    u, v = np.rint(intrinsics.project(hand.visible_centre)).astype(int)
                    rows, cols = np.nonzero(mask)
                    assert rows.min() <= v <= rows.max() and cols.min() <= u <= cols.max()
                    inside += bool(mask[v, u])
                    checked += 1
                    depth = sim.frame.depth[mask & (sim.frame.depth > 0)] / 1000.0
                    assert abs(np.median(depth) - hand.visible_centre[2]) < 0.03
    # A hand seen on both sides of its forearm has its centre between the two parts.
    assert checked > 100 and inside / checked > 0.9


def _segment_distance(point, start, end):
    segment = end - start
    along = np.clip((point - start) @ segment / (segment @ segment), 0.0, 1.0)
    return float(np.linalg.norm(point - (start + along * segment)))


@pytest.mark.parametrize('motion', sorted(name for name, motion in MOTIONS.items()
                                          if REST in (motion.left[0], motion.right[0])))
def test_a_sitting_persons_hands_at_rest_lie_on_the_thighs_not_in_them(motion):
    # At rest the palm faces down onto the thigh: the hand's centre lies at least its
    # half-thickness (its smallest semi-axis) above the thigh's surface, within 1 cm of it.
    config = desk_scene(motion, 'sitting')
    pose = motion_pose(_plan('sitting'), config, 0.0)
    for side, thigh_part in ((Side.LEFT, Part.THIGH_LEFT), (Side.RIGHT, Part.THIGH_RIGHT)):
        if MOTIONS[motion].arm(side)[0] != REST:
            continue
        hand, thigh = pose.parts[HAND_PART[side]], pose.parts[thigh_part]
        above = _segment_distance(hand.centre, thigh.start, thigh.end) - thigh.radius
        assert hand.semi.min() - 0.002 <= above <= hand.semi.min() + 0.01, (side, above)
