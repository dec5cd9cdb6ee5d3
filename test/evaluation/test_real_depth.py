"""The real-depth evaluation: its rules on made-up arrays, and UTD-MHAD subject 1 (part
of it) offline.

The data tests need ``../shared/data/utd_mhad`` beside the repository (or the folder named
by ``KINHAND_REAL_DEPTH``) and skip with a message where it is absent. They check the
converter's invariants and that the report is complete; the corrector's accuracy targets
are not asserted here.
"""

import json
import os
import pathlib

import numpy as np
import pytest

from kinhand_ros.core.joints import ARMS, Joint, Side, TrackingState
from kinhand_ros.evaluation import real_depth
from kinhand_ros.evaluation.real_depth import convert, reference, scene, source
from kinhand_ros.sim.bag import read_frames, read_truth

DATA_DIR = pathlib.Path(os.environ.get('KINHAND_REAL_DEPTH', real_depth.DEFAULT_DIR))
SUBJECT = 1
# Part of subject 1 (about 400 frames), to keep the test short: one-arm and two-arm
# actions, hands in front of the torso (clap, arm cross, boxing, push).
ACTIONS = (2, 4, 6, 9, 13, 18)

needs_data = pytest.mark.skipif(
    not source.subject_file(DATA_DIR, SUBJECT).is_file(),
    reason=f'UTD-MHAD subject {SUBJECT} is not in {DATA_DIR} (set KINHAND_REAL_DEPTH to '
           'the folder holding utd_mhad_s1.npz to run this test)')


@pytest.fixture(scope='module')
def evaluated(tmp_path_factory):
    out = tmp_path_factory.mktemp('real_depth')
    result, text = real_depth.evaluate_subjects(DATA_DIR, [SUBJECT], out, offline=True,
                                                actions=ACTIONS)
    bag = convert.subject_bag(DATA_DIR, SUBJECT, ACTIONS)
    return result, text, bag


@needs_data
def test_lag_is_measured_and_the_skeleton_runs_ahead(evaluated):
    _, _, bag = evaluated
    info = convert.read_info(bag)
    candidates = list(info['lag_candidates'])
    for lag, scores in zip(info['lags'], info['lag_scores']):
        assert scores[candidates.index(lag)] == scores.min()
        assert lag in (1, 2)  # the README's measurement: f - 2 mostly, else f - 1
        assert scores[candidates.index(lag)] < scores[candidates.index(0)]
    # Pairing drops the first `lag` depth frames of each action, nothing else.
    with np.load(source.subject_file(DATA_DIR, SUBJECT)) as data:
        lengths = [len(data[f'depth_a{a}_s{SUBJECT}_t1']) for a in ACTIONS]
    assert read_truth(bag).n_frames == sum(lengths) - int(info['lags'].sum())


@needs_data
def test_unmirrored_left_hand_lands_on_the_left_arm():
    camera = source.intrinsics()
    sequence = next(source.read_subject(DATA_DIR, SUBJECT, (2,), {2: 2}))
    distances, swapped = [], []
    for depth, joints in zip(sequence.depth, sequence.joints):
        arm = [Joint.ELBOW_LEFT, Joint.WRIST_LEFT, Joint.HAND_LEFT]
        distances.append(source.surface_distance(depth, joints[arm], camera))
        # Sides swapped (mirror left for right about the image): off the arm.
        mirrored = joints[[Joint.ELBOW_RIGHT, Joint.WRIST_RIGHT, Joint.HAND_RIGHT]].copy()
        mirrored[:, 0] = 2 * joints[Joint.SPINE_MID, 0] - mirrored[:, 0]
        swapped.append(source.surface_distance(depth, mirrored, camera))
        # Facing the camera, the person's left shoulder is at the image's right.
        u_left = camera.project(joints[Joint.SHOULDER_LEFT])[0]
        assert u_left > camera.project(joints[Joint.SHOULDER_RIGHT])[0]
    distances, swapped = np.array(distances), np.array(swapped)
    # Joints lie inside the body, a few centimetres behind its surface.
    assert np.median(distances) < 0.05
    assert np.mean(distances[:, 2] < 0.06) > 0.9
    assert np.median(swapped[:, 2]) > 2 * np.median(distances[:, 2])


