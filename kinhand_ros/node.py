"""The ``corrector`` node: a thin rclpy shell over ``kinhand_ros.core.HandCorrector``.

Wiring only. Inputs (sensor-data QoS): ``depth/image_raw``, ``depth/camera_info``,
``skeleton`` and, optionally, ``body_index/image_raw``. Outputs (reliable): ``hand_left``,
``hand_right``, ``wrist_left``, ``wrist_right`` (primary body), ``skeleton_corrected`` and
``skeleton_corrected/status`` (every body), ``markers`` and ``/diagnostics``. Messages are
converted by ``kinhand_ros.conversions``, paired by ``kinhand_ros.sync`` and counted by
``kinhand_ros.diagnostics``; every setting is a parameter (``params/corrector.yaml``), and
every topic's QoS can be overridden from the params file (``kinhand_ros.node_io``, which
declares the parameters and creates the topics).

Run: ``python -m kinhand_ros.node --ros-args --params-file params/corrector.yaml``.
"""

import collections
import gc
import signal
import sys
import threading
import time
from typing import Any, Optional

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from kinhand_ros import conversions, garbage, node_io, node_state
from kinhand_ros.conversions import ConversionError, MarkerStyle
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.corrector import HandCorrector
from kinhand_ros.core.types import FrameResult
from kinhand_ros.diagnostics import (ChurnDetector, CorrectorDiagnostics, DepthLossMonitor,
                                     ReportClock, WarningThrottle, build_diagnostic_array)
from kinhand_ros.node_config import NodeConfig, all_settings
from kinhand_ros.sync import DROP_REASONS, StampSynchronizer, SyncedFrame

# How often the synchronizer's bounded waits are checked.
SYNC_POLL_PERIOD_S = 0.02
# While frames came this recently, a due /diagnostics report waits for the end of the next
# frame's outputs instead of landing between a frame's inputs and its points.
DIAGNOSTICS_DEFER_S = 0.1


