"""Pairs skeletons with the depth image (and body index) of the same stamp.

The smallest correct synchronizer for one depth stream and one skeleton tracker, in pure
Python (no rclpy), driven by the node's callbacks and a timer. Payloads are opaque: the
caller passes each message with its stamp (and body id), and gets them back grouped.

When is a frame complete? A tracker sends one Skeleton per body per frame, all with the
frame's stamp, but never says how many. A stamp's frame is released, with no added
latency in the steady state, as soon as its depth image (and its body index, when that
is expected) is there and one of these holds:

1. it has as many bodies as the last released frame had (the learned body count);
2. a skeleton with a later stamp arrived (the tracker has moved on to the next frame);
3. it has waited ``max_wait_ns`` since its first message (the bounded wait, checked by
   ``poll``): the frame is released with what it has, or dropped as ``no_depth``.

A body that arrives after its stamp was released (a new person entering, so the learned
count was one short) is released on its own as a *supplement* of that stamp, as long as
the stamp is among the last ``payload_memory`` released ones (older, it is a
``late_skeleton``). The stamps (and body ids) of the last ``released_memory`` released
frames are remembered, so a message repeating one of them is a duplicate and is never
processed twice. Frames are released in the order they complete, so a late frame is
still processed (``SyncedFrame.out_of_order`` marks it).

With a tolerance, a skeleton stamp pairs with the nearest unclaimed depth stamp within
it, and the body index with the nearest stamp to the depth's; outputs keep the
skeleton's stamp. Every buffer is bounded by ``max_pending``; whatever is evicted or
expires is counted in ``drops`` by reason.
"""

import collections
from dataclasses import dataclass, field
from typing import Any, Optional


@dataclass(frozen=True)
class SyncedFrame:
    """One frame ready for the core.

    Attributes:
        stamp_ns: the skeletons' stamp (equal to the depth's when matching is exact).
        depth_stamp_ns: the paired depth image's stamp.
        depth: the depth payload.
        skeletons: the skeleton payloads, in arrival order, one per body.
        body_ids: the body id of each skeleton payload.
        body_index: the body index payload, or None.
        supplement: True when these bodies arrived after their stamp was released.
        out_of_order: True when its stamp is older than the frame released before it.
        timed_out: True when released by the bounded wait.
    """

    stamp_ns: int
    depth_stamp_ns: int
    depth: Any
    skeletons: tuple[Any, ...]
    body_ids: tuple[int, ...]
    body_index: Optional[Any] = None
    supplement: bool = False
    out_of_order: bool = False
    timed_out: bool = False


@dataclass
class _Group:
    """The skeletons received so far for one stamp."""

    first_seen_ns: int
    skeletons: dict[int, Any] = field(default_factory=dict)
    closed: bool = False


@dataclass
class _Released:
    """What is kept of a released stamp: its payloads (for late bodies, while recent)."""

    depth_stamp_ns: int
    depth: Optional[Any]
    body_index: Optional[Any]
    body_ids: set[int]
    body_index_stamp_ns: Optional[int] = None


# Every reason ``StampSynchronizer.drops`` counts, with what it means. Skeleton reasons
# count skeletons, the others images; ``body_index_missing`` counts frames released without
# the expected body index (they are still processed, from the depth band).
DROP_REASONS = {
    'no_depth': 'skeletons dropped: their depth image never arrived',
    'duplicate_skeleton': 'skeletons ignored: same stamp and body_id already received',
    'late_skeleton': 'skeletons dropped: new body for a frame released too long ago',
    'buffer_overflow': 'skeletons dropped: too many stamps waiting for their depth',
    'depth_without_skeleton': 'depth images dropped: no skeleton came for their stamp',
    'duplicate_depth': 'depth images ignored: their stamp was already received',
    'body_index_unmatched': 'body index images dropped: no frame came for their stamp',
    'duplicate_body_index': 'body index images ignored: their stamp was already received',
    'body_index_missing': 'frames processed without their body index (it never came)',
}


