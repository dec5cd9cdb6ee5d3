"""Diagnostics: rates, percentiles, counters, levels and the DiagnosticArray."""

import collections

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus

from kinhand_ros.diagnostics import (ChurnDetector, CorrectorDiagnostics, DepthLossMonitor,
                                     RateMeter, ReportClock,
                                     WarningThrottle, WindowPercentiles,
                                     build_diagnostic_array)


def test_rate_meter_counts_events_within_the_window():
    meter = RateMeter(window_s=2.0)
    for index in range(60):
        meter.record(index / 30.0)  # 30 Hz for 2 s
    assert meter.rate(59 / 30.0) == 30.0
    assert meter.rate(3.0) == 29 / 2.0  # the 29 events after t = 1 s
    assert meter.rate(10.0) == 0.0


def test_rate_meter_forgets_old_events_exactly_at_the_window_edge():
    meter = RateMeter(window_s=1.0)
    meter.record(0.0)
    meter.record(0.5)
    assert meter.rate(0.99) == 2.0
    assert meter.rate(1.0) == 1.0
    assert meter.rate(1.5) == 0.0


def test_window_percentiles_match_numpy_and_expire():
    stats = WindowPercentiles(window_s=10.0)
    values = np.random.default_rng(3).exponential(0.01, size=500)
    for index, value in enumerate(values):
        stats.record(index * 0.01, float(value))
    p50, p99 = stats.percentiles(4.99, (50, 99))
    assert np.isclose(p50, np.percentile(values, 50))
    assert np.isclose(p99, np.percentile(values, 99))
    assert stats.percentiles(100.0, (50,)) is None


def test_values_report_every_required_quantity():
    diagnostics = CorrectorDiagnostics(window_s=1.0)
    for index in range(30):
        now = index / 30.0
        diagnostics.count_input('depth', now)
        diagnostics.count_input('skeleton', now)
        diagnostics.count_frame(now, 0.004 + 0.001 * (index % 3))
    diagnostics.count_drop('camera_info_size_mismatch', 2)
    diagnostics.count_problem('nonfinite_joint')
    diagnostics.count_output('hand_left', 30)
    diagnostics.set_table_sizes({(7, 'left'): 12, (7, 'right'): 3})
    values = diagnostics.values(29 / 30.0, {'no_depth': 4, 'duplicate_depth': 0})
    assert values['rate depth (Hz)'] == '30.00'
    assert values['rate body_index (Hz)'] == '0.00'
    assert values['frames processed'] == '30'
    assert values['frames dropped'] == '6'
    assert values['dropped camera_info_size_mismatch'] == '2'
    assert values['dropped sync.no_depth'] == '4'
    assert 'dropped sync.duplicate_depth' not in values
    assert values['problem nonfinite_joint'] == '1'
    assert values['core time p50 (ms)'] == '5.00'
    assert float(values['core time p99 (ms)']) > 5.0
    assert values['swing table body 7 left'] == '12'
    assert values['swing table body 7 right'] == '3'
    assert values['published hand_left'] == '30'


def test_level_warns_on_new_drops_and_on_inputs_without_frames():
    diagnostics = CorrectorDiagnostics(window_s=1.0)
    assert diagnostics.level(0.0)[0] == DiagnosticStatus.OK
    diagnostics.count_input('depth', 1.0)
    assert diagnostics.level(1.0)[0] == DiagnosticStatus.WARN
    diagnostics.count_input('depth', 1.5)
    diagnostics.count_frame(1.5, 0.01)
    assert diagnostics.level(1.6)[0] == DiagnosticStatus.OK
    diagnostics.count_input('depth', 1.7)
    diagnostics.count_frame(1.7, 0.01)
    level, message = diagnostics.level(1.8, {'no_depth': 3})
    assert level == DiagnosticStatus.WARN and '3 dropped' in message
    diagnostics.count_input('depth', 1.9)
    diagnostics.count_frame(1.9, 0.01)
    assert diagnostics.level(2.0, {'no_depth': 3})[0] == DiagnosticStatus.OK


def test_build_diagnostic_array_keeps_order_and_fields():
    array = build_diagnostic_array(Time(sec=5, nanosec=6), 'kinhand_ros: corrector', 'cam',
                                   DiagnosticStatus.WARN, 'msg', {'b': '1', 'a': '2'})
    assert (array.header.stamp.sec, array.header.stamp.nanosec) == (5, 6)
    (status,) = array.status
    assert status.level == DiagnosticStatus.WARN and status.hardware_id == 'cam'
    assert [(kv.key, kv.value) for kv in status.values] == [('b', '1'), ('a', '2')]


def test_warning_throttle_is_per_code():
    throttle = WarningThrottle(period_s=5.0)
    assert throttle.allow('bad_encoding', 0.0)
    assert not throttle.allow('bad_encoding', 4.9)
    assert throttle.allow('zero_size', 4.9)
    assert throttle.allow('bad_encoding', 5.0)
    assert throttle.suppressed['bad_encoding'] == 1


def test_new_sync_drops_reports_only_what_is_new():
    diagnostics = CorrectorDiagnostics()
    assert diagnostics.new_sync_drops({'no_depth': 2}) == {'no_depth': 2}
    assert diagnostics.new_sync_drops({'no_depth': 2}) == {}
    assert diagnostics.new_sync_drops({'no_depth': 3, 'duplicate_depth': 1}) == {
        'no_depth': 1, 'duplicate_depth': 1}