class CorrectorNode(Node):
    """Corrects the hands and wrists of every skeleton from the depth image."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare the parameters, build the core and connect every topic.

        Raises:
            ValueError: a parameter override is invalid (the message says which and why).
        """
        super().__init__('corrector', **kwargs)
        self._core_config, self._settings = node_io.declare_settings(self)

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        started = time.monotonic()
        self._corrector = HandCorrector(self._core_config)
        loaded_s = time.monotonic() - started
        if loaded_s > 5.0:
            # numba compiled the kernels: the first start after installing (later ones load
            # them from numba's cache in about a second).
            self.get_logger().info(f"compiled the core's kernels in {loaded_s:.0f} s "
                                   '(once after installing; cached for later starts)')
        self._sync = StampSynchronizer()
        self._diagnostics = CorrectorDiagnostics(self._settings.diagnostics_window_s)
        self._throttle = WarningThrottle(self._settings.warn_throttle_s)
        self._churn = ChurnDetector(self._settings.churn_window_s,
                                    self._settings.churn_max_new_ids)
        self._depth_loss = DepthLossMonitor()
        self._apply_node_settings()
        self._intrinsics = self._settings.default_intrinsics()
        self._have_camera_info = False
        # The last valid CameraInfo less its stamp: a camera repeats it with every frame.
        self._camera_info_key: Optional[bytes] = None
        self._frame_id = ''
        self._points_stamps: collections.deque[int] = collections.deque(maxlen=16)
        self._last_frame_s = -float('inf')
        self._diagnostics_due = False
        if self._settings.state_file:
            node_state.load_swing_tables(self._corrector, self._settings.state_file,
                                         self.get_logger())

        self._inputs = node_io.create_inputs(self, {
            'depth': self._on_depth, 'camera_info': self._on_camera_info,
            'skeleton': self._on_skeleton, 'body_index': self._on_body_index}, self._settings)
        self._outputs = node_io.create_outputs(self, self._settings)
        self._depth_topic = self._inputs['depth'].topic_name  # fixed once created
        node_io.warn_unused_qos_overrides(self, self._depth_topic)

        # One timer, which also sends /diagnostics when due: each timer or guard condition is
        # one more entity in every wait of rclpy's executor (about 5 us each, in Python).
        self.create_timer(SYNC_POLL_PERIOD_S, self._on_poll, clock=self._steady)
        self._report_clock = ReportClock(self._settings.diagnostics_period_s, self._now_s())
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.get_logger().info(
            f'corrector ready: {len(all_settings())} parameters, '
            f'primary body {self._settings.primary_body}, body index '
            f'{self._settings.body_index_mode}')

    # Parameters.

    def _candidates(self, parameters: list[Parameter]) -> tuple[CorrectorConfig, NodeConfig]:
        return node_io.candidate_settings(self._core_config, self._settings, parameters)

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        # Names this node does not own (use_sim_time, qos overrides...) are accepted.
        core, node = self._candidates(parameters)
        reason = core.validate() or node.validate()
        return SetParametersResult(successful=reason is None, reason=reason or '')

    def _on_parameters_set(self, parameters: list[Parameter]) -> None:
        core, node = self._candidates(parameters)
        if core != self._core_config:
            self._core_config = core
            self._corrector.set_config(core)  # applies from the next frame
        if node != self._settings:
            self._settings = node
            self._apply_node_settings()
            self._intrinsics = (self._intrinsics if self._have_camera_info
                                else node.default_intrinsics())
        self.get_logger().info('parameters set: ' + ', '.join(
            f'{p.name}={p.value!r}' for p in parameters))

    def _apply_node_settings(self) -> None:
        settings = self._settings
        self._sync.configure(
            tolerance_ns=settings.sync_tolerance_ns,
            max_wait_ns=settings.sync_max_wait_ns,
            max_pending=settings.sync_buffer_frames,
            expect_body_index=self._sync.expect_body_index and settings.body_index_mode != 'off')
        self._diagnostics.set_window(settings.diagnostics_window_s)
        self._throttle.period_s = settings.warn_throttle_s
        self._churn.window_s = settings.churn_window_s
        self._churn.max_new_ids = settings.churn_max_new_ids
        self._depth_loss.window_s = settings.diagnostics_window_s
        self._depth_loss.warn_share = settings.depth_loss_warn_share
        self._depth_loss.repeat_s = settings.depth_loss_repeat_s
        self._marker_style = MarkerStyle(settings.marker_lifetime_s, settings.marker_scale_m,
                                         settings.marker_raw_colour,
                                         settings.marker_corrected_colour, settings.marker_alpha)

    # Inputs.

    # Waits and rates run on the monotonic clock, whatever the ROS clock (sim time) does.
    _now_ns = staticmethod(time.monotonic_ns)
    _now_s = staticmethod(time.monotonic)

    def _on_depth(self, raw: bytes) -> None:
        now = self._now_ns()
        self._diagnostics.count_input('depth', self._now_s())
        msg = self._decode(conversions.image_from_cdr, raw, 'depth')
        if msg is not None:
            # Decoded now: the frame's last message (its skeleton) finds the pixels ready.
            self._process(self._sync.add_depth(conversions.stamp_to_ns(msg.header.stamp),
                                               conversions.decode_depth(msg), now))

    def _on_skeleton(self, raw: bytes) -> None:
        now = self._now_ns()
        self._diagnostics.count_input('skeleton', self._now_s())
        msg = self._decode(conversions.skeleton_from_cdr, raw, 'skeleton')
        if msg is not None:
            self._process(self._sync.add_skeleton(conversions.stamp_to_ns(msg.header.stamp),
                                                  int(msg.body_id), msg, now))

    def _on_body_index(self, raw: bytes) -> None:
        now = self._now_ns()
        self._diagnostics.count_input('body_index', self._now_s())
        if self._settings.body_index_mode == 'off':
            return
        msg = self._decode(conversions.image_from_cdr, raw, 'body_index')
        if msg is not None:
            self._process(self._sync.add_body_index(conversions.stamp_to_ns(msg.header.stamp),
                                                    conversions.decode_body_index(msg), now))

    def _on_camera_info(self, raw: bytes) -> None:
        self._diagnostics.count_input('camera_info', self._now_s())
        key = conversions.cdr_without_stamp(raw)
        if key is not None and key == self._camera_info_key:
            return  # the intrinsics in use, again
        msg = self._decode(conversions.camera_info_from_cdr, raw, 'camera_info')
        if msg is None:
            return
        try:
            intrinsics = conversions.camera_info_to_intrinsics(msg)
        except ConversionError as error:
            self._problem(error.code, f'CameraInfo ignored: {error}')
            return
        if intrinsics != self._intrinsics or not self._have_camera_info:
            self.get_logger().info(f'intrinsics from CameraInfo: {intrinsics}')
        self._intrinsics = intrinsics
        self._have_camera_info = True
        self._camera_info_key = key

    def _on_poll(self) -> None:
        body_index = self._inputs['body_index']
        expect = (self._settings.body_index_mode == 'auto'
                  and body_index.get_publisher_count() > 0)
        if expect != self._sync.expect_body_index:
            self._sync.expect_body_index = expect
            self.get_logger().info(f'body index {"paired" if expect else "not paired"}: '
                                   f'{body_index.topic_name} has '
                                   f'{"a" if expect else "no"} publisher')
        self._process(self._sync.poll(self._now_ns()))
        self._check_depth_loss()
        now_s = self._now_s()
        if self._report_clock.due(now_s):
            self._on_diagnostics()
        elif self._diagnostics_due and now_s - self._last_frame_s >= DIAGNOSTICS_DEFER_S:
            self._publish_diagnostics()  # the frames stopped

    def _check_depth_loss(self) -> None:
        sync, now_s = self._sync, self._now_s()
        self._depth_loss.observe(now_s, sync.stamps_with_depth, sync.stamps_without_depth,
                                 sync.drops['depth_without_skeleton'])
        depth_topic = self._depth_topic
        cause = self._depth_loss.check(now_s, lambda: self.count_publishers(depth_topic))
        if cause is not None:
            self.get_logger().warning(node_io.depth_loss_advice(
                cause, *self._depth_loss.counts(now_s), depth_topic,
                self.count_publishers(depth_topic), self.get_fully_qualified_name(),
                self._settings.sync_tolerance_s))

    # Processing and outputs.

    def _process(self, frames: list[SyncedFrame]) -> None:
        for reason, count in self._diagnostics.new_sync_drops(self._sync.drops).items():
            if self._throttle.allow(f'sync.{reason}', self._now_s()):
                self.get_logger().warning(f'{count} {DROP_REASONS[reason]} ({reason})'
                                          + node_io.drop_hint(self, reason, self._depth_topic))
        for synced in frames:
            self._process_one(synced)

    def _process_one(self, synced: SyncedFrame) -> None:
        try:
            decoded = conversions.frame_from_messages(
                synced.stamp_ns, synced.depth, synced.skeletons, synced.body_index,
                self._intrinsics, self._settings.check_frame_id)
        except ConversionError as error:
            source = 'CameraInfo' if self._have_camera_info else 'default intrinsics'
            detail = f' ({source})' if error.code == 'camera_info_size_mismatch' else ''
            self._drop(error.code, f'frame {synced.stamp_ns} skipped: {error}{detail}')
            return
        received_s = self._now_s()
        try:
            result = self._corrector.process(decoded.frame)
        except Exception as error:  # noqa: BLE001 - a core bug must not stop the node
            self._report_frame(synced, decoded, received_s)
            self._drop('core_error', f'frame {synced.stamp_ns}: the core failed: {error!r}')
            return
        self._publish(synced, decoded, result)
        # The bookkeeping waits until the points are out: none of it changes them.
        self._report_frame(synced, decoded, received_s)
        self._diagnostics.count_frame(self._now_s(), result.core_time_s)
        self._frame_id = decoded.frame_id
        self._last_frame_s = self._now_s()
        if self._diagnostics_due:
            self._publish_diagnostics()
        garbage.collect_between_frames()

    def _report_frame(self, synced: SyncedFrame, decoded: conversions.FrameInput,
                      received_s: float) -> None:
        for code in decoded.problems:
            self._problem(code, f'frame {synced.stamp_ns}: {code} (repaired, frame processed)')
        if synced.out_of_order:
            self._problem('out_of_order', f'frame {synced.stamp_ns}: out_of_order (older than '
                          'a frame already processed; processed anyway)')
        for _ in range(self._churn.observe(synced.body_ids, received_s)):
            self._problem('body_id_churn', f'frame {synced.stamp_ns}: body_id_churn (more '
                          f'than {self._churn.max_new_ids} new body ids within '
                          f'{self._churn.window_s} s; each new id starts empty swing tables)')

    def _publish(self, synced: SyncedFrame, decoded: conversions.FrameInput,
                 result: FrameResult) -> None:
        if not self.context.ok():
            return  # shutting down (SIGINT/SIGTERM)
        settings, raws = self._settings, decoded.raws
        frame_id = settings.output_frame_id or decoded.frame_id
        # The points and skeletons go out serialized by conversions (no message objects).
        prefix = conversions.cdr_header_of(synced.stamp_ns, frame_id)
        if settings.publish_points and synced.stamp_ns not in self._points_stamps:
            points = node_io.point_payloads(prefix, result, raws, settings.primary_body)
            if points is not None:
                self._points_stamps.append(synced.stamp_ns)
                # Back to back, before anything else: what a controller waits for.
                for topic, payload in points:
                    self._outputs.points[topic].publish(payload)
                for topic, _ in points:
                    self._diagnostics.count_output(topic)
        node_io.publish_extras(self._outputs, settings, self._diagnostics.count_output,
                               (synced.stamp_ns, frame_id), prefix, result, raws,
                               self._marker_style)

    def _on_diagnostics(self) -> None:
        if not self._settings.publish_diagnostics:
            return
        if self._now_s() - self._last_frame_s < DIAGNOSTICS_DEFER_S:
            self._diagnostics_due = True  # sent after the next frame's outputs
            return
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        self._diagnostics_due = False
        now_s = self._now_s()
        self._diagnostics.set_table_sizes({(body_id, side.value): size for (body_id, side), size
                                           in self._corrector.table_sizes().items()})
        level, message = self._diagnostics.level(now_s, self._sync.drops)
        values = self._diagnostics.values(now_s, self._sync.drops)
        values['intrinsics'] = 'CameraInfo' if self._have_camera_info else 'defaults'
        values['body index paired'] = str(self._sync.expect_body_index)
        loss_rate = self._depth_loss.loss_rate(now_s)
        values['depth loss rate'] = 'n/a' if loss_rate is None else f'{loss_rate:.3f}'
        for name, count in self._sync.pending().items():
            values[f'pending {name}'] = str(count)
        self._outputs.diagnostics.publish(build_diagnostic_array(
            self.get_clock().now().to_msg(), f'{self.get_fully_qualified_name()}: hand correction',
            self._frame_id, level, message, values))

    def _decode(self, decode: Any, raw: bytes, what: str) -> Any:
        """``decode(raw)``, or None (counted, logged) for bytes that are no such message."""
        try:
            return decode(raw)
        except Exception as error:  # noqa: BLE001 - whatever the deserializer raises
            self._problem(f'undecodable_{what}', f'{what} message ignored: {error}')
            return None

    def _drop(self, code: str, text: str) -> None:
        self._diagnostics.count_drop(code)
        if self._throttle.allow(code, self._now_s()):
            self.get_logger().warning(text)

    def _problem(self, code: str, text: str) -> None:
        self._diagnostics.count_problem(code)
        if self._throttle.allow(code, self._now_s()):
            self.get_logger().warning(text)

    # Swing-table persistence.

    def save_state(self) -> None:
        """Write the swing tables to ``state_file`` (when set), atomically."""
        if self._settings.state_file:
            # Should the context be gone already, /rosout is too: log to the console only.
            logger = (self.get_logger() if self.context.ok()
                      else rclpy.logging.get_logger(f'{self.get_name()}.shutdown'))
            node_state.save_swing_tables(self._corrector, self._settings.state_file, logger)


