"""StampSynchronizer: exact and approximate pairing, completeness, bounds, drops."""

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from kinhand_ros.sync import DROP_REASONS, StampSynchronizer

MS = 1_000_000
FRAME_NS = 33 * MS


def skeleton(stamp_ns, body_id):
    return ('skeleton', stamp_ns, body_id)


def depth(stamp_ns):
    return ('depth', stamp_ns)


def released_bodies(frames):
    return [(frame.stamp_ns, body_id) for frame in frames for body_id in frame.body_ids]


def test_first_frame_waits_for_the_next_stamp_then_frames_release_without_delay():
    sync = StampSynchronizer()
    assert sync.add_depth(0, depth(0), now_ns=0) == []
    assert sync.add_skeleton(0, 7, skeleton(0, 7), now_ns=1) == [], 'body count not known yet'
    frames = sync.add_skeleton(FRAME_NS, 7, skeleton(FRAME_NS, 7), now_ns=2)
    assert [frame.stamp_ns for frame in frames] == [0]
    assert frames[0].depth == depth(0) and frames[0].skeletons == (skeleton(0, 7),)
    # From now on the learned count (one body) completes a frame the moment it is whole.
    frames = sync.add_depth(FRAME_NS, depth(FRAME_NS), now_ns=3)
    assert [frame.stamp_ns for frame in frames] == [FRAME_NS]
    sync.add_depth(2 * FRAME_NS, depth(2 * FRAME_NS), now_ns=4)
    frames = sync.add_skeleton(2 * FRAME_NS, 7, skeleton(2 * FRAME_NS, 7), now_ns=5)
    assert [frame.stamp_ns for frame in frames] == [2 * FRAME_NS]
    assert sync.pending() == {'skeleton': 0, 'depth': 0, 'body_index': 0}
    assert not any(sync.drops.values())


def test_first_frame_is_released_by_the_bounded_wait():
    sync = StampSynchronizer(max_wait_ns=100 * MS)
    sync.add_skeleton(0, 1, skeleton(0, 1), now_ns=0)
    sync.add_depth(0, depth(0), now_ns=0)
    assert sync.poll(now_ns=99 * MS) == []
    frames = sync.poll(now_ns=100 * MS)
    assert len(frames) == 1 and frames[0].timed_out and frames[0].body_ids == (1,)


def test_several_bodies_release_together_once_all_arrived():
    sync = StampSynchronizer()
    for stamp in (0, FRAME_NS):
        sync.add_depth(stamp, depth(stamp), now_ns=stamp)
        sync.add_skeleton(stamp, 1, skeleton(stamp, 1), now_ns=stamp)
        sync.add_skeleton(stamp, 2, skeleton(stamp, 2), now_ns=stamp)
    # Stamp 0 was closed by stamp 1's skeletons; stamp 1 had both bodies of the learned count.
    assert sync.frames_released == 2
    stamp = 2 * FRAME_NS
    sync.add_depth(stamp, depth(stamp), now_ns=stamp)
    assert sync.add_skeleton(stamp, 1, skeleton(stamp, 1), now_ns=stamp) == []
    frames = sync.add_skeleton(stamp, 2, skeleton(stamp, 2), now_ns=stamp)
    assert len(frames) == 1 and set(frames[0].body_ids) == {1, 2}
    assert frames[0].skeletons == (skeleton(stamp, 1), skeleton(stamp, 2))


def test_a_body_entering_is_released_as_a_supplement_of_its_stamp():
    sync = StampSynchronizer()
    sync.add_depth(0, depth(0), 0)
    sync.add_skeleton(0, 1, skeleton(0, 1), 0)
    sync.add_skeleton(FRAME_NS, 1, skeleton(FRAME_NS, 1), 1)
    frames = sync.add_depth(FRAME_NS, depth(FRAME_NS), 2)
    assert [frame.body_ids for frame in frames] == [(1,)]
    frames = sync.add_skeleton(FRAME_NS, 2, skeleton(FRAME_NS, 2), 3)
    assert len(frames) == 1 and frames[0].supplement
    assert frames[0].body_ids == (2,) and frames[0].depth == depth(FRAME_NS)
    # The learned count is now two, so the next frame waits for both.
    stamp = 2 * FRAME_NS
    sync.add_depth(stamp, depth(stamp), 4)
    assert sync.add_skeleton(stamp, 1, skeleton(stamp, 1), 5) == []
    assert len(sync.add_skeleton(stamp, 2, skeleton(stamp, 2), 6)) == 1


