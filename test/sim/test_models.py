"""The matrix's tracker and flying-pixel models do what they say, and share one rendering."""

import numpy as np
import pytest

from kinhand_ros.core.joints import ARMS, Side, TrackingState
from kinhand_ros.sim import SCENES, generate
from kinhand_ros.sim.motion import desk_scene
from kinhand_ros.sim.tracker import HAND_AXIS_SHARE

WALK = SCENES['out_of_plane'].replace(n_frames=60, warmup_s=0.3)
DESK = desk_scene('reach', n_frames=60).replace(warmup_s=0.3)


def _hands(config):
    """Per frame and side: (state, raw hand, raw wrist, truth hand, visible pixels, joints)."""
    rows = []
    for sim in generate(config):
        skeleton = sim.frame.skeletons[0]
        body = sim.truth.bodies[skeleton.body_id]
        for side in Side:
            arm = ARMS[side]
            rows.append((int(skeleton.states[arm.hand]), skeleton.positions[arm.hand].copy(),
                         skeleton.positions[arm.wrist].copy(), body.hands[side], side,
                         body.joints))
    return rows


@pytest.mark.parametrize('model', ['palm', 'knuckles'])
@pytest.mark.parametrize('base', [WALK, DESK], ids=['walk', 'desk'])
def test_palm_and_knuckle_hands_lie_on_the_hand_axis_behind_the_visible_surface(model, base):
    behind = []
    for state, raw, _, hand, side, joints in _hands(base.replace(tracker_noise=False,
                                                                 tracker_hand_model=model)):
        if state != TrackingState.TRACKED or hand.visible_pixels < 30:
            continue
        arm = ARMS[side]
        wrist, tip = joints[arm.wrist], joints[arm.hand_tip]
        share = (raw - wrist) @ (tip - wrist) / ((tip - wrist) @ (tip - wrist))
        assert share == pytest.approx(HAND_AXIS_SHARE[model])
        assert np.linalg.norm(np.cross(raw - wrist, tip - wrist)) < 1e-9
        behind.append(np.linalg.norm(raw) - np.linalg.norm(hand.visible_centre))
    assert len(behind) > 20
    # Farther from the camera than the visible surface: the palm always; the knuckles on
    # most hands, hanging or reaching toward the camera (its fingers come nearer than its
    # knuckles). Only a hand sunk into the thigh, showing its top alone, had them in front.
    if model == 'palm':
        assert min(behind) > 0.0 and np.median(behind) > 0.01
    else:
        assert np.median(behind) > 0.01
    # The palm is toward the wrist, the knuckles toward the fingers, of the hand's centre.
    assert HAND_AXIS_SHARE['palm'] < 0.5 < HAND_AXIS_SHARE['knuckles']


def test_frozen_inferred_hands_hold_their_last_tracked_position():
    rows = _hands(WALK.replace(tracker_inferred_model='freeze'))
    episodes = 0
    for side in Side:
        mine = [row for row in rows if row[4] is side]
        for before, now in zip(mine, mine[1:]):
            if now[0] != TrackingState.INFERRED:
                continue
            # The first INFERRED frame repeats the last TRACKED one; the next ones repeat it.
            assert np.array_equal(now[1], before[1]) and np.array_equal(now[2], before[2])
            episodes += before[0] == TrackingState.TRACKED
    assert episodes >= 2


def test_close_inferred_hands_stay_near_the_truth_and_drifting_ones_do_not():
    errors = {}
    for model in ('close', 'drift'):
        rows = _hands(WALK.replace(tracker_inferred_model=model))
        errors[model] = [np.linalg.norm(row[1] - row[3].visible_centre) for row in rows
                         if row[0] == TrackingState.INFERRED and not row[3].hidden]
    assert len(errors['close']) > 20 and len(errors['close']) == len(errors['drift'])
    # Close: the TRACKED noise only (about 1.5 cm in 3D at 4 m); drift adds the pull.
    assert np.mean(errors['close']) < 0.02
    assert np.mean(errors['close']) < 0.6 * np.mean(errors['drift'])


def test_variants_share_one_rendering_byte_for_byte():
    base = WALK.replace(n_frames=20)
    variants = (base.replace(tracker_hand_model='palm'),
                base.replace(tracker_inferred_model='freeze', tracker_noise=False),
                base.replace(flying_model='mixed', flying_side='far', holes=False))
    together = list(generate(base, variants=variants))
    for index, variant in enumerate(variants):
        for shared, alone in zip(together, generate(variant)):
            frame = shared.variants[index]
            assert frame.depth.tobytes() == alone.frame.depth.tobytes()
            assert frame.body_index.tobytes() == alone.frame.body_index.tobytes()
            for mine, theirs in zip(frame.skeletons, alone.frame.skeletons):
                assert mine.positions.tobytes() == theirs.positions.tobytes()
                assert mine.states.tobytes() == theirs.states.tobytes()
    assert together[5].variants[2].depth.tobytes() != together[5].frame.depth.tobytes()
    with pytest.raises(ValueError, match='variant'):
        next(generate(base, variants=(base.replace(seed=5),)))


def _flying(config):
    """Return the noise-free depth (m) and the depth with the flying pixels (m)."""
    quiet = config.replace(n_frames=1, depth_noise=False, holes=False)
    clean = next(generate(quiet.replace(flying_pixels=False))).frame.depth / 1000.0
    return clean, next(generate(quiet)).frame.depth / 1000.0


@pytest.mark.parametrize('side', ['near', 'far', 'both'])
def test_mixed_flying_pixels_take_any_ratio_on_the_chosen_side(side):
    config = DESK.replace(flying_model='mixed', flying_side=side, flying_share=1.0)
    clean, flying = _flying(config)
    rows, cols = np.nonzero(np.abs(flying - clean) > 0.0015)
    ratios, moved_back = [], []
    for v, u in zip(rows, cols):
        patch = clean[max(v - 1, 0):v + 2, max(u - 1, 0):u + 2]
        own, near, far = clean[v, u], patch.min(), patch.max()
        if far - near < 0.3:
            continue
        other = far if own - near < far - own else near
        ratios.append((flying[v, u] - own) / (other - own))
        moved_back.append(flying[v, u] > own)
    ratios = np.array(ratios)
    assert len(ratios) > 200
    assert ratios.min() > -0.01 and ratios.max() < 1.01
    # Uniform 0-1: every tenth of the range is taken, not only the midpoint.
    counts = np.histogram(ratios, bins=10, range=(0.0, 1.0))[0]
    assert counts.min() > 0.04 * len(ratios)
    back = np.mean(moved_back)
    assert {'near': back == 1.0, 'far': back == 0.0, 'both': 0.2 < back < 0.8}[side]


def test_wide_flying_pixels_reach_past_the_first_pixel_of_an_edge():
    narrow = DESK.replace(flying_model='mixed', flying_share=1.0)
    counts = []
    for config in (narrow, narrow.replace(flying_width_px=2)):
        clean, flying = _flying(config)
        counts.append(int(np.count_nonzero(np.abs(flying - clean) > 0.0015)))
    assert counts[1] > 1.5 * counts[0]


def test_unknown_models_are_refused():
    for changes in ({'tracker_hand_model': 'wrist'}, {'tracker_inferred_model': 'jump'},
                    {'flying_model': 'blur'}, {'flying_side': 'up'}, {'flying_width_px': 0},
                    {'flying_share': 1.5}, {'motion': 'dance'}, {'posture': 'lying'}):
        with pytest.raises(ValueError):
            SCENES['paper'].replace(**changes).validate()