@needs_data
def test_inferred_hands_and_wrists_are_plausible(evaluated):
    _, _, bag = evaluated
    truth, info = read_truth(bag), convert.read_info(bag)
    after = ~truth.warmup
    assert (truth.raw_states[truth.warmup, 0] != TrackingState.INFERRED).all()
    with_wrist = []
    for s, side in enumerate((Side.LEFT, Side.RIGHT)):
        arm = ARMS[side]
        hand = truth.raw_states[after, 0, arm.hand] == TrackingState.INFERRED
        wrist = truth.raw_states[after, 0, arm.wrist] == TrackingState.INFERRED
        assert 0.05 < hand.mean() < 0.5
        assert not (wrist & ~hand).any()  # the wrist goes INFERRED only with its hand
        # Within one INFERRED episode the wrist does one thing throughout.
        edges = np.flatnonzero(np.diff(np.concatenate([[0], hand.astype(int), [0]])))
        for start, end in zip(edges[::2], edges[1::2]):
            assert len(set(wrist[start:end])) == 1
            with_wrist.append(bool(wrist[start]))
        assert (info['cause'][after, s][hand] != scene.CAUSE_NONE).all()
        # A TRACKED hand is the SDK's; an INFERRED one was moved or frozen.
        tracked = truth.raw_states[:, 0, arm.hand] == TrackingState.TRACKED
        np.testing.assert_array_equal(truth.raw_positions[tracked, 0, arm.hand],
                                      truth.joints[tracked, 0, arm.hand])
    assert len(with_wrist) >= 10 and np.mean(with_wrist) > 0.5  # "usually" (p = 0.8)
    causes = info['cause'][after]
    assert (causes == scene.CAUSE_FRONT).any() and (causes == scene.CAUSE_DROPOUT).any()


@needs_data
def test_tracker_model_is_seeded_and_deterministic(evaluated):
    _, _, bag = evaluated
    truth, info = read_truth(bag), convert.read_info(bag)
    first = scene.tracker_output(truth.joints[:, 0], info['front'], convert.FPS, 5)
    again = scene.tracker_output(truth.joints[:, 0], info['front'], convert.FPS, 5)
    other = scene.tracker_output(truth.joints[:, 0], info['front'], convert.FPS, 6)
    np.testing.assert_array_equal(first.positions, again.positions)
    np.testing.assert_array_equal(first.states, again.states)
    assert not np.array_equal(first.states, other.states)


@needs_data
def test_frames_look_like_a_live_kinect(evaluated):
    _, _, bag = evaluated
    frame = next(iter(read_frames(bag)))
    person = frame.body_index == 0
    assert set(np.unique(frame.body_index)) == {0, 255}
    assert frame.intrinsics.width == 320 and frame.intrinsics.cx == pytest.approx(159.0)
    background = frame.depth[~person & (frame.depth > 0)] * frame.depth_unit_m
    assert background.size > 0.9 * (~person).sum()
    assert 2.0 < background.min() and background.max() < 4.2
    assert (frame.depth[person] > 0).all()


@needs_data
def test_references_exist_and_every_exclusion_is_counted(evaluated):
    result, _, bag = evaluated
    truth = read_truth(bag)
    after = ~truth.warmup
    has_reference = np.isfinite(truth.hand_centre[after, 0]).all(axis=-1)
    assert has_reference.mean() > 0.85
    hands, excluded = result['hands'], result['excluded_no_reference']
    scored = hands['raw']['n_tracked'] + hands['raw']['n_inferred']
    assert scored + excluded['tracked'] + excluded['inferred'] == result['n_rows']
    assert excluded['tracked'] + excluded['inferred'] == int((~has_reference).sum())
    assert hands['corrected']['n_tracked'] == hands['raw']['n_tracked']


@needs_data
def test_report_fields_are_finite_and_written(evaluated):
    result, text, _ = evaluated
    for source_ in ('raw', 'corrected'):
        for state in ('tracked', 'inferred'):
            assert np.isfinite(result['hands'][source_][state])
            for figure in ('mean', 'p95'):
                assert np.isfinite(result['wrists'][state][source_][figure])
    assert set(result['by_action']) == {f'{a} {source.ACTIONS[a - 1]}' for a in ACTIONS}
    assert set(result['by_arm']) == {'left', 'right'}
    written = json.loads(pathlib.Path(result['files']['json']).read_text())
    assert written['lags'] == result['lags']
    assert written['seed'] == real_depth.DEFAULT_SEED and written['inferred_model'] == 'pulled'
    assert pathlib.Path(result['files']['plot']).stat().st_size > 10_000
    assert 'by action' in text and 'push' in text


