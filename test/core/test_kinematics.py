"""Tests of kinhand_ros.core.kinematics: eq. 8-10, the 3D generalisation, forearm length."""

import numpy as np
import pytest

from kinhand_ros.core import kinematics
from kinhand_ros.core.joints import Joint


def facing_skeleton(rotation: np.ndarray = np.eye(3), origin=(0.0, 0.0, 3.0)) -> np.ndarray:
    """Joint positions of a person facing the camera (optionally turned by ``rotation``)."""
    local = np.zeros((25, 3))
    local[Joint.SPINE_BASE] = (0.0, 0.3, 0.0)
    local[Joint.SPINE_MID] = (0.0, 0.0, 0.0)
    local[Joint.SPINE_SHOULDER] = (0.0, -0.25, 0.0)
    local[Joint.NECK] = (0.0, -0.32, 0.0)
    local[Joint.SHOULDER_LEFT] = (0.18, -0.22, 0.0)
    local[Joint.SHOULDER_RIGHT] = (-0.18, -0.22, 0.0)
    return local @ rotation.T + np.asarray(origin)


def rotation_y(degrees: float) -> np.ndarray:
    angle = np.radians(degrees)
    return np.array([[np.cos(angle), 0, np.sin(angle)], [0, 1, 0],
                     [-np.sin(angle), 0, np.cos(angle)]])


def test_paper_wrist_matches_hand_computed_values():
    wrist = kinematics.paper_wrist(np.array([0.1, 0.2, 3.0]), np.radians(30), np.radians(50),
                                   0.25)
    # beta - alpha = 20 deg: y + 0.25 cos 20, z + 0.25 sin 20, x unchanged (eq. 10).
    np.testing.assert_allclose(wrist, [0.1, 0.4349232, 3.0855050], atol=1e-6)


def test_paper_angles_invert_eq_8_to_10():
    shoulder = np.array([0.2, -0.3, 3.0])
    alpha, beta = np.radians(25.0), np.radians(-40.0)
    elbow = shoulder + 0.3 * np.array([0.0, np.cos(alpha), -np.sin(alpha)])
    wrist = kinematics.paper_wrist(elbow, alpha, beta, 0.26)
    assert kinematics.paper_upper_arm_angle(shoulder, elbow) == pytest.approx(alpha)
    assert kinematics.paper_forearm_angle(shoulder, elbow, wrist) == pytest.approx(beta)
    assert np.linalg.norm(wrist - elbow) == pytest.approx(0.26)


def test_body_axes_of_a_person_facing_the_camera_are_the_optical_axes():
    axes = kinematics.body_axes(facing_skeleton())
    np.testing.assert_allclose(axes, [[1, 0, 0], [0, 1, 0], [0, 0, -1]], atol=1e-12)


def test_generalised_kinematics_equal_the_paper_in_its_plane():
    positions = facing_skeleton()
    axes = kinematics.body_axes(positions)
    shoulder = positions[Joint.SHOULDER_LEFT]
    alpha, beta = np.radians(-20.0), np.radians(35.0)
    elbow = shoulder + 0.3 * np.array([0.0, np.cos(alpha), -np.sin(alpha)])
    assert kinematics.upper_arm_angle(shoulder, elbow, axes) == pytest.approx(alpha)
    local = kinematics.beta_to_local(shoulder, elbow, beta, axes)
    frame = kinematics.upper_arm_frame(shoulder, elbow, axes)
    wrist = kinematics.wrist_from_local(elbow, frame, local, 0.25)
    np.testing.assert_allclose(wrist, kinematics.paper_wrist(elbow, alpha, beta, 0.25),
                               atol=1e-12)


def test_out_of_plane_forearm_matches_hand_computed_values():
    # Upper arm straight down, forearm pointing across the body (along lateral x).
    axes = kinematics.body_axes(facing_skeleton())
    shoulder, elbow = np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.3, 2.0])
    frame = kinematics.upper_arm_frame(shoulder, elbow, axes)
    np.testing.assert_allclose(frame, [[0, 1, 0], [1, 0, 0], [0, 0, -1]], atol=1e-12)
    wrist = kinematics.wrist_from_local(elbow, frame, np.array([0.6, 0.8, 0.0]), 0.25)
    np.testing.assert_allclose(wrist, [0.2, 0.45, 2.0], atol=1e-12)
    # The paper's eq. 10 would have kept x: the generalisation does not.
    assert wrist[0] != pytest.approx(elbow[0])


