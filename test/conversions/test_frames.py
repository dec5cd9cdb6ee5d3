"""conversions.frames: a whole frame's messages decoded into the core's Frame (fuzzed)."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from kinhand_ros import conversions
from kinhand_ros.conversions import ConversionError
from kinhand_ros.core.types import Intrinsics

from .messages import FRAME_ID, FUZZ, good_depth, good_skeleton, raw_images, skeletons


@FUZZ
@given(st.lists(skeletons(), max_size=3), st.sampled_from((FRAME_ID, '', 'camera_link')),
       st.booleans())
def test_a_frame_is_decoded_finite_or_refused_with_a_known_code(bodies, depth_frame_id, check):
    depth_msg, _ = good_depth()
    depth_msg.header.frame_id = depth_frame_id
    intrinsics = Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3)
    try:
        decoded = conversions.frame_from_messages(5, depth_msg, bodies, None, intrinsics,
                                                  check)
    except ConversionError as error:
        assert error.code in {'no_skeleton', 'frame_id_mismatch'}
        if error.code == 'no_skeleton':
            assert not bodies
        else:
            assert check and depth_frame_id
        return
    assert len(decoded.frame.skeletons) == len(bodies) >= 1
    for body in decoded.frame.skeletons:
        assert np.all(np.isfinite(body.positions))
    assert decoded.frame_id == (depth_frame_id or FRAME_ID)


def test_depth_without_a_skeleton_is_refused():
    depth_msg, _ = good_depth()
    try:
        conversions.frame_from_messages(5, depth_msg, [], None, Intrinsics(300.0, 300.0, 2.0,
                                                                           1.5, 4, 3))
        raise AssertionError('a frame without skeleton was accepted')
    except ConversionError as error:
        assert error.code == 'no_skeleton'


def test_a_frame_id_disagreeing_between_skeleton_and_depth_names_both():
    depth_msg, _ = good_depth()
    skeleton = good_skeleton()
    skeleton.header.frame_id = 'camera_link'
    try:
        conversions.frame_from_messages(5, depth_msg, [skeleton], None,
                                        Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3))
        raise AssertionError('disagreeing frame_ids were accepted')
    except ConversionError as error:
        assert error.code == 'frame_id_mismatch'
        assert 'camera_link' in str(error) and FRAME_ID in str(error)


@FUZZ
@given(raw_images(), st.lists(skeletons(), max_size=2))
def test_a_bad_body_index_is_left_out_and_the_frame_still_decodes(index_msg, bodies):
    good, _ = good_depth()
    intrinsics = Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3)
    try:
        decoded = conversions.frame_from_messages(5, good, bodies or [good_skeleton()],
                                                  index_msg, intrinsics, False)
    except ConversionError as error:
        raise AssertionError(f'a bad body index refused the whole frame: {error}')
    if decoded.frame.body_index is None:
        assert any(p.startswith('body_index_') for p in decoded.problems)
    else:
        assert decoded.frame.body_index.shape == (3, 4)


@FUZZ
@given(st.lists(st.one_of(raw_images(), st.builds(lambda: good_depth()[0])), max_size=6),
       st.lists(skeletons(), max_size=4))
def test_a_good_frame_converts_the_same_after_any_bad_messages(images, bodies):
    intrinsics = Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3)
    depth_msg, array = good_depth()
    before = conversions.frame_from_messages(9, depth_msg, [good_skeleton()], None, intrinsics)
    for msg in images:
        try:
            conversions.frame_from_messages(8, msg, bodies, msg, intrinsics)
        except ConversionError:
            pass
    after = conversions.frame_from_messages(9, depth_msg, [good_skeleton()], None, intrinsics)
    np.testing.assert_array_equal(after.frame.depth, array)
    np.testing.assert_array_equal(after.frame.depth, before.frame.depth)
    np.testing.assert_array_equal(after.frame.skeletons[0].positions,
                                  before.frame.skeletons[0].positions)
    assert after.problems == before.problems == ()


def _same_input(left: conversions.FrameInput, right: conversions.FrameInput) -> None:
    np.testing.assert_array_equal(left.frame.depth, right.frame.depth)
    assert left.frame.depth_unit_m == right.frame.depth_unit_m
    if left.frame.body_index is None or right.frame.body_index is None:
        assert left.frame.body_index is right.frame.body_index is None
    else:
        np.testing.assert_array_equal(left.frame.body_index, right.frame.body_index)
    assert (left.frame_id, left.problems) == (right.frame_id, right.problems)
    for mine, theirs in zip(left.frame.skeletons, right.frame.skeletons, strict=True):
        np.testing.assert_array_equal(mine.positions, theirs.positions)
        np.testing.assert_array_equal(mine.states, theirs.states)


@FUZZ
@given(st.one_of(raw_images(), st.builds(lambda: good_depth()[0])),
       st.one_of(st.none(), raw_images()), st.lists(skeletons(), max_size=3))
def test_images_decoded_on_arrival_give_the_frame_or_the_refusal_of_the_messages(
        depth_msg, index_msg, bodies):
    intrinsics = Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3)
    early_index = None if index_msg is None else conversions.decode_body_index(index_msg)
    outcomes = []
    for depth, index in ((depth_msg, index_msg), (conversions.decode_depth(depth_msg),
                                                  early_index)):
        try:
            outcomes.append(conversions.frame_from_messages(3, depth, bodies, index,
                                                            intrinsics, False))
        except ConversionError as error:
            outcomes.append((error.code, str(error)))
    from_messages, decoded_early = outcomes
    if isinstance(from_messages, tuple):
        assert decoded_early == from_messages
    else:
        _same_input(decoded_early, from_messages)


def test_a_refused_depth_image_is_refused_again_by_each_frame_it_pairs_with():
    depth_msg, _ = good_depth()
    depth_msg.encoding = 'rgb8'
    decoded = conversions.decode_depth(depth_msg)
    assert decoded.array is None and decoded.error.code == 'bad_encoding'
    intrinsics = Intrinsics(300.0, 300.0, 2.0, 1.5, 4, 3)
    for stamp in (1, 2):
        try:
            conversions.frame_from_messages(stamp, decoded, [good_skeleton()], None, intrinsics)
            raise AssertionError('a frame with a refused depth image was decoded')
        except ConversionError as error:
            assert error.code == 'bad_encoding' and 'rgb8' in str(error)