def test_the_seed_option_reaches_the_converter(monkeypatch, tmp_path):
    from kinhand_ros.evaluation.__main__ import main
    seen = {}

    def evaluate(data_dir, subjects, out_dir, **options):
        seen.update(options, subjects=subjects)
        return {'files': {}}, ''
    monkeypatch.setattr(real_depth, 'evaluate_subjects', evaluate)
    monkeypatch.setattr(real_depth, 'missing_subjects', lambda data_dir, subjects: [])
    assert main(['--real-depth', str(tmp_path), '--subjects', '2', '--seed', '21',
                 '--offline', '--out', str(tmp_path)]) == 0
    assert seen['seed'] == 21 and seen['subjects'] == [2]
    assert main(['--real-depth', str(tmp_path), '--offline', '--out', str(tmp_path)]) == 0
    assert seen['seed'] == real_depth.DEFAULT_SEED and seen['inferred_model'] == 'pulled'
    assert main(['--real-depth', str(tmp_path), '--inferred-model', 'loose', '--offline',
                 '--out', str(tmp_path)]) == 0
    assert seen['inferred_model'] == 'loose'


def _flat_person(camera, torso_m=2.9):
    """A person-only depth image: a torso rectangle at ``torso_m``, nothing else."""
    depth = np.zeros((camera.height, camera.width), np.uint16)
    depth[60:200, 120:200] = int(torso_m * 1000)
    return depth


def test_reference_hand_keeps_the_hand_and_leaves_the_torso_out():
    camera = source.intrinsics()
    depth = _flat_person(camera)
    # A forearm and hand held 0.3 m in front of the torso, pointing down the image.
    depth[100:130, 150:160] = 2600  # forearm, above (before) the wrist
    depth[130:150, 148:162] = 2580  # hand (13 cm wide), beyond the wrist
    wrist = camera.back_project(155.0, 130.0, 2.60)
    hand = camera.back_project(155.0, 139.0, 2.59)
    found = reference.reference_hand(depth, wrist, hand, camera)
    rows, cols = np.mgrid[130:150, 148:162]
    expected = camera.back_project(cols, rows, np.full(rows.shape, 2.58)).reshape(-1, 3)
    assert found.pixels == rows.size
    np.testing.assert_allclose(found.centre, expected.mean(axis=0), atol=1e-9)


def test_no_reference_where_too_few_hand_pixels():
    camera = source.intrinsics()
    depth = _flat_person(camera)
    depth[130:133, 150:153] = 2580  # 9 pixels of hand only
    wrist = camera.back_project(151.0, 129.0, 2.60)
    hand = camera.back_project(151.0, 131.0, 2.59)
    found = reference.reference_hand(depth, wrist, hand, camera)
    assert found.pixels < reference.MIN_PIXELS
    assert np.isnan(found.centre).all()


def test_the_skeleton_is_unmirrored_into_the_optical_frame_and_v2_order():
    skeleton = np.arange(20 * 3, dtype=np.float32).reshape(1, 20, 3) / 10.0
    optical = source.to_optical(skeleton)[0]
    sdk = skeleton[0].astype(np.float64) * np.array([-1.0, -1.0, 1.0])
    np.testing.assert_allclose(optical[Joint.SPINE_BASE], sdk[3])
    np.testing.assert_allclose(optical[Joint.SPINE_SHOULDER], sdk[1])
    np.testing.assert_allclose(optical[Joint.HAND_LEFT], sdk[7])
    np.testing.assert_allclose(optical[Joint.FOOT_RIGHT], sdk[19])
    np.testing.assert_allclose(optical[Joint.NECK], sdk[1] + (sdk[0] - sdk[1]) / 3.0)
    states = source.base_states()
    assert states[Joint.HAND_TIP_LEFT] == TrackingState.NOT_TRACKED
    assert states[Joint.HAND_LEFT] == TrackingState.TRACKED