def test_a_body_leaving_is_released_when_the_tracker_moves_on():
    sync = StampSynchronizer()
    for stamp in (0, FRAME_NS):
        sync.add_depth(stamp, depth(stamp), stamp)
        for body in (1, 2):
            sync.add_skeleton(stamp, body, skeleton(stamp, body), stamp)
    stamp = 2 * FRAME_NS
    sync.add_depth(stamp, depth(stamp), stamp)
    assert sync.add_skeleton(stamp, 1, skeleton(stamp, 1), stamp) == []
    frames = sync.add_skeleton(3 * FRAME_NS, 1, skeleton(3 * FRAME_NS, 1), stamp + 1)
    assert [(frame.stamp_ns, frame.body_ids) for frame in frames] == [(stamp, (1,))]


def test_a_depth_waiting_for_its_frame_outlives_its_own_expiry():
    sync = StampSynchronizer(max_wait_ns=200 * MS, expect_body_index=True)
    sync.add_body_index(0, 'index0', now_ns=0)
    sync.add_depth(0, depth(0), now_ns=0)
    sync.add_skeleton(0, 1, skeleton(0, 1), now_ns=50 * MS)
    assert sync.poll(now_ns=200 * MS) == []  # the depth is 200 ms old, its frame 150 ms
    frames = sync.poll(now_ns=250 * MS)
    assert len(frames) == 1 and frames[0].depth == depth(0)
    assert frames[0].body_index == 'index0'
    assert not any(sync.drops.values())


def test_a_skeleton_whose_depth_never_arrives_is_dropped_and_counted():
    sync = StampSynchronizer(max_wait_ns=100 * MS)
    sync.add_skeleton(0, 1, skeleton(0, 1), now_ns=0)
    sync.add_skeleton(0, 2, skeleton(0, 2), now_ns=0)
    assert sync.poll(now_ns=50 * MS) == []
    assert sync.poll(now_ns=100 * MS) == []
    assert sync.drops['no_depth'] == 2
    assert sync.pending()['skeleton'] == 0


def test_stamps_are_counted_per_frame_with_and_without_their_depth():
    """The depth loss rate counts frames: two bodies of one lost stamp are one lost frame."""
    sync = StampSynchronizer(max_wait_ns=100 * MS)
    for index in range(6):
        stamp = index * FRAME_NS
        if index % 3:
            sync.add_depth(stamp, depth(stamp), now_ns=stamp)
        for body_id in (1, 2):
            sync.add_skeleton(stamp, body_id, skeleton(stamp, body_id), now_ns=stamp)
        sync.poll(now_ns=stamp)
    sync.poll(now_ns=10 * FRAME_NS)
    assert (sync.stamps_with_depth, sync.stamps_without_depth) == (4, 2)
    assert sync.drops['no_depth'] == 4
    # A late body of a released stamp is a supplement, not another frame with depth.
    sync.add_skeleton(FRAME_NS, 3, skeleton(FRAME_NS, 3), now_ns=11 * FRAME_NS)
    assert sync.stamps_with_depth == 4


def test_a_depth_without_skeleton_expires_and_is_counted():
    sync = StampSynchronizer(max_wait_ns=100 * MS)
    sync.add_depth(0, depth(0), now_ns=0)
    sync.poll(now_ns=100 * MS)
    assert sync.drops['depth_without_skeleton'] == 1
    assert sync.pending()['depth'] == 0


def test_duplicates_are_counted_and_never_released_twice():
    sync = StampSynchronizer()
    sync.add_depth(0, depth(0), 0)
    sync.add_skeleton(0, 1, skeleton(0, 1), 0)
    sync.add_skeleton(0, 1, skeleton(0, 1), 0)
    assert sync.drops['duplicate_skeleton'] == 1
    assert sync.add_depth(0, depth(0), 0) == []
    assert sync.drops['duplicate_depth'] == 1
    frames = sync.add_skeleton(FRAME_NS, 1, skeleton(FRAME_NS, 1), 1)
    assert len(frames) == 1
    assert sync.add_skeleton(0, 1, skeleton(0, 1), 2) == []
    assert sync.drops['duplicate_skeleton'] == 2
    assert sync.add_depth(0, depth(0), 3) == []
    assert sync.drops['duplicate_depth'] == 2


