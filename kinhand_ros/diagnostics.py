"""The corrector's health: counters, input rates, core time percentiles, DiagnosticArray.

Everything but ``build_diagnostic_array`` is plain Python and numpy; times are seconds of
the caller's clock, passed in, so the numbers are testable without a clock.
"""

import collections
from typing import Callable, Iterable, Mapping, Optional

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

INPUTS = ('depth', 'skeleton', 'body_index', 'camera_info')


class RateMeter:
    """Events per second over a sliding window."""

    def __init__(self, window_s: float) -> None:
        self.window_s = window_s
        self._times: collections.deque[float] = collections.deque()

    def record(self, now_s: float) -> None:
        """Count one event at ``now_s``."""
        self._times.append(now_s)
        self._trim(now_s)

    def rate(self, now_s: float) -> float:
        """Return events per second over the last window (0 when none)."""
        self._trim(now_s)
        return len(self._times) / self.window_s

    def _trim(self, now_s: float) -> None:
        while self._times and self._times[0] <= now_s - self.window_s:
            self._times.popleft()


class ReportClock:
    """When a periodic report is due, checked from a faster timer (the node's poll).

    As an rclpy timer of the period would: due once per period, a late check does not
    shift the later ones, and after a stall longer than a period the next is a period on.
    """

    def __init__(self, period_s: float, now_s: float) -> None:
        self.period_s = period_s
        self._next_s = now_s + period_s

    def due(self, now_s: float) -> bool:
        """True (once) when a period has passed since the last report was due."""
        if now_s < self._next_s:
            return False
        self._next_s += self.period_s
        if self._next_s <= now_s:
            self._next_s = now_s + self.period_s
        return True


class WindowPercentiles:
    """Percentiles of the values recorded over a sliding window (bounded in count)."""

    def __init__(self, window_s: float, capacity: int = 10_000) -> None:
        self.window_s = window_s
        self._samples: collections.deque[tuple[float, float]] = collections.deque(
            maxlen=capacity)

    def record(self, now_s: float, value: float) -> None:
        """Add ``value`` observed at ``now_s``."""
        self._samples.append((now_s, value))

    def percentiles(self, now_s: float, quantiles: Iterable[float]) -> Optional[list[float]]:
        """Return the given percentiles (0-100) of the window, or None when it is empty."""
        while self._samples and self._samples[0][0] <= now_s - self.window_s:
            self._samples.popleft()
        if not self._samples:
            return None
        values = np.fromiter((value for _, value in self._samples), dtype=np.float64)
        return [float(v) for v in np.percentile(values, list(quantiles))]


class WarningThrottle:
    """Lets each warning code through at most once per period."""

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self.suppressed: collections.Counter = collections.Counter()

    def allow(self, code: str, now_s: float) -> bool:
        """Return True when warning ``code`` may be logged at ``now_s`` (and note it)."""
        last = self._last.get(code)
        if last is not None and now_s - last < self.period_s:
            self.suppressed[code] += 1
            return False
        self._last[code] = now_s
        return True


class ChurnDetector:
    """Notices body ids appearing faster than people can come and go.

    A tracker that loses and re-finds people keeps handing out new body ids, which resets
    their swing tables each time. More than ``max_new_ids`` first-seen ids within
    ``window_s`` is churn.
    """

    def __init__(self, window_s: float = 2.0, max_new_ids: int = 6) -> None:
        self.window_s = window_s
        self.max_new_ids = max_new_ids
        self._last_seen: dict[int, float] = {}
        self._new_at: collections.deque[float] = collections.deque()

    def observe(self, body_ids: Iterable[int], now_s: float) -> int:
        """Note the bodies of a frame; return how many of them are new beyond the limit."""
        new = 0
        for body_id in body_ids:
            if body_id not in self._last_seen:
                self._new_at.append(now_s)
                new += 1
            self._last_seen[body_id] = now_s
        while self._new_at and self._new_at[0] <= now_s - self.window_s:
            self._new_at.popleft()
        # Ids unseen for a while are forgotten, which also bounds the memory.
        for body_id in [b for b, seen in self._last_seen.items()
                        if seen <= now_s - 10 * self.window_s]:
            del self._last_seen[body_id]
        return min(new, max(0, len(self._new_at) - self.max_new_ids))


