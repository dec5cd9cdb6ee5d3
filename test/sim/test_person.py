"""The walking person: proportions, feet on the floor, sides, the swing plane."""

import numpy as np
import pytest

from kinhand_ros.core.joints import ARMS, Joint, Side
from kinhand_ros.sim.config import SceneConfig
from kinhand_ros.sim.person import (ANKLE_HEIGHT, FOREARM, UPPER_ARM, BodyPlan, pose,
                                    root_position)

PLAN = BodyPlan(body_id=1, slot=0, height_m=1.8, start_x_m=0.0, start_z_m=4.0,
                velocity=(0.0, -0.5), heading_deg=0.0, stop_z_m=2.0, phase=0.0)


def _poses(config, times):
    return [pose(PLAN, config, t) for t in times]


def test_segment_lengths_stay_fixed_and_feet_touch_the_floor():
    config = SceneConfig()
    for body in _poses(config, np.linspace(0.0, 3.0, 25)):
        joints = body.joints
        for arm in ARMS.values():
            upper = np.linalg.norm(joints[arm.elbow] - joints[arm.shoulder])
            fore = np.linalg.norm(joints[arm.wrist] - joints[arm.elbow])
            assert upper == pytest.approx(UPPER_ARM * 1.8)
            assert fore == pytest.approx(FOREARM * 1.8)
        # y is down and the floor is y = camera height: the lower ankle stands on it.
        lowest = max(joints[Joint.ANKLE_LEFT, 1], joints[Joint.ANKLE_RIGHT, 1])
        assert config.camera_height_m - lowest == pytest.approx(ANKLE_HEIGHT * 1.8)
        head_top = joints[Joint.HEAD, 1] - 0.08 * 1.8
        assert config.camera_height_m - head_top == pytest.approx(1.8, abs=0.08)


def test_a_person_facing_the_camera_has_the_left_side_at_positive_x():
    joints = pose(PLAN, SceneConfig(), 0.0).joints
    assert joints[Joint.SHOULDER_LEFT, 0] > 0.1 > -0.1 > joints[Joint.SHOULDER_RIGHT, 0]
    assert joints[Joint.HEAD, 1] < joints[Joint.SPINE_BASE, 1]  # the head is up (y down)


def test_walks_toward_the_camera_and_stops():
    assert root_position(PLAN, 1.0) == (0.0, 3.5)
    assert root_position(PLAN, 10.0) == (0.0, 2.0)


def test_arms_swing_in_anti_phase():
    config = SceneConfig()
    quarter = config.swing_period_s / 4.0
    joints = pose(PLAN, config, quarter).joints
    left, right = ARMS[Side.LEFT], ARMS[Side.RIGHT]
    # At a quarter period the left hand is forward (nearer the camera), the right back.
    assert joints[left.hand, 2] < joints[Joint.SPINE_MID, 2] - 0.15
    assert joints[right.hand, 2] > joints[Joint.SPINE_MID, 2] + 0.05


def test_out_of_plane_swing_brings_the_forward_hand_across_the_body():
    quarter = SceneConfig().swing_period_s / 4.0
    in_plane = pose(PLAN, SceneConfig(), quarter).joints
    across = pose(PLAN, SceneConfig(out_of_plane_deg=30.0), quarter).joints
    left = ARMS[Side.LEFT]
    # In the Y-Z plane wrist and elbow share x (the paper's eq. 10); across, they do not.
    assert in_plane[left.wrist, 0] == pytest.approx(in_plane[left.elbow, 0], abs=1e-9)
    assert across[left.hand, 0] < in_plane[left.hand, 0] - 0.1