def test_repeats_of_long_released_frames_are_refused_and_late_bodies_counted():
    sync = StampSynchronizer(payload_memory=2, released_memory=50)
    for index in range(20):
        stamp = index * FRAME_NS
        sync.add_body_index(stamp, 'index', index)
        sync.add_depth(stamp, depth(stamp), index)
        sync.add_skeleton(stamp, 1, skeleton(stamp, 1), index)
    sync.add_skeleton(20 * FRAME_NS, 1, skeleton(20 * FRAME_NS, 1), 20)
    assert sync.frames_released == 20
    # Frame 3, sent again in full long after: nothing is released twice.
    assert sync.add_body_index(3 * FRAME_NS, 'index', 30) == []
    assert sync.add_depth(3 * FRAME_NS, depth(3 * FRAME_NS), 30) == []
    assert sync.add_skeleton(3 * FRAME_NS, 1, skeleton(3 * FRAME_NS, 1), 30) == []
    assert (sync.drops['duplicate_body_index'], sync.drops['duplicate_depth'],
            sync.drops['duplicate_skeleton']) == (1, 1, 1)
    # A new body for an old frame whose images are no longer held is late, not lost silently.
    assert sync.add_skeleton(3 * FRAME_NS, 2, skeleton(3 * FRAME_NS, 2), 31) == []
    assert sync.drops['late_skeleton'] == 1
    # ...while a recent frame still takes it as a supplement.
    frames = sync.add_skeleton(19 * FRAME_NS, 2, skeleton(19 * FRAME_NS, 2), 32)
    assert len(frames) == 1 and frames[0].supplement and frames[0].depth == depth(19 * FRAME_NS)
    assert sync.pending() == {'skeleton': 1, 'depth': 0, 'body_index': 0}


def test_out_of_order_frames_are_still_released_and_marked():
    sync = StampSynchronizer()
    sync.add_depth(0, depth(0), 0)
    sync.add_skeleton(0, 1, skeleton(0, 1), 0)
    sync.add_skeleton(FRAME_NS, 1, skeleton(FRAME_NS, 1), 0)  # releases stamp 0
    late, early = 3 * FRAME_NS, 2 * FRAME_NS
    sync.add_depth(late, depth(late), 1)
    assert [f.stamp_ns for f in sync.add_skeleton(late, 1, skeleton(late, 1), 1)] == [late]
    sync.add_depth(early, depth(early), 2)
    frames = sync.add_skeleton(early, 1, skeleton(early, 1), 2)
    assert [f.stamp_ns for f in frames] == [early] and frames[0].out_of_order
    assert frames[0].depth == depth(early)


def test_buffers_are_bounded_and_overflow_is_counted():
    sync = StampSynchronizer(max_pending=5, max_wait_ns=10**12)
    for index in range(50):
        sync.add_skeleton(index * FRAME_NS, 1, skeleton(index * FRAME_NS, 1), index)
        sync.add_depth((index + 1000) * FRAME_NS, depth(index), index)
        sync.add_body_index((index + 2000) * FRAME_NS, 'index', index)
        assert all(count <= 5 for count in sync.pending().values())
    assert sync.drops['buffer_overflow'] == 45
    assert sync.drops['depth_without_skeleton'] == 45
    assert sync.drops['body_index_unmatched'] == 45


def test_an_old_skeleton_on_a_full_buffer_is_counted():
    sync = StampSynchronizer(max_pending=2, max_wait_ns=10**12)
    for index in (5, 6):
        sync.add_skeleton(index * FRAME_NS, 1, skeleton(index * FRAME_NS, 1), 0)
    assert sync.add_skeleton(FRAME_NS, 1, skeleton(FRAME_NS, 1), 0) == []
    assert sync.drops['buffer_overflow'] == 1
    assert sync.pending()['skeleton'] == 2


def test_tolerance_pairs_nearest_depth_and_keeps_the_skeleton_stamp():
    exact = StampSynchronizer(max_wait_ns=100 * MS)
    exact.add_depth(FRAME_NS + 2 * MS, depth(1), 0)
    exact.add_skeleton(FRAME_NS, 1, skeleton(FRAME_NS, 1), 0)
    assert exact.poll(now_ns=100 * MS) == []
    assert exact.drops['no_depth'] == 1

    approximate = StampSynchronizer(tolerance_ns=5 * MS, max_wait_ns=100 * MS)
    approximate.add_depth(FRAME_NS + 4 * MS, depth('far'), 0)
    approximate.add_depth(FRAME_NS - 1 * MS, depth('near'), 0)
    approximate.add_skeleton(FRAME_NS, 1, skeleton(FRAME_NS, 1), 0)
    frames = approximate.poll(now_ns=100 * MS)
    assert len(frames) == 1
    assert frames[0].stamp_ns == FRAME_NS and frames[0].depth == depth('near')
    assert frames[0].depth_stamp_ns == FRAME_NS - 1 * MS


