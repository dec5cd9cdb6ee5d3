"""The scene generator: frame format, ground truth against the image, reproducibility."""

import cv2
import numpy as np
import pytest

from kinhand_ros.core.joints import ARMS, Joint, Side, TrackingState
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.sim import SCENES, SceneConfig, generate
from kinhand_ros.sim.person import HAND_PART
from kinhand_ros.sim.scene import NO_BODY, part_label
from kinhand_ros.sim.tracker import ENTER_OVERLAP

SHORT = SCENES['paper'].replace(n_frames=40, warmup_s=0.3)


@pytest.fixture(scope='module')
def paper_frames():
    return list(generate(SHORT, labels=True))


@pytest.fixture(scope='module')
def across_frames():
    return list(generate(SCENES['out_of_plane'].replace(n_frames=40, warmup_s=0.3),
                         labels=True))


def test_frame_matches_the_kinect_v2_format(paper_frames):
    frame = paper_frames[0].frame
    assert frame.depth.dtype == np.uint16 and frame.depth.shape == (424, 512)
    assert frame.body_index.dtype == np.uint8 and frame.body_index.shape == (424, 512)
    assert frame.depth_unit_m == 0.001
    assert frame.intrinsics == Intrinsics.kinect_v2()
    assert len(frame.skeletons) == 1
    body = frame.skeletons[0]
    assert set(np.unique(frame.body_index)) == {0, NO_BODY}
    assert frame.body_index_ids == {0: body.body_id}
    # Body pixels are about 4 m away at the start; the back wall is at 5.5 m.
    body_depth = np.median(frame.depth[frame.body_index == 0]) / 1000.0
    assert 3.6 < body_depth < 4.1
    stamps = [sim.frame.stamp_ns for sim in paper_frames[:3]]
    assert np.diff(stamps).tolist() == [33_333_333, 33_333_334]


def test_same_config_gives_identical_frames(paper_frames):
    again = list(generate(SHORT.replace(n_frames=5), labels=True))
    for first, second in zip(paper_frames, again):
        assert first.frame.depth.tobytes() == second.frame.depth.tobytes()
        assert first.frame.body_index.tobytes() == second.frame.body_index.tobytes()
        assert first.frame.skeletons[0].positions.tobytes() == \
            second.frame.skeletons[0].positions.tobytes()
        assert np.array_equal(first.frame.skeletons[0].states, second.frame.skeletons[0].states)
    other_seed = next(generate(SHORT.replace(n_frames=1, seed=99)))
    assert other_seed.frame.depth.tobytes() != paper_frames[0].frame.depth.tobytes()


def test_visible_hand_centre_reprojects_inside_the_hand_pixels(paper_frames, across_frames):
    inside, checked = 0, 0
    for sim in paper_frames + across_frames:
        intrinsics = sim.frame.intrinsics
        for body in sim.truth.bodies.values():
            for side, hand in body.hands.items():
                mask = sim.labels == part_label(body.slot, HAND_PART[side])
                assert hand.visible_pixels == int(mask.sum())
                assert hand.hidden == (hand.visible_pixels == 0)
                if hand.visible_pixels < 10:
                    continue
                u, v = np.rint(intrinsics.project(hand.visible_centre)).astype(int)
                rows, cols = np.nonzero(mask)
                assert np.min(np.hypot(rows - v, cols - u)) <= 2.0
                inside += bool(mask[v, u])
                checked += 1
                # The centre is the mean of the hand's surface points, so near the depth of
                # its inner pixels (the edge pixels may be flying pixels).
                inner = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
                depth = sim.frame.depth[inner & (sim.frame.depth > 0)]
                if depth.size >= 5:
                    assert abs(np.median(depth) / 1000.0 - hand.visible_centre[2]) < 0.03
    assert checked > 100
    assert inside / checked > 0.95


def test_depth_at_a_torso_joint_is_the_body_surface_in_front_of_it(paper_frames):
    for sim in paper_frames:
        body = sim.truth.bodies[sim.frame.skeletons[0].body_id]
        for joint in (Joint.SPINE_MID, Joint.SPINE_SHOULDER, Joint.HEAD, Joint.KNEE_LEFT):
            centre = body.joints[joint]
            u, v = np.rint(sim.frame.intrinsics.project(centre)).astype(int)
            assert sim.labels[v, u] // 32 == body.slot
            patch = sim.frame.depth[v - 2:v + 3, u - 2:u + 3].astype(float) / 1000.0
            surface = np.median(patch[patch > 0])
            # The surface lies in front of the joint centre, by less than a body's half depth.
            assert centre[2] - 0.16 < surface < centre[2]
            assert sim.frame.body_index[v, u] in (body.slot, NO_BODY)


def test_hands_in_front_of_the_body_are_inferred(across_frames):
    in_front = 0
    for sim in across_frames:
        skeleton = sim.frame.skeletons[0]
        body = sim.truth.bodies[skeleton.body_id]
        for side, hand in body.hands.items():
            state = skeleton.states[ARMS[side].hand]
            if sim.truth.warmup:
                assert state == TrackingState.TRACKED
            elif hand.front_overlap >= ENTER_OVERLAP or hand.hidden:
                assert state == TrackingState.INFERRED
                assert skeleton.states[ARMS[side].wrist] == TrackingState.INFERRED
                in_front += 1
            elif hand.front_overlap == 0.0 and hand.visible_pixels > 40:
                assert state == TrackingState.TRACKED
    assert in_front > 10