def test_inferred_hands_freeze_or_drift_toward_the_hip():
    n_frames = 200
    joints = np.zeros((n_frames, 25, 3))
    joints[:, :, 2] = 2.9
    joints[:, Joint.HAND_LEFT, 1] = np.linspace(-0.3, 0.3, n_frames)  # the hand moves down
    joints[:, Joint.HIP_LEFT] = (0.1, 0.0, 2.9)
    front = np.zeros((n_frames, 2, 2), bool)
    front[60:120, 0] = True  # the left hand in front of the torso for 2 s
    modes = set()
    for seed in range(8):
        out = scene.tracker_output(joints, front, 30.0, seed)
        hand = out.states[:, Joint.HAND_LEFT] == TrackingState.INFERRED
        assert hand[60:120].all() and not hand[:45].any()
        start = np.flatnonzero(hand)[0]
        episode = slice(start, start + int(np.argmin(np.append(hand[start:], False))))
        reported = out.positions[episode, Joint.HAND_LEFT]
        sdk = joints[episode, Joint.HAND_LEFT]
        modes.add(int(out.mode[start, 0]))
        if out.mode[start, 0] == scene.MODE_FREEZE:
            np.testing.assert_allclose(reported, np.broadcast_to(
                joints[start - 1, Joint.HAND_LEFT], reported.shape))
        else:
            hip = joints[episode, Joint.HIP_LEFT]
            share = np.linalg.norm(reported - sdk, axis=1) / np.linalg.norm(hip - sdk, axis=1)
            assert (np.diff(share) >= -1e-12).all() and share[-1] <= scene.DRIFT_SHARE[1]
    assert modes == {scene.MODE_FREEZE, scene.MODE_DRIFT}


def _guess_directions(model, seed):
    """The INFERRED episodes' wrist-to-hand guess directions against the SDK's, in degrees."""
    n_frames = 400
    rng = np.random.default_rng(0)
    joints = np.zeros((n_frames, 25, 3))
    joints[:, :, 2] = 2.9
    joints[:, Joint.HIP_LEFT] = (0.1, 0.0, 2.9)
    joints[:, Joint.WRIST_LEFT] = (0.3, -0.2, 2.8) + 0.01 * rng.standard_normal((n_frames, 3))
    joints[:, Joint.HAND_LEFT] = joints[:, Joint.WRIST_LEFT] + (0.05, -0.05, -0.02)
    front = np.zeros((n_frames, 2, 2), bool)
    for start in range(60, n_frames - 40, 60):
        front[start:start + 30, 0] = True
    out = scene.tracker_output(joints, front, 30.0, seed, model)
    both = ((out.states[:, Joint.HAND_LEFT] == TrackingState.INFERRED)
            & (out.states[:, Joint.WRIST_LEFT] == TrackingState.INFERRED))
    guess = out.positions[both, Joint.HAND_LEFT] - out.positions[both, Joint.WRIST_LEFT]
    sdk = joints[both, Joint.HAND_LEFT] - joints[both, Joint.WRIST_LEFT]
    cosine = (guess * sdk).sum(1) / np.linalg.norm(guess, axis=1) / np.linalg.norm(sdk, axis=1)
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))


def test_the_pulled_model_keeps_the_guess_direction_and_the_loose_one_does_not():
    pulled = np.concatenate([_guess_directions('pulled', seed) for seed in range(4)])
    loose = np.concatenate([_guess_directions('loose', seed) for seed in range(4)])
    assert pulled.size > 100 and loose.size > 100
    assert np.median(pulled) < 1.0          # hand and wrist pulled alike, or frozen alike
    assert np.median(loose) > 5.0           # each its own pull, and jitter
    again = scene.tracker_output(np.zeros((50, 25, 3)), np.ones((50, 2, 2), bool), 30.0, 3,
                                 'loose')
    same = scene.tracker_output(np.zeros((50, 25, 3)), np.ones((50, 2, 2), bool), 30.0, 3,
                                'loose')
    np.testing.assert_array_equal(again.positions, same.positions)
    with pytest.raises(ValueError, match='loose'):
        scene.tracker_output(np.zeros((5, 25, 3)), None, 30.0, 3, 'wobbly')