class DepthLossMonitor:
    """The share of skeleton frames whose depth image never arrived, and when to say so.

    Fed with the synchronizer's running totals (frames released with their depth, frames
    dropped without it, depth images that expired unmatched), it keeps their increments
    over a sliding window, with running sums so it can be asked on every poll. ``check``
    answers, at most once per ``repeat_s``, whether the loss is high enough to tell the
    user how to fix it, and which fix: when depth images do arrive but pair with no
    skeleton, the stamps disagree (``'stamps'``); otherwise the images are lost on the way
    (``'transport'``).
    """

    def __init__(self, window_s: float = 5.0, warn_share: float = 0.1,
                 repeat_s: float = 600.0, min_frames: int = 15) -> None:
        """Create an empty monitor.

        Args:
            window_s: window of the loss rate.
            warn_share: a loss rate at or above this is worth a warning.
            repeat_s: a warning is repeated at most once per this period.
            min_frames: frames the window must hold before a rate is judged.
        """
        self.window_s = window_s
        self.warn_share = warn_share
        self.repeat_s = repeat_s
        self.min_frames = min_frames
        self._totals = (0, 0, 0)
        # (time, frames with depth, frames without, unmatched depths), and their sums.
        self._events: collections.deque[tuple[float, int, int, int]] = collections.deque()
        self._sums = [0, 0, 0]
        self._warned_at: Optional[float] = None

    def observe(self, now_s: float, with_depth: int, without_depth: int,
                unmatched_depths: int) -> None:
        """Note the synchronizer's totals at ``now_s`` (they only grow)."""
        totals = (with_depth, without_depth, unmatched_depths)
        if totals == self._totals:  # most polls: no frame since the last one
            self._trim(now_s)
            return
        increments = tuple(max(0, new - old) for new, old in zip(totals, self._totals))
        self._totals = totals
        if any(increments):
            self._events.append((now_s, *increments))
            self._sums = [total + step for total, step in zip(self._sums, increments)]
        self._trim(now_s)

    def _trim(self, now_s: float) -> None:
        while self._events and self._events[0][0] <= now_s - self.window_s:
            _, *increments = self._events.popleft()
            self._sums = [total - step for total, step in zip(self._sums, increments)]

    def counts(self, now_s: float) -> tuple[int, int]:
        """Return the window's skeleton frames and how many of them never got their depth."""
        self._trim(now_s)
        with_depth, without_depth, _ = self._sums
        return with_depth + without_depth, without_depth

    def loss_rate(self, now_s: float) -> Optional[float]:
        """Return the share of the window's frames whose depth never arrived (None: none)."""
        frames, without_depth = self.counts(now_s)
        return without_depth / frames if frames else None

    def check(self, now_s: float, depth_publishers: Callable[[], int]) -> Optional[str]:
        """Return ``'transport'`` or ``'stamps'`` when a warning is due now, else None.

        Nothing is due on fewer than ``min_frames`` frames, nor while the depth topic has
        no publisher (a missing or misnamed camera topic, not a loss). ``depth_publishers``
        (a graph query) is called only when everything else says a warning is due.
        """
        frames, without_depth = self.counts(now_s)
        if frames < self.min_frames or without_depth < self.warn_share * frames:
            return None
        if self._warned_at is not None and now_s - self._warned_at < self.repeat_s:
            return None
        if depth_publishers() <= 0:
            return None
        self._warned_at = now_s
        # Lost images leave their skeletons alone; stamps that disagree leave both.
        return 'stamps' if self._sums[2] >= without_depth / 2 else 'transport'