def test_inferred_hands_are_pulled_toward_the_body():
    config = SCENES['out_of_plane'].replace(n_frames=90, warmup_s=0.0)
    pulled, tracked = [], []
    for sim in generate(config):
        skeleton = sim.frame.skeletons[0]
        body = sim.truth.bodies[skeleton.body_id]
        spine = body.joints[Joint.SPINE_MID]
        for side, hand in body.hands.items():
            raw = skeleton.positions[ARMS[side].hand]
            gain = np.linalg.norm(hand.visible_centre - spine) - np.linalg.norm(raw - spine)
            if skeleton.states[ARMS[side].hand] == TrackingState.INFERRED:
                pulled.append(gain)
            else:
                tracked.append(gain)
    assert len(pulled) > 20 and len(tracked) > 20
    assert np.mean(pulled) > 0.03 > abs(np.mean(tracked))


def test_tracked_hand_follows_the_visible_surface_without_noise():
    config = SHORT.replace(n_frames=10, tracker_noise=False)
    for sim in generate(config):
        skeleton = sim.frame.skeletons[0]
        body = sim.truth.bodies[skeleton.body_id]
        for side, hand in body.hands.items():
            if skeleton.states[ARMS[side].hand] == TrackingState.TRACKED and not hand.hidden:
                offset = np.linalg.norm(skeleton.positions[ARMS[side].hand] - hand.visible_centre)
                assert offset < 0.01
        hands = {j for a in ARMS.values() for j in (a.wrist, a.hand, a.hand_tip, a.thumb)}
        other = [j for j in range(25) if j not in hands]
        assert np.allclose(skeleton.positions[other], body.joints[other])


def test_sensor_effects_can_be_switched_off(paper_frames):
    clean = next(generate(SHORT.replace(n_frames=1, depth_noise=False, flying_pixels=False,
                                        holes=False)))
    noisy = paper_frames[0]
    assert not np.any(clean.frame.depth == 0)
    assert np.mean(noisy.frame.depth == 0) > 0.005
    both = (noisy.frame.depth > 0)
    difference = (noisy.frame.depth.astype(float) - clean.frame.depth)[both] / 1000.0
    wall = (clean.frame.depth == 5500)[both]
    body = (clean.frame.body_index == 0)[both]
    # Axial noise grows with distance: several mm on the wall, less on the body at 4 m.
    wall_sigma = np.median(np.abs(difference[wall])) * 1.4826
    body_sigma = np.median(np.abs(difference[body])) * 1.4826
    assert 0.004 < wall_sigma < 0.012
    assert body_sigma < wall_sigma


def test_flying_pixels_lie_between_the_two_sides_of_an_edge():
    base = SHORT.replace(n_frames=1, depth_noise=False, holes=False)
    clean = next(generate(base.replace(flying_pixels=False))).frame.depth.astype(float)
    flying = next(generate(base)).frame.depth.astype(float)
    changed = np.nonzero(clean != flying)
    assert len(changed[0]) > 20
    for v, u in zip(*changed):
        patch = clean[max(v - 1, 0):v + 2, max(u - 1, 0):u + 2]
        assert patch.min() <= flying[v, u] <= patch.max()
        assert patch.max() - patch.min() >= 45


def test_two_bodies_are_reported_with_their_own_index_values():
    config = SCENES['two_bodies'].replace(n_frames=3)
    sim = list(generate(config))[-1]
    ids = {skeleton.body_id for skeleton in sim.frame.skeletons}
    assert len(ids) == 2
    assert set(sim.frame.body_index_ids.values()) == ids
    for value, body_id in sim.frame.body_index_ids.items():
        skeleton = next(s for s in sim.frame.skeletons if s.body_id == body_id)
        pixels = np.argwhere(sim.frame.body_index == value)
        u_mean = pixels[:, 1].mean()
        u_spine = sim.frame.intrinsics.project(skeleton.positions[Joint.SPINE_MID])[0]
        assert abs(u_mean - u_spine) < 15


def test_a_crossing_body_occludes_the_walker():
    config = SCENES['crossing'].replace(n_frames=100, crossing_start_s=0.3, warmup_s=0.0)
    frames = list(generate(config))
    walker = frames[0].frame.skeletons[0].body_id
    walker_pixels, occluded_joints, crossing_seen = [], [], False
    for sim in frames:
        value = next(k for k, v in sim.frame.body_index_ids.items() if v == walker)
        walker_pixels.append(int((sim.frame.body_index == value).sum()))
        skeleton = next(s for s in sim.frame.skeletons if s.body_id == walker)
        occluded_joints.append(int((skeleton.states[[Joint.SPINE_MID, Joint.SPINE_SHOULDER,
                                                     Joint.HIP_LEFT, Joint.HIP_RIGHT]]
                                    == TrackingState.INFERRED).sum()))
        crossing_seen |= len(sim.frame.skeletons) == 2
    assert crossing_seen
    # The passer-by hides most of the walker for a while, whose torso joints go INFERRED.
    assert min(walker_pixels) < 0.5 * max(walker_pixels)
    assert max(occluded_joints) >= 2


def test_invalid_configs_are_refused():
    with pytest.raises(ValueError, match='height_m'):
        next(generate(SceneConfig(height_m=2.3)))
    with pytest.raises(ValueError, match='bodies'):
        next(generate(SceneConfig(lateral_offsets_m=(0.0,) * 6, crossing=True)))


def test_config_round_trips_through_a_dict():
    config = SCENES['two_bodies']
    assert SceneConfig.from_dict(config.to_dict()) == config
    assert Side.LEFT in ARMS
