"""Start-up and shutdown: SIGINT exits 0 with no traceback, swing tables persist, bad starts."""

import json
import signal

import pytest
import rclpy

from kinhand_ros.conversions import STATE_FORMAT
from node_harness import Client, NodeProcess, frames_of, replay, sim_messages

OUTPUTS = ('skeleton_corrected', '/diagnostics')


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def assert_clean(node: NodeProcess, exit_code: int) -> str:
    output = node.output()
    assert exit_code == 0, output
    assert 'Traceback' not in output and 'Exception' not in output, output
    assert 'Failed to publish log message' not in output, output
    return output


def test_sigint_while_idle_exits_zero(tmp_path):
    node = NodeProcess(tmp_path / 'node.log')
    try:
        assert_clean(node, node.interrupt()) if wait_ready(node) else pytest.fail(node.output())
    finally:
        node.kill()


def wait_ready(node: NodeProcess, timeout_s: float = 30.0) -> bool:
    import time
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and node.alive():
        if 'corrector ready' in node.output():
            return True
        time.sleep(0.05)
    return False


def test_sigint_and_sigterm_while_frames_stream_exit_zero(tmp_path, ros):
    stream = sim_messages(8, seed=11)
    for sig in (signal.SIGINT, signal.SIGTERM):
        node = NodeProcess(tmp_path / f'node_{sig.name}.log')
        client = Client(f'shutdown_client_{sig.name.lower()}', node, outputs=OUTPUTS)
        try:
            assert client.wait_for_discovery(), node.output()
            replay(client, stream[:len(stream) // 2])
            assert client.received['skeleton_corrected'], node.output()
            for message in stream[len(stream) // 2:]:  # no waiting: the node is busy
                client.publish(message.topic, message.raw)
            node.process.send_signal(sig)
            assert_clean(node, node.process.wait(timeout=30))
        finally:
            client.destroy()
            node.kill()


def test_swing_tables_are_saved_at_shutdown_and_loaded_at_start(tmp_path, ros):
    state_file = tmp_path / 'swing_tables.json'
    stream = sim_messages(12, seed=12)
    node = NodeProcess(tmp_path / 'first.log', '-p', f'state_file:={state_file}')
    client = Client('state_client', node, outputs=OUTPUTS)
    try:
        assert client.wait_for_discovery(), node.output()
        replay(client, stream)
        assert len(client.received['skeleton_corrected']) == len(frames_of(stream))
        output = assert_clean(node, node.interrupt())
    finally:
        client.destroy()
        node.kill()
    assert f'swing tables saved to {state_file}' in output
    document = json.loads(state_file.read_text())
    assert document['format'] == STATE_FORMAT
    (body,) = document['state']['bodies'].values()
    assert any(side['table']['entries'] for side in body.values()), 'tables were learned'

    node = NodeProcess(tmp_path / 'second.log', '-p', f'state_file:={state_file}',
                       '-p', 'diagnostics_period_s:=0.2')
    client = Client('state_client_again', node, outputs=OUTPUTS)
    try:
        assert client.wait_for_diagnostics(lambda values: any(
            key.startswith('swing table body ') and int(value) > 0
            for key, value in values.items()), 30.0), (node.output(), client.diagnostics())
        assert 'frames processed' in client.diagnostics()
        assert client.diagnostics()['frames processed'] == '0'
        output = assert_clean(node, node.interrupt())
    finally:
        client.destroy()
        node.kill()
    assert f'swing tables loaded from {state_file}' in output


def test_a_foreign_state_file_is_refused_clearly(tmp_path):
    """(Every kind of bad file is covered in test/conversions/test_state.py; this is the node's side.)"""
    state_file = tmp_path / 'swing_tables.json'
    state_file.write_text(json.dumps({'format': 'someone.else', 'state': {}}))
    words = f'not a {STATE_FORMAT} file'
    node = NodeProcess(tmp_path / 'node.log', '-p', f'state_file:={state_file}')
    try:
        assert wait_ready(node), node.output()
        output = assert_clean(node, node.interrupt())
    finally:
        node.kill()
    assert f'refused swing-table file {state_file}' in output and words in output, output


@pytest.mark.parametrize('override, words', [
    ('median_kernel:=4', 'median_kernel must be odd'),  # refused by the node's validation
    ('hand_length_m:=9.0', 'out of range'),  # refused by rclpy from the descriptor's range
])
def test_an_invalid_start_up_parameter_stops_with_a_clear_message(tmp_path, override, words):
    node = NodeProcess(tmp_path / 'node.log', '-p', override)
    try:
        exit_code = node.process.wait(timeout=30)
    finally:
        node.kill()
    output = node.output()
    assert exit_code == 2 and 'cannot start' in output and words in output, output
    assert 'Traceback' not in output