class StampSynchronizer:
    """Pairs skeletons with depth images (and body indexes) by stamp.

    Every ``add_*`` and ``poll`` call returns the frames it completed, oldest first.
    """

    def __init__(self, tolerance_ns: int = 0, max_wait_ns: int = 200_000_000,
                 max_pending: int = 30, expect_body_index: bool = False,
                 payload_memory: int = 4, released_memory: int = 300) -> None:
        """Create an empty synchronizer.

        Args:
            tolerance_ns: largest stamp difference paired; 0 for exact matching.
            max_wait_ns: how long an incomplete frame waits before ``poll`` settles it.
            max_pending: bound of each buffer (stamps of skeletons, depths, body indexes).
            expect_body_index: wait (up to ``max_wait_ns``) for a body index per frame.
            payload_memory: how many released frames keep their payloads for late bodies.
            released_memory: how many released stamps are remembered to refuse repeats.
        """
        self.tolerance_ns = tolerance_ns
        self.max_wait_ns = max_wait_ns
        self.max_pending = max_pending
        self.expect_body_index = expect_body_index
        self.drops: collections.Counter = collections.Counter()
        self.frames_released = 0
        # Stamps (frames, not skeletons) released with their depth, and dropped without it.
        self.stamps_with_depth = 0
        self.stamps_without_depth = 0
        self._groups: dict[int, _Group] = {}
        self._depths: dict[int, tuple[Any, int]] = {}
        self._body_indexes: dict[int, tuple[Any, int]] = {}
        self._released: collections.OrderedDict[int, _Released] = collections.OrderedDict()
        # Indexes of ``_released``, so no message scans it: how many remembered frames used
        # each depth (and body index) stamp, and the most recent frames in release order.
        self._released_depths: collections.Counter = collections.Counter()
        self._released_indexes: collections.Counter = collections.Counter()
        self._recent: collections.deque[_Released] = collections.deque(
            maxlen=payload_memory + 1)
        self._payload_memory = payload_memory
        self._released_memory = released_memory
        self._expected_bodies: Optional[int] = None
        self._last_released_ns: Optional[int] = None

    def configure(self, tolerance_ns: int, max_wait_ns: int, max_pending: int,
                  expect_body_index: bool) -> None:
        """Change the settings; they apply from the next call on."""
        self.tolerance_ns = tolerance_ns
        self.max_wait_ns = max_wait_ns
        self.max_pending = max_pending
        self.expect_body_index = expect_body_index

    def pending(self) -> dict[str, int]:
        """Return how many stamps each buffer holds."""
        return {'skeleton': len(self._groups), 'depth': len(self._depths),
                'body_index': len(self._body_indexes)}

    def reset(self) -> None:
        """Forget every buffered message and the learned body count (counters stay)."""
        self._groups.clear()
        self._depths.clear()
        self._body_indexes.clear()
        self._released.clear()
        self._released_depths.clear()
        self._released_indexes.clear()
        self._recent.clear()
        self._expected_bodies = None
        self._last_released_ns = None

    # Inputs.

    def add_depth(self, stamp_ns: int, depth: Any, now_ns: int) -> list[SyncedFrame]:
        """Add a depth image; return the frames it completes."""
        if stamp_ns in self._depths or self._released_depth_stamp(stamp_ns):
            self.drops['duplicate_depth'] += 1
            return []
        self._depths[stamp_ns] = (depth, now_ns)
        self._evict(self._depths, 'depth_without_skeleton')
        return self._release_ready()

    def add_body_index(self, stamp_ns: int, body_index: Any, now_ns: int) -> list[SyncedFrame]:
        """Add a body index image; return the frames it completes."""
        if stamp_ns in self._body_indexes or self._released_index_stamp(stamp_ns):
            self.drops['duplicate_body_index'] += 1
            return []
        self._body_indexes[stamp_ns] = (body_index, now_ns)
        self._evict(self._body_indexes, 'body_index_unmatched')
        return self._release_ready()

    def add_skeleton(self, stamp_ns: int, body_id: int, skeleton: Any,
                     now_ns: int) -> list[SyncedFrame]:
        """Add one body's skeleton; return the frames it completes."""
        frames = []
        released = self._released.get(stamp_ns)
        if released is not None and stamp_ns not in self._groups:
            if body_id in released.body_ids:
                self.drops['duplicate_skeleton'] += 1
                return []
            if released.depth is None:
                self.drops['late_skeleton'] += 1
                return []
            released.body_ids.add(body_id)
            self._expected_bodies = max(self._expected_bodies or 0, len(released.body_ids))
            frames.append(self._frame(stamp_ns, released.depth_stamp_ns, released.depth,
                                      {body_id: skeleton}, released.body_index,
                                      supplement=True))
            return frames
        group = self._groups.get(stamp_ns)
        if group is None:
            group = self._groups[stamp_ns] = _Group(first_seen_ns=now_ns)
            if len(self._groups) > self.max_pending:
                oldest = min(self._groups)
                self.drops['buffer_overflow'] += len(self._groups.pop(oldest).skeletons)
                if oldest == stamp_ns:  # older than everything waiting: this one goes
                    self.drops['buffer_overflow'] += 1
                    return []
        if body_id in group.skeletons:
            self.drops['duplicate_skeleton'] += 1
            return []
        group.skeletons[body_id] = skeleton
        for stamp, other in self._groups.items():
            if stamp < stamp_ns:
                other.closed = True
        return self._release_ready()

    def poll(self, now_ns: int) -> list[SyncedFrame]:
        """Settle whatever waited longer than ``max_wait_ns``; return the frames released."""
        frames = self._release_ready()
        for stamp_ns in sorted(self._groups):
            group = self._groups[stamp_ns]
            if now_ns - group.first_seen_ns < self.max_wait_ns:
                continue
            depth_stamp = self._match(stamp_ns, self._depths)
            if depth_stamp is None:
                del self._groups[stamp_ns]
                self.drops['no_depth'] += len(group.skeletons)
                self.stamps_without_depth += 1
                continue
            frames.append(self._release(stamp_ns, depth_stamp, timed_out=True))
        # A depth (or body index) that a waiting frame will take is kept for that frame,
        # whose own wait decides; only partnerless ones expire.
        claimed_depths = {self._match(stamp_ns, self._depths) for stamp_ns in self._groups}
        claimed_indexes = {self._match(stamp_ns, self._body_indexes) for stamp_ns in claimed_depths
                           if stamp_ns is not None}
        for buffer, claimed, reason in (
                (self._depths, claimed_depths, 'depth_without_skeleton'),
                (self._body_indexes, claimed_indexes, 'body_index_unmatched')):
            for stamp_ns in [s for s, (_, seen) in buffer.items()
                             if now_ns - seen >= self.max_wait_ns and s not in claimed]:
                del buffer[stamp_ns]
                self.drops[reason] += 1
        return frames

    # Internals.

    def _release_ready(self) -> list[SyncedFrame]:
        frames = []
        for stamp_ns in sorted(self._groups):
            group = self._groups[stamp_ns]
            depth_stamp = self._match(stamp_ns, self._depths)
            if depth_stamp is None:
                continue
            if self.expect_body_index and self._match(depth_stamp, self._body_indexes) is None:
                continue
            complete = group.closed or (self._expected_bodies is not None
                                        and len(group.skeletons) >= self._expected_bodies)
            if complete:
                frames.append(self._release(stamp_ns, depth_stamp, timed_out=False))
        return frames

    def _release(self, stamp_ns: int, depth_stamp: int, timed_out: bool) -> SyncedFrame:
        group = self._groups.pop(stamp_ns)
        depth, _ = self._depths.pop(depth_stamp)
        body_index = None
        index_stamp = self._match(depth_stamp, self._body_indexes)
        if index_stamp is not None:
            body_index, _ = self._body_indexes.pop(index_stamp)
        elif self.expect_body_index:
            self.drops['body_index_missing'] += 1
        # Against the frame released just before, so a recording that restarts (time going
        # back for good) flags the one frame at the jump, not every frame after it.
        out_of_order = self._last_released_ns is not None and stamp_ns < self._last_released_ns
        self._last_released_ns = stamp_ns
        self._expected_bodies = len(group.skeletons)
        self.stamps_with_depth += 1
        released = _Released(depth_stamp, depth, body_index, set(group.skeletons), index_stamp)
        self._released[stamp_ns] = released
        self._released_depths[depth_stamp] += 1
        self._released_indexes[index_stamp] += 1
        self._recent.append(released)
        while len(self._released) > self._released_memory:
            _, forgotten = self._released.popitem(last=False)
            self._forget(self._released_depths, forgotten.depth_stamp_ns)
            self._forget(self._released_indexes, forgotten.body_index_stamp_ns)
        if len(self._released) > self._payload_memory:
            stale = self._recent[0]
            stale.depth = stale.body_index = None
        return self._frame(stamp_ns, depth_stamp, depth, group.skeletons, body_index,
                           out_of_order=out_of_order, timed_out=timed_out)

    def _frame(self, stamp_ns: int, depth_stamp: int, depth: Any, skeletons: dict[int, Any],
               body_index: Optional[Any], supplement: bool = False, out_of_order: bool = False,
               timed_out: bool = False) -> SyncedFrame:
        self.frames_released += 1
        return SyncedFrame(stamp_ns, depth_stamp, depth, tuple(skeletons.values()),
                           tuple(skeletons), body_index, supplement, out_of_order, timed_out)

    def _match(self, stamp_ns: int, buffer: dict[int, Any]) -> Optional[int]:
        if stamp_ns in buffer:
            return stamp_ns
        if self.tolerance_ns <= 0:
            return None
        candidates = [s for s in buffer if abs(s - stamp_ns) <= self.tolerance_ns]
        return min(candidates, key=lambda s: (abs(s - stamp_ns), s)) if candidates else None

    def _released_depth_stamp(self, stamp_ns: int) -> bool:
        return stamp_ns in self._released_depths

    def _released_index_stamp(self, stamp_ns: int) -> bool:
        return stamp_ns in self._released_indexes

    @staticmethod
    def _forget(counter: collections.Counter, stamp_ns: Optional[int]) -> None:
        counter[stamp_ns] -= 1
        if counter[stamp_ns] <= 0:
            del counter[stamp_ns]

    def _evict(self, buffer: dict[int, Any], reason: str) -> None:
        while len(buffer) > self.max_pending:
            del buffer[min(buffer)]
            self.drops[reason] += 1