def test_local_direction_is_invariant_to_the_body_turning():
    upright, turned = facing_skeleton(), facing_skeleton(rotation_y(40.0))
    rotation = rotation_y(40.0)
    origin = np.array([0.0, 0.0, 3.0])
    shoulder = upright[Joint.SHOULDER_RIGHT]
    elbow = shoulder + np.array([0.05, 0.28, -0.08])
    wrist = elbow + np.array([-0.12, 0.15, -0.16])
    local = kinematics.forearm_local(
        kinematics.upper_arm_frame(shoulder, elbow, kinematics.body_axes(upright)), elbow, wrist)

    def turn(point):
        return (point - origin) @ rotation.T + origin

    turned_frame = kinematics.upper_arm_frame(turn(shoulder), turn(elbow),
                                              kinematics.body_axes(turned))
    predicted = kinematics.wrist_from_local(turn(elbow), turned_frame, local,
                                            float(np.linalg.norm(wrist - elbow)))
    np.testing.assert_allclose(predicted, turn(wrist), atol=1e-9)


def test_degenerate_upper_arm_has_no_frame():
    axes = kinematics.body_axes(facing_skeleton())
    point = np.array([0.1, 0.1, 2.0])
    assert kinematics.upper_arm_frame(point, point.copy(), axes) is None
    assert kinematics.unit(np.array([np.nan, 0.0, 0.0])) is None


def test_body_axes_survive_missing_joints():
    positions = np.full((25, 3), np.nan)
    axes = kinematics.body_axes(positions)
    assert np.all(np.isfinite(axes))
    np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-12)


def test_forearm_length_is_robust_to_outliers():
    estimator = kinematics.ForearmLengthEstimator(min_samples=5)
    elbow = np.zeros(3)
    for length in (0.25, 0.26, 0.24, 0.25):
        estimator.add(elbow, np.array([0.0, length, 0.0]))
    assert estimator.length() is None
    assert not estimator.add(elbow, np.array([0.0, 0.9, 0.0]))  # implausible: rejected
    estimator.add(elbow, np.array([0.0, 0.40, 0.0]))           # plausible but wrong
    estimator.add(elbow, np.array([0.0, 0.25, 0.0]))
    assert estimator.count == 6
    assert estimator.length() == pytest.approx(0.25)
    restored = kinematics.ForearmLengthEstimator(min_samples=5)
    restored.load_dict(estimator.to_dict())
    assert restored.length() == pytest.approx(0.25)


def test_forearm_length_is_trusted_only_after_a_second_of_tracked_frames():
    estimator = kinematics.ForearmLengthEstimator(min_samples=5)
    elbow = np.zeros(3)
    for _ in range(kinematics.TRUSTED_LENGTH_SAMPLES - 1):
        estimator.add(elbow, np.array([0.0, 0.25, 0.0]))
    assert estimator.length() == pytest.approx(0.25)
    assert estimator.trusted_length() is None
    estimator.add(elbow, np.array([0.0, 0.25, 0.0]))
    assert estimator.trusted_length() == pytest.approx(0.25)


def numpy_unit(vector):
    """``unit`` as written in numpy before it was compiled."""
    norm = float(np.sqrt(vector.dot(vector)))
    return None if not np.isfinite(norm) or norm < 1e-9 else vector / norm


def numpy_body_axes(positions):
    """``body_axes`` as written in numpy before it was compiled."""
    lateral = numpy_unit(positions[Joint.SHOULDER_LEFT] - positions[Joint.SHOULDER_RIGHT])
    if lateral is None:
        lateral = np.array([1.0, 0.0, 0.0])
    down = positions[Joint.SPINE_BASE] - positions[Joint.SPINE_SHOULDER]
    down = numpy_unit(down - np.dot(down, lateral) * lateral) if np.all(
        np.isfinite(down)) else None
    if down is None:
        down = numpy_unit(np.array([0.0, 1.0, 0.0]) - lateral[1] * lateral)
        if down is None:
            down = np.array([0.0, 0.0, 1.0])
    return np.array([lateral, down, np.cross(down, lateral)])


def numpy_upper_arm_frame(shoulder, elbow, axes):
    along = numpy_unit(elbow - shoulder)
    if along is None:
        return None
    side = numpy_unit(axes[0] - np.dot(axes[0], along) * along)
    if side is None:
        side = numpy_unit(axes[2] - np.dot(axes[2], along) * along)
        if side is None:
            return None
    return np.array([along, side, np.cross(along, side)])


