"""Property-based fuzzing of the stamp boundary (``kinhand_ros.sync.StampSynchronizer``).

Streams of depth images, body indexes, skeletons and clock ticks with duplicate and
out-of-order stamps, skeletons without depth and depth without skeletons, and body_id
churn. The properties: nothing raises; every buffer stays within ``max_pending``; every
released frame pairs payloads of matching stamps with distinct bodies; every skeleton and
every depth image is accounted for (released, counted as a drop, or still pending); and
clean frames after any junk are each released once, with all their bodies.
"""

from dataclasses import dataclass

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinhand_ros.sync import DROP_REASONS, StampSynchronizer, SyncedFrame

FUZZ = settings(max_examples=200, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
PERIOD_NS = 33_333_333
MAX_WAIT_NS = 200_000_000
SKELETON_DROPS = ('no_depth', 'duplicate_skeleton', 'buffer_overflow')
DEPTH_DROPS = ('duplicate_depth', 'depth_without_skeleton')


@dataclass(frozen=True)
class Payload:
    """A stand-in for a message: what it is, its stamp, and a serial number."""

    kind: str
    stamp_ns: int
    serial: int
    body_id: int = -1


# A few stamps close together (so duplicates and reordering are common), plus odd ones.
stamps = st.one_of(st.integers(0, 12).map(lambda k: 10 ** 12 + k * PERIOD_NS),
                   st.sampled_from([0, 1, 2 ** 63 - 1, 10 ** 12 + 1]))
body_ids = st.one_of(st.integers(0, 3), st.integers(0, 2 ** 64 - 1))
events = st.one_of(
    st.tuples(st.just('depth'), stamps),
    st.tuples(st.just('index'), stamps),
    st.tuples(st.just('skeleton'), stamps, body_ids),
    st.tuples(st.just('tick'), st.sampled_from([0, 1_000_000, PERIOD_NS, MAX_WAIT_NS,
                                               10 ** 10])))
configs = st.fixed_dictionaries({
    'tolerance_ns': st.sampled_from([0, 0, 5_000_000]),
    'max_wait_ns': st.just(MAX_WAIT_NS),
    'max_pending': st.integers(2, 8),
    'expect_body_index': st.booleans()})


class Harness:
    """Feeds a synchronizer and checks every frame it releases against what went in."""

    def __init__(self, config: dict) -> None:
        self.sync = StampSynchronizer(**config)
        self.config = config
        self.now_ns = 0
        self.serial = 0
        self.frames: list[SyncedFrame] = []
        self.skeletons_in = 0
        self.depths_in = 0
        self.released_bodies: set[tuple[int, int]] = set()
        self.remembered: set[int] = set()

    def feed(self, event: tuple) -> list[SyncedFrame]:
        kind = event[0]
        self.serial += 1
        self.remembered = set(self.sync._released)
        if kind == 'tick':
            self.now_ns += event[1]
            released = self.sync.poll(self.now_ns)
        elif kind == 'depth':
            self.depths_in += 1
            released = self.sync.add_depth(event[1], Payload('depth', event[1], self.serial),
                                           self.now_ns)
        elif kind == 'index':
            released = self.sync.add_body_index(
                event[1], Payload('index', event[1], self.serial), self.now_ns)
        else:
            self.skeletons_in += 1
            stamp, body_id = event[1], event[2]
            released = self.sync.add_skeleton(
                stamp, body_id, Payload('skeleton', stamp, self.serial, body_id), self.now_ns)
        for frame in released:
            self.check_frame(frame)
        self.frames.extend(released)
        self.check_bounds()
        return released

    def check_frame(self, frame: SyncedFrame) -> None:
        tolerance = self.config['tolerance_ns']
        assert isinstance(frame.depth, Payload) and frame.depth.kind == 'depth'
        assert frame.depth.stamp_ns == frame.depth_stamp_ns
        assert abs(frame.depth_stamp_ns - frame.stamp_ns) <= tolerance
        assert frame.skeletons and len(frame.skeletons) == len(frame.body_ids)
        assert len(set(frame.body_ids)) == len(frame.body_ids), 'a body twice in one frame'
        for skeleton, body_id in zip(frame.skeletons, frame.body_ids):
            assert skeleton.kind == 'skeleton' and skeleton.stamp_ns == frame.stamp_ns
            assert skeleton.body_id == body_id
        if frame.body_index is not None:
            assert frame.body_index.kind == 'index'
            assert abs(frame.body_index.stamp_ns - frame.depth_stamp_ns) <= tolerance
        # A body is released once per stamp, unless the synchronizer had forgotten that
        # stamp (it remembers the last few released ones) when the repeat arrived.
        for body_id in frame.body_ids:
            key = (frame.stamp_ns, body_id)
            if key in self.released_bodies:
                assert frame.stamp_ns not in self.remembered and not frame.supplement, (
                    f'body {body_id} released twice for stamp {frame.stamp_ns}')
            self.released_bodies.add(key)

    def check_bounds(self) -> None:
        for name, count in self.sync.pending().items():
            assert count <= self.config['max_pending'], (name, count)
        assert set(self.sync.drops) <= set(DROP_REASONS)
        assert all(count > 0 for count in self.sync.drops.values())

    def pending_skeletons(self) -> int:
        return sum(len(group.skeletons) for group in self.sync._groups.values())

    def check_accounting(self) -> None:
        drops = self.sync.drops
        released = sum(len(frame.skeletons) for frame in self.frames)
        assert self.skeletons_in == (released + sum(drops[r] for r in SKELETON_DROPS)
                                     + self.pending_skeletons()), 'a skeleton went missing'
        depths_out = sum(1 for frame in self.frames if not frame.supplement)
        assert self.depths_in == (depths_out + sum(drops[r] for r in DEPTH_DROPS)
                                  + self.sync.pending()['depth']), 'a depth went missing'


@FUZZ
@given(configs, st.lists(events, max_size=60))
def test_any_stream_is_paired_consistently_and_bounded(config, stream):
    harness = Harness(config)
    for event in stream:
        harness.feed(event)
    harness.feed(('tick', 10 ** 10))
    assert harness.sync.pending()['skeleton'] == 0, 'a frame waited beyond max_wait'
    harness.check_accounting()


@FUZZ
@given(configs, st.lists(events, max_size=40))
def test_every_skeleton_and_depth_is_accounted_for_at_every_step(config, stream):
    harness = Harness(config)
    for event in stream:
        harness.feed(event)
        harness.check_accounting()


@FUZZ
@given(configs, st.lists(events, max_size=40), st.lists(st.sets(st.integers(0, 3),
                                                                min_size=1), min_size=1,
                                                        max_size=6),
       st.booleans())
def test_clean_frames_after_junk_are_each_released_once_with_all_their_bodies(
        config, junk, clean_bodies, tick_between):
    harness = Harness(config)
    for event in junk:
        harness.feed(event)
    harness.feed(('tick', 10 ** 10))
    start = 2 * 10 ** 12
    clean = {}
    for index, bodies in enumerate(clean_bodies):
        stamp = start + index * PERIOD_NS
        clean[stamp] = bodies
        harness.feed(('depth', stamp))
        if config['expect_body_index']:
            harness.feed(('index', stamp))
        for body_id in sorted(bodies):
            harness.feed(('skeleton', stamp, body_id))
        harness.feed(('tick', PERIOD_NS if not tick_between else MAX_WAIT_NS))
    harness.feed(('tick', 10 ** 10))
    released: dict[int, list[int]] = {}
    for frame in harness.frames:
        if frame.stamp_ns in clean:
            assert frame.depth_stamp_ns == frame.stamp_ns
            released.setdefault(frame.stamp_ns, []).extend(frame.body_ids)
    assert set(released) == set(clean), 'a clean frame was lost'
    for stamp, bodies in clean.items():
        assert sorted(released[stamp]) == sorted(bodies), stamp
    harness.check_accounting()


@FUZZ
@given(st.integers(2, 8), st.integers(1, 300))
def test_body_id_churn_is_released_and_never_grows_the_buffers(max_pending, frames):
    sync = StampSynchronizer(max_pending=max_pending)
    released = 0
    for index in range(frames):
        stamp = 10 ** 12 + index * PERIOD_NS
        sync.add_depth(stamp, 'depth', index)
        released += len(sync.add_skeleton(stamp, 10_000 + index, 'skeleton', index))
        released += len(sync.poll(index + MAX_WAIT_NS))
        assert all(count <= max_pending for count in sync.pending().values())
    released += len(sync.poll(10 ** 12))
    assert released == frames


def test_a_skeleton_without_depth_is_dropped_as_no_depth_after_the_wait():
    sync = StampSynchronizer()
    assert sync.add_skeleton(5, 1, 'skeleton', 0) == []
    assert sync.poll(MAX_WAIT_NS - 1) == []
    assert sync.poll(MAX_WAIT_NS) == []
    assert sync.drops['no_depth'] == 1 and sync.pending()['skeleton'] == 0


def test_depth_without_a_skeleton_is_dropped_after_the_wait():
    sync = StampSynchronizer()
    assert sync.add_depth(5, 'depth', 0) == []
    assert sync.poll(MAX_WAIT_NS) == []
    assert sync.drops['depth_without_skeleton'] == 1 and sync.pending()['depth'] == 0


def test_an_old_skeleton_on_a_full_buffer_is_counted_as_a_drop():
    """The buffer is full of newer stamps; an older skeleton must not vanish uncounted."""
    harness = Harness({'tolerance_ns': 0, 'max_wait_ns': MAX_WAIT_NS, 'max_pending': 2,
                       'expect_body_index': False})
    for event in [('skeleton', 10, 1), ('skeleton', 20, 1), ('skeleton', 5, 1)]:
        harness.feed(event)
    harness.check_accounting()


def test_a_recording_that_restarts_is_out_of_order_only_at_the_jump():
    """Time going back for good (a bag played again) flags one frame, not every later one."""
    sync = StampSynchronizer()
    first = [10 ** 12 + k * PERIOD_NS for k in range(4)]
    again = [10 ** 11 + k * PERIOD_NS for k in range(5)]
    flags = {}
    for stamp in first + again:
        sync.add_depth(stamp, 'depth', 0)
        for frame in sync.add_skeleton(stamp, 1, 'skeleton', 0):
            flags[frame.stamp_ns] = frame.out_of_order
    for frame in sync.poll(10 ** 12):
        flags[frame.stamp_ns] = frame.out_of_order
    assert [flags[stamp] for stamp in first + again] == [False] * 4 + [True] + [False] * 4


def test_a_single_late_frame_is_the_only_one_out_of_order():
    sync = StampSynchronizer()
    flags = {}
    order = [0, 1, 3, 2, 4, 5]
    for k in order:
        stamp = 10 ** 12 + k * PERIOD_NS
        sync.add_depth(stamp, 'depth', 0)
        for frame in sync.add_skeleton(stamp, 1, 'skeleton', 0):
            flags[(frame.stamp_ns - 10 ** 12) // PERIOD_NS] = frame.out_of_order
    for frame in sync.poll(10 ** 12):
        flags[(frame.stamp_ns - 10 ** 12) // PERIOD_NS] = frame.out_of_order
    assert flags == {0: False, 1: False, 3: False, 2: True, 4: False, 5: False}, flags
