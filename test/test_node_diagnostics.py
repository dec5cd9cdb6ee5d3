"""The node over real DDS: /diagnostics keeps its period while frames stream at 30 Hz.

While frames flow, a due report waits for the end of the next frame's outputs (so it never
lands between a frame's inputs and its points); it must still come once per period, and
keep coming when the frames stop. A clean Ctrl-C ends it.
"""

import time

import pytest
import rclpy

from node_harness import Client, NodeProcess, frames_of, sim_messages, stamp_ns

N_FRAMES = 75
RATE_HZ = 30.0
PERIOD_S = 0.25


@pytest.fixture(scope='module')
def streamed(tmp_path_factory):
    """Stream the frames at 30 Hz; return the reports counted during and after, the frames
    the node processed and its exit code after Ctrl-C."""
    frames = frames_of(sim_messages(N_FRAMES, seed=3))
    rclpy.init()
    node = NodeProcess(tmp_path_factory.mktemp('node') / 'node.log', '-p',
                       f'diagnostics_period_s:={PERIOD_S}')
    client = Client('diagnostics_client', node, outputs=('skeleton_corrected', '/diagnostics'))
    try:
        assert client.wait_for_discovery(), f'no discovery:\n{node.output()}'
        assert client.publish_until('depth/camera_info', frames[0][0].raw, lambda: (
            client.diagnostics().get('body index paired') == 'True')), node.output()
        reports = client.received['/diagnostics']
        before = len(reports)
        started = time.monotonic()
        for index, frame in enumerate(frames):
            for message in frame:
                client.publish(message.topic, message.raw)
            slot = started + (index + 1) / RATE_HZ
            client.spin_until(lambda: time.monotonic() >= slot, 1.0)
        streamed_s = time.monotonic() - started
        during = len(reports) - before
        client.spin_for(1.0)
        after = len(reports) - before - during
        processed = {stamp_ns(msg) for msg in client.received['skeleton_corrected']}
        exit_code = node.interrupt()
        yield streamed_s, during, after, len(processed), (exit_code, node.output())
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()


def test_frames_flowed_through_the_node(streamed):
    _, _, _, processed, _ = streamed
    assert processed >= N_FRAMES // 2, processed


def test_reports_keep_their_period_while_frames_stream(streamed):
    streamed_s, during, _, _, _ = streamed
    # Each deferred report waits at most a frame period (33 ms) of its 250 ms.
    assert during >= 0.6 * streamed_s / PERIOD_S, (during, streamed_s)


def test_reports_keep_coming_after_the_frames_stop(streamed):
    _, _, after, _, _ = streamed
    assert after >= 2, after


def test_ctrl_c_stops_the_node_cleanly(streamed):
    exit_code, output = streamed[-1]
    assert exit_code == 0, output
    assert 'Traceback' not in output, output