def test_the_compiled_axes_frame_and_angle_equal_their_numpy_versions():
    rng = np.random.default_rng(6)
    for trial in range(2000):
        positions = rng.normal(size=(25, 3)) + (0.0, 0.0, 3.0)
        if trial % 7 == 0:
            positions[Joint.SHOULDER_LEFT] = positions[Joint.SHOULDER_RIGHT]   # degenerate
        if trial % 11 == 0:
            positions[Joint.SPINE_BASE, 1] = np.nan
        axes = kinematics.body_axes(positions)
        np.testing.assert_allclose(axes, numpy_body_axes(positions), rtol=0, atol=1e-14)
        shoulder, elbow = positions[Joint.SHOULDER_LEFT], positions[Joint.ELBOW_LEFT]
        if trial % 13 == 0:
            elbow = shoulder.copy()
        frame, want = kinematics.upper_arm_frame(shoulder, elbow, axes), numpy_upper_arm_frame(
            shoulder, elbow, axes)
        assert (frame is None) == (want is None), trial
        if frame is not None:
            np.testing.assert_allclose(frame, want, rtol=0, atol=1e-14)
        upper = elbow - shoulder
        alpha = kinematics.upper_arm_angle(shoulder, elbow, axes)
        assert abs(alpha - float(np.arctan2(
            np.dot(upper, axes[2]), np.dot(upper, axes[1])))) <= 1e-14
        # The one-call frame and angle are the two calls' own, bit for bit.
        both_frame, both_alpha = kinematics.upper_arm(shoulder, elbow, axes)
        assert both_alpha == alpha
        assert (both_frame is None) == (frame is None)
        if frame is not None:
            assert both_frame.tobytes() == frame.tobytes()


def test_forearm_spread_is_the_scatter_of_the_tracked_lengths():
    estimator = kinematics.ForearmLengthEstimator(min_samples=5)
    lengths = [0.25, 0.26, 0.24, 0.25]
    assert all(estimator.add(np.zeros(3), np.array([0.0, length, 0.0])) for length in lengths)
    assert estimator.spread() is None
    estimator.add(np.zeros(3), np.array([0.0, 0.35, 0.0]))
    deviations = np.abs(np.array([0.25, 0.26, 0.24, 0.25, 0.35]) - 0.25)
    assert estimator.spread() == pytest.approx(np.quantile(deviations, 0.9))
    assert estimator.spread(0.5) == pytest.approx(0.01)


def test_the_kept_length_and_spread_follow_every_new_sample():
    estimator = kinematics.ForearmLengthEstimator(min_samples=3)
    elbow = np.zeros(3)
    for length in (0.25, 0.25, 0.25):
        estimator.add(elbow, np.array([0.0, length, 0.0]))
    assert estimator.length() == 0.25 and estimator.spread() == 0.0
    for length in (0.30, 0.30):
        estimator.add(elbow, np.array([0.0, length, 0.0]))
        assert estimator.length() == estimator._samples.median()
        assert estimator.spread() == estimator._samples.deviation_quantile(
            estimator.length(), 0.9)
    assert estimator.length() == 0.25
    assert estimator.spread() == pytest.approx(0.05)
    estimator.add(elbow, np.array([0.0, 0.30, 0.0]))
    assert estimator.length() == pytest.approx(0.275)
    estimator.min_samples = 10              # the corrector sets it from its config
    assert estimator.length() is None and estimator.spread() is None
    estimator.min_samples = 3
    estimator.load_dict({'samples': [0.2, 0.2, 0.2]})
    assert estimator.length() == 0.2 and estimator.spread() == 0.0

def test_the_compiled_wrist_from_local_is_numpys_bit_for_bit():
    rng = np.random.default_rng(8)
    for trial in range(3000):
        frame = (rng.normal(size=(3, 3)) if trial % 2 else kinematics.upper_arm_frame(
            rng.normal(size=3), rng.normal(size=3), np.eye(3)))
        local = rng.normal(size=3)
        if trial % 3:
            local /= np.linalg.norm(local)
        elbow, length = rng.normal(size=3) * 2.0, float(rng.uniform(0.1, 0.4))
        direction = kinematics.unit(frame.T @ local)
        wrist = kinematics.wrist_from_local(elbow, frame, local, length)
        np.testing.assert_array_equal(wrist, elbow + length * direction)
        assert np.signbit(wrist).tolist() == np.signbit(elbow + length * direction).tolist()
    assert kinematics.wrist_from_local(np.zeros(3), np.eye(3), np.zeros(3), 0.3) is None
    assert kinematics.wrist_from_local(np.zeros(3), np.eye(3), np.array([np.nan, 0, 0]),
                                       0.3) is None