def test_new_sync_drops_of_a_counter_changed_in_place():
    diagnostics, drops = CorrectorDiagnostics(), collections.Counter()
    assert diagnostics.new_sync_drops(drops) == {}
    drops['no_depth'] += 1
    assert diagnostics.new_sync_drops(drops) == {'no_depth': 1}
    assert diagnostics.new_sync_drops(drops) == {}, 'the same counts again'
    drops['no_depth'] += 2
    drops['late_skeleton'] += 1
    assert diagnostics.new_sync_drops(drops) == {'no_depth': 2, 'late_skeleton': 1}
    assert diagnostics.new_sync_drops(collections.Counter(drops)) == {}


def test_churn_is_new_ids_beyond_the_limit_within_the_window():
    detector = ChurnDetector(window_s=2.0, max_new_ids=3)
    assert detector.observe([1, 2], 0.0) == 0
    assert detector.observe([1, 2], 0.1) == 0, 'the same bodies are not new'
    assert detector.observe([3], 0.2) == 0
    assert detector.observe([4, 5], 0.3) == 2
    assert detector.observe([6], 3.0) == 0, 'the earlier new ids left the window'


def feed(monitor, frames, lost_every=0, unmatched_every=0, start_s=0.0, totals=(0, 0, 0)):
    """30 Hz frames into ``monitor``: every ``lost_every``-th loses its depth; returns totals."""
    with_depth, without_depth, unmatched = totals
    for index in range(frames):
        lost = lost_every and index % lost_every == 0
        without_depth += bool(lost)
        with_depth += not lost
        unmatched += bool(unmatched_every and index % unmatched_every == 0)
        monitor.observe(start_s + index / 30.0, with_depth, without_depth, unmatched)
    return with_depth, without_depth, unmatched


def test_depth_loss_rate_is_the_share_of_frames_without_depth_over_the_window():
    monitor = DepthLossMonitor(window_s=2.0)
    assert monitor.loss_rate(0.0) is None
    totals = feed(monitor, 60, lost_every=3)
    assert monitor.loss_rate(59 / 30.0) == 20 / 60
    feed(monitor, 60, start_s=2.0, totals=totals)  # then two seconds without loss
    assert monitor.loss_rate(4.0 - 1 / 30.0) == 0.0
    assert monitor.loss_rate(10.0) is None


def test_depth_loss_warns_once_then_only_after_the_repeat_period():
    monitor = DepthLossMonitor(window_s=2.0, warn_share=0.1, repeat_s=60.0, min_frames=15)
    warnings = []
    totals = (0, 0, 0)
    for second in range(0, 130, 2):
        totals = feed(monitor, 60, lost_every=3, start_s=float(second), totals=totals)
        warnings.append((second, monitor.check(second + 2.0, depth_publishers=lambda: 1)))
    due = [second for second, cause in warnings if cause]
    assert due == [0, 60, 120]
    assert {cause for _, cause in warnings if cause} == {'transport'}


def test_depth_loss_is_no_warning_below_the_share_without_a_publisher_or_with_few_frames():
    low = DepthLossMonitor(warn_share=0.1)
    feed(low, 100, lost_every=20)  # 5 %
    assert low.check(4.0, depth_publishers=lambda: 1) is None
    nobody = DepthLossMonitor()
    feed(nobody, 60, lost_every=1)
    assert nobody.check(2.0, depth_publishers=lambda: 0) is None
    assert nobody.loss_rate(2.0) == 1.0  # still reported on /diagnostics
    assert nobody.check(2.0, depth_publishers=lambda: 1) == 'transport'  # once one appears
    few = DepthLossMonitor(min_frames=15)
    feed(few, 14, lost_every=1)
    assert few.check(0.5, depth_publishers=lambda: 1) is None
    feed(few, 1, lost_every=1, start_s=0.5, totals=(0, 14, 0))
    assert few.check(0.5, depth_publishers=lambda: 1) == 'transport'


def test_the_publisher_count_is_asked_only_when_a_warning_is_otherwise_due():
    monitor = DepthLossMonitor(window_s=600.0, warn_share=0.5)
    asked = []

    def publishers() -> int:
        asked.append(True)
        return 1
    totals = feed(monitor, 60, lost_every=3)  # 33 %: below the share
    assert monitor.check(2.0, publishers) is None and not asked
    feed(monitor, 60, lost_every=1, start_s=2.0, totals=totals)  # now 67 %
    assert monitor.check(4.0, publishers) == 'transport' and len(asked) == 1
    assert monitor.check(4.1, publishers) is None and len(asked) == 1  # within repeat_s


def test_depth_loss_with_depth_images_expiring_unmatched_blames_the_stamps():
    monitor = DepthLossMonitor()
    feed(monitor, 60, lost_every=1, unmatched_every=1)
    assert monitor.check(2.0, depth_publishers=lambda: 1) == 'stamps'


def test_a_report_is_due_once_per_period_checked_every_poll():
    clock = ReportClock(0.25, now_s=10.0)
    polls = [10.0 + 0.02 * index for index in range(1, 101)]  # 2 s of 20 ms polls
    due = [now for now in polls if clock.due(now)]
    assert len(due) == 8, due
    # A late check does not shift the later reports: each within a poll of its period.
    for index, now in enumerate(due, start=1):
        assert 10.0 + 0.25 * index <= now + 1e-9 < 10.0 + 0.25 * index + 0.02
    assert not clock.due(due[-1] + 0.01)


def test_after_a_stall_the_next_report_is_a_period_on():
    clock = ReportClock(1.0, now_s=0.0)
    assert clock.due(5.5), 'overdue'
    assert not clock.due(5.6), 'not again at once'
    assert not clock.due(6.4)
    assert clock.due(6.5)
