"""Skeletons that keep arriving without their depth image: the node names the fix, once.

Over real DDS, twice. First with the loss made deterministic: the client publishes every
frame's skeleton at 30 Hz but the depth image of only two frames in three, while its depth
publisher exists; the node must log, once, the three fixes (the installed Fast DDS
profile's path, the reliable QoS override, another RMW) and report the exact loss rate on
/diagnostics. Then with the real cause: a camera process and the node, neither loading
params/fastdds_kinect.xml, so Fast DDS's 512 KB shared-memory segment loses depth images
(a third to a half of them on the machine this was written on; how many depends on the
host's load, so only "some, and the advice" is asserted).
"""

import os
import subprocess
import sys
import time

import rclpy

from kinhand_ros.node_io import fastdds_profile_path
from node_harness import REPO, Client, NodeProcess, frames_of, sim_messages

FRAMES = 60
RATE_HZ = 30.0
ADVICE = 'the images are lost in transport'


def publish_paced(client: Client, frames, keep) -> None:
    """Publish ``frames`` at 30 Hz, each message for which ``keep(index, message)`` holds."""
    start = time.monotonic()
    for index, frame in enumerate(frames):
        client.spin_until(lambda: time.monotonic() >= start + index / RATE_HZ, 1.0)
        for message in frame:
            if keep(index, message):
                client.publish(message.topic, message.raw)
                if message.topic == 'depth/image_raw':
                    client.spin_for(0.002)


def start(tmp_path, name: str) -> tuple[NodeProcess, Client]:
    node = NodeProcess(tmp_path / f'{name}.log', '-p', 'diagnostics_window_s:=600.0',
                       '-p', 'diagnostics_period_s:=0.5')
    client = Client(name, node, outputs=('skeleton_corrected', '/diagnostics'))
    assert client.wait_for_discovery(), f'no discovery:\n{node.output()}'
    client.spin_for(1.0)  # the node sees the body index publisher
    return node, client


def test_depth_lost_while_a_depth_publisher_exists_names_the_fix_once(tmp_path):
    rclpy.init()
    node, client = start(tmp_path, 'depth_loss_client')
    try:
        frames = frames_of(sim_messages(FRAMES, seed=4))
        publish_paced(client, frames, lambda index, message: (
            message.topic != 'depth/image_raw' or index % 3 != 0))
        lost_by_design = len(range(0, FRAMES, 3))

        def settled(values) -> bool:
            processed = int(values.get('frames processed', 0))
            lost = int(values.get('dropped sync.no_depth', 0))
            return processed + lost >= FRAMES
        assert client.wait_for_diagnostics(settled, 15.0), (client.diagnostics(),
                                                           node.output())
        values = client.diagnostics()
        rate = float(values['depth loss rate'])
        # 20 of 60 by design; a depth image the transport lost as well only adds to it.
        assert lost_by_design / FRAMES - 5e-4 <= rate <= lost_by_design / FRAMES + 0.05, values
        assert abs(rate - int(values['dropped sync.no_depth']) / FRAMES) < 5e-4, values

        output = node.output()
        assert output.count(ADVICE) == 1, output
        advice = next(line for line in output.splitlines() if ADVICE in line)
        assert f'export FASTRTPS_DEFAULT_PROFILES_FILE={fastdds_profile_path()}' in advice
        assert fastdds_profile_path().is_file()
        assert 'the camera driver included' in advice
        assert (f'"qos_overrides.{node.namespace}/depth/image_raw.subscription.reliability: '
                f'reliable" under "{node.namespace}/corrector: ros__parameters:"') in advice
        assert 'export RMW_IMPLEMENTATION=rmw_cyclonedds_cpp' in advice
        assert f'{node.namespace}/depth/image_raw has 1 publisher(s)' in advice
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()


def test_skeletons_without_a_depth_publisher_name_the_remapping_not_the_transport(tmp_path):
    rclpy.init()
    node, client = start(tmp_path, 'no_depth_client')
    try:
        client.node.destroy_publisher(client.publishers.pop('depth/image_raw'))
        topic = f'{node.namespace}/depth/image_raw'
        assert client.spin_until(lambda: client.node.count_publishers(topic) == 0, 10.0)
        client.spin_for(1.0)
        frames = frames_of(sim_messages(FRAMES // 2, seed=4))
        publish_paced(client, frames, lambda index, message: message.topic == 'skeleton')
        assert client.wait_for_diagnostics(
            lambda values: int(values.get('dropped sync.no_depth', 0)) >= FRAMES // 2, 15.0), \
            node.output()
        assert client.diagnostics()['depth loss rate'] == '1.000'
        output = node.output()
        assert f'{topic} has no publisher; remap depth/image_raw' in output, output
        assert ADVICE not in output
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()


def test_a_camera_without_the_profile_loses_depth_and_the_node_says_what_to_do(
        tmp_path, monkeypatch):
    # The node and the camera inherit an environment without the profile; this process
    # (the client, reading /diagnostics) loaded it already.
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE', raising=False)
    rclpy.init()
    # Any steady loss is worth the advice here (the default asks for 10 %).
    node = NodeProcess(tmp_path / 'node.log', '-p', 'diagnostics_window_s:=600.0',
                       '-p', 'depth_loss_warn_share:=0.02')
    client = Client('lossy_client', node, outputs=('/diagnostics',))
    try:
        assert client.wait_for_discovery(), node.output()
        camera = subprocess.run(
            [sys.executable, str(REPO / 'test' / 'lossy_camera.py'), node.namespace,
             str(FRAMES * 3)], env=dict(os.environ), capture_output=True, text=True,
            timeout=120)
        assert camera.returncode == 0, camera.stdout + camera.stderr
        # Skeletons can be lost too, so no count is awaited: the bounded wait (0.2 s) has
        # settled every frame, and /diagnostics (1 Hz) has reported it, within 2.5 s.
        client.spin_for(2.5)
        values = client.diagnostics()
        assert int(values.get('frames processed', 0)) > 0, (values, node.output())
        rate = float(values['depth loss rate'])
        output = node.output()
        assert rate > 0.0 and output.count(ADVICE) == 1, (rate, output)
        assert f'export FASTRTPS_DEFAULT_PROFILES_FILE={fastdds_profile_path()}' in output
        print(f'depth loss without the profile: {rate:.1%} of {FRAMES * 3} frames')
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()