def main(args: Optional[list[str]] = None) -> int:
    """Run the corrector until SIGINT/SIGTERM; return the process exit code.

    rclpy's own signal handlers shut the context down (or raise KeyboardInterrupt) in the
    middle of whatever callback runs, so a publish or a take can fail with a traceback.
    Instead, SIGINT and SIGTERM only ask the spin loop to stop after the current callback;
    the swing tables are then saved and everything is shut down in order.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    node = None
    code = 0
    try:
        node = CorrectorNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)

        def request_stop(signum: int, frame: Any) -> None:
            stop.set()
            executor.wake()  # the executor's own guard condition, in every wait

        signal.signal(signal.SIGINT, request_stop)
        signal.signal(signal.SIGTERM, request_stop)
        # Everything built so far lives as long as the node: out of the cyclic collector,
        # whose full passes over it stalled a frame for about 30 ms.
        gc.freeze()
        while not stop.is_set():
            # No timeout: rclpy would make a timer for it in every wait. The poll timer
            # (20 ms) and the executor's guard condition end each wait soon enough.
            executor.spin_once()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, InvalidParameterValueException, InvalidParameterTypeException) as error:
        if node is not None:
            raise
        rclpy.logging.get_logger('corrector').fatal(f'cannot start: {error}')
        code = 2
    finally:
        if node is not None:
            node.save_state()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