def test_body_index_is_awaited_when_expected_and_missing_ones_are_counted():
    sync = StampSynchronizer(expect_body_index=True, max_wait_ns=100 * MS)
    sync.add_depth(0, depth(0), 0)
    sync.add_skeleton(0, 1, skeleton(0, 1), 0)
    assert sync.add_skeleton(FRAME_NS, 1, skeleton(FRAME_NS, 1), 0) == []
    frames = sync.add_body_index(0, 'index0', 1)
    assert len(frames) == 1 and frames[0].body_index == 'index0'
    sync.add_depth(FRAME_NS, depth(FRAME_NS), 2)
    assert sync.poll(now_ns=50 * MS) == []
    frames = sync.poll(now_ns=100 * MS)
    assert len(frames) == 1 and frames[0].body_index is None and frames[0].timed_out
    assert sync.drops['body_index_missing'] == 1


def test_body_index_is_attached_when_present_even_if_not_expected():
    sync = StampSynchronizer()
    sync.add_body_index(0, 'index0', 0)
    sync.add_depth(0, depth(0), 0)
    sync.add_skeleton(0, 1, skeleton(0, 1), 0)
    frames = sync.add_skeleton(FRAME_NS, 1, skeleton(FRAME_NS, 1), 0)
    assert frames[0].body_index == 'index0'


def test_drop_reasons_are_the_documented_ones():
    sync = StampSynchronizer(max_pending=2, max_wait_ns=1, expect_body_index=True)
    for index in range(5):
        sync.add_skeleton(index, 1, 'x', 0)
        sync.add_skeleton(index, 1, 'x', 0)
        sync.add_depth(index + 100, 'd', 0)
        sync.add_body_index(index + 200, 'b', 0)
        sync.add_body_index(index + 200, 'b', 0)
    sync.poll(10)
    assert set(sync.drops) <= set(DROP_REASONS)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), frames=st.integers(1, 25), with_index=st.booleans())
def test_every_skeleton_is_released_once_under_any_interleaving(seed, frames, with_index):
    """Shuffled arrival within a bounded window: nothing lost, nothing doubled, stamps agree."""
    rng = random.Random(seed)
    events = []
    for frame in range(frames):
        stamp = frame * FRAME_NS
        bodies = rng.sample(range(1, 7), rng.randint(1, 3))
        arrival = stamp + rng.randint(0, 20) * MS
        events.append((arrival, rng.random(), 'depth', stamp, None))
        if with_index:
            events.append((arrival + rng.randint(0, 5) * MS, rng.random(), 'index', stamp, None))
        for body in bodies:
            events.append((arrival + rng.randint(-10, 40) * MS, rng.random(), 'skeleton',
                           stamp, body))
    events.sort()
    sync = StampSynchronizer(max_wait_ns=200 * MS, max_pending=30,
                             expect_body_index=with_index)
    released = []
    previous = 0
    for now, _, kind, stamp, body in events:
        # A timer poll somewhere between two arrivals, as the node's timer does.
        released += sync.poll(rng.randint(previous, max(previous, now)))
        previous = now
        if kind == 'depth':
            released += sync.add_depth(stamp, depth(stamp), now)
        elif kind == 'index':
            released += sync.add_body_index(stamp, ('index', stamp), now)
        else:
            released += sync.add_skeleton(stamp, body, skeleton(stamp, body), now)
        released += sync.poll(now)
    released += sync.poll(events[-1][0] + 10**9)
    sent = sorted((stamp, body) for _, _, kind, stamp, body in events if kind == 'skeleton')
    assert sorted(released_bodies(released)) == sent
    for frame in released:
        assert frame.depth == depth(frame.stamp_ns) and frame.depth_stamp_ns == frame.stamp_ns
        assert all(item[1] == frame.stamp_ns for item in frame.skeletons)
        if with_index:
            assert frame.body_index == ('index', frame.stamp_ns)
    assert not any(sync.drops.values())
    assert sync.pending() == {'skeleton': 0, 'depth': 0, 'body_index': 0}


def test_a_recording_replayed_again_and_again_is_released_again_with_bounded_memory():
    # A recording longer than the remembered stamps: each replay releases it again.
    sync = StampSynchronizer(released_memory=30)
    released = 0
    for replay in range(4):
        now = replay * 1000 * FRAME_NS
        for index in range(40):
            stamp = index * FRAME_NS
            released += len(sync.add_depth(stamp, depth(stamp), now_ns=now + stamp))
            released += len(sync.add_skeleton(stamp, 3, skeleton(stamp, 3), now_ns=now + stamp))
        released += len(sync.poll(now_ns=now + 10_000 * FRAME_NS))
        # The duplicate checks' indexes hold no more stamps than the frames remembered.
        assert len(sync._released_depths) <= len(sync._released) <= 30
        assert len(sync._released_indexes) <= len(sync._released)
    assert released == 4 * 40