class CorrectorDiagnostics:
    """The node's counters, and the key/values and level reported on ``/diagnostics``."""

    def __init__(self, window_s: float = 5.0) -> None:
        """Create zeroed counters.

        Args:
            window_s: window of the input rates and core time percentiles.
        """
        self.window_s = window_s
        self.rates = {name: RateMeter(window_s) for name in INPUTS}
        self.core_time = WindowPercentiles(window_s)
        self.frames_processed = 0
        self.frames_dropped: collections.Counter = collections.Counter()
        self.problems: collections.Counter = collections.Counter()
        self.outputs: collections.Counter = collections.Counter()
        self.table_sizes: dict[tuple[int, str], int] = {}
        self._dropped_at_last_report = 0
        self._processed_at_last_report = 0
        self._sync_drops_seen: collections.Counter = collections.Counter()
        # The counts ``new_sync_drops`` was last given.
        self._sync_drops_last: dict[str, int] = {}

    def set_window(self, window_s: float) -> None:
        """Change the window of rates and percentiles (keeps the counters)."""
        self.window_s = window_s
        for meter in self.rates.values():
            meter.window_s = window_s
        self.core_time.window_s = window_s

    def count_input(self, name: str, now_s: float) -> None:
        """Count one message received on input ``name`` (one of ``INPUTS``)."""
        self.rates[name].record(now_s)

    def count_frame(self, now_s: float, core_time_s: float) -> None:
        """Count one frame processed by the core in ``core_time_s``."""
        self.frames_processed += 1
        self.core_time.record(now_s, core_time_s)

    def count_drop(self, reason: str, count: int = 1) -> None:
        """Count ``count`` frames (or messages) dropped for ``reason``."""
        if count > 0:
            self.frames_dropped[reason] += count

    def count_problem(self, code: str) -> None:
        """Count a problem that did not drop a frame (e.g. a bad CameraInfo, a NaN joint)."""
        self.problems[code] += 1

    def count_output(self, topic: str, count: int = 1) -> None:
        """Count messages published on ``topic``."""
        self.outputs[topic] += count

    def set_table_sizes(self, sizes: Mapping[tuple[int, str], int]) -> None:
        """Replace the swing-table size per (body_id, side name)."""
        self.table_sizes = dict(sizes)

    def new_sync_drops(self, sync_drops: Mapping[str, int]) -> dict[str, int]:
        """Return how many of each synchronizer drop happened since the previous call."""
        # Called for every input: nearly always the counts of the previous call, which one
        # C-level comparison settles (``==`` would take Counter's own, in Python).
        if dict.__eq__(self._sync_drops_last, sync_drops) is True:
            return {}
        self._sync_drops_last = dict(sync_drops)
        new = {reason: count - self._sync_drops_seen[reason]
               for reason, count in sync_drops.items() if count > self._sync_drops_seen[reason]}
        self._sync_drops_seen.update(new)
        return new

    def merge_sync_drops(self, sync_drops: Mapping[str, int]) -> dict[str, int]:
        """Return the frame drops plus the synchronizer's drops (prefixed ``sync.``)."""
        merged = dict(self.frames_dropped)
        merged.update({f'sync.{reason}': count for reason, count in sync_drops.items()
                       if count})
        return merged

    def values(self, now_s: float, sync_drops: Mapping[str, int] = {}) -> dict[str, str]:
        """Return the key/values of the report, in a stable order."""
        values = {f'rate {name} (Hz)': f'{meter.rate(now_s):.2f}'
                  for name, meter in self.rates.items()}
        values['frames processed'] = str(self.frames_processed)
        drops = self.merge_sync_drops(sync_drops)
        values['frames dropped'] = str(sum(drops.values()))
        for reason in sorted(drops):
            values[f'dropped {reason}'] = str(drops[reason])
        for code in sorted(self.problems):
            values[f'problem {code}'] = str(self.problems[code])
        times = self.core_time.percentiles(now_s, (50, 99))
        values['core time p50 (ms)'] = f'{times[0] * 1e3:.2f}' if times else 'n/a'
        values['core time p99 (ms)'] = f'{times[1] * 1e3:.2f}' if times else 'n/a'
        for topic in sorted(self.outputs):
            values[f'published {topic}'] = str(self.outputs[topic])
        for (body_id, side) in sorted(self.table_sizes):
            values[f'swing table body {body_id} {side}'] = str(
                self.table_sizes[(body_id, side)])
        return values

    def level(self, now_s: float, sync_drops: Mapping[str, int] = {}) -> tuple[bytes, str]:
        """Return the status level and message since the previous call.

        WARN while inputs arrive but no frame is processed, or when frames were dropped
        since the previous report; OK otherwise.
        """
        dropped = sum(self.merge_sync_drops(sync_drops).values())
        new_drops = dropped - self._dropped_at_last_report
        new_frames = self.frames_processed - self._processed_at_last_report
        self._dropped_at_last_report = dropped
        self._processed_at_last_report = self.frames_processed
        inputs_arrive = any(self.rates[name].rate(now_s) > 0 for name in ('depth', 'skeleton'))
        if inputs_arrive and new_frames == 0:
            return DiagnosticStatus.WARN, 'inputs arrive but no frame was processed'
        if new_drops > 0:
            return DiagnosticStatus.WARN, f'{new_drops} dropped since the last report'
        if not inputs_arrive:
            return DiagnosticStatus.OK, 'waiting for depth and skeletons'
        return DiagnosticStatus.OK, f'{new_frames} frames processed since the last report'


def build_diagnostic_array(stamp: Time, name: str, hardware_id: str, level: bytes,
                           message: str, values: Mapping[str, str]) -> DiagnosticArray:
    """Build a DiagnosticArray holding one status.

    Args:
        stamp: header stamp (the node clock's now: diagnostics describe the node, not a frame).
        name: status name, e.g. ``'kinhand_ros: corrector'``.
        hardware_id: e.g. the depth frame_id.
        level: ``DiagnosticStatus.OK`` / ``WARN`` / ``ERROR``.
        message: one-line summary.
        values: the key/values.

    Returns:
        The message.
    """
    array = DiagnosticArray()
    array.header.stamp = stamp
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    status.values = [KeyValue(key=key, value=value) for key, value in values.items()]
    array.status = [status]
    return array
