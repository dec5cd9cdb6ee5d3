"""Depth frames lost at 30 Hz under each transport (run: python test/transport_loss.py [frames]).

A camera process (``lossy_camera.py``) feeds the corrector, both in their own processes:

- ``default``: best effort, neither loads params/fastdds_kinect.xml (Fast DDS's 512 KB
  shared-memory segment), as a new user's first run;
- ``profile``: best effort, both load the profile (16 MB segment);
- ``reliable``: no profile, but a reliable publisher and the reliable QoS override on
  every input of the corrector.

Prints, per transport, the frames the node processed, those whose depth never arrived, the
node's ``depth loss rate`` and whether it logged the transport advice.
"""

import os
import pathlib
import subprocess
import sys
import tempfile

import rclpy

from kinhand_ros.node_io import INPUTS, fastdds_profile_path
from node_harness import REPO, Client
from test_node_qos import OverriddenNode

PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
TRANSPORTS = ('default', 'profile', 'reliable')


def measure(transport: str, frames: int, folder: pathlib.Path) -> str:
    env = dict(os.environ)
    env.pop(PROFILE_VARIABLE, None)
    if transport == 'profile':
        env[PROFILE_VARIABLE] = str(fastdds_profile_path())
    overrides = ({f'qos_overrides.{{ns}}/{topic}.subscription.reliability': 'reliable'
                  for topic, _ in INPUTS.values()} if transport == 'reliable' else {})
    saved = dict(os.environ)
    os.environ.clear()
    os.environ.update(env)  # the node process inherits it
    try:
        node = OverriddenNode(folder / f'{transport}.log', overrides,
                              '-p', 'diagnostics_window_s:=600.0')
    finally:
        os.environ.clear()
        os.environ.update(saved)
    client = Client(f'transport_loss_{transport}', node, outputs=('/diagnostics',))
    try:
        assert client.wait_for_discovery(), node.output()
        camera = subprocess.run(
            [sys.executable, str(REPO / 'test' / 'lossy_camera.py'), node.namespace,
             str(frames)] + (['reliable'] if transport == 'reliable' else []),
            env=env, capture_output=True, text=True, timeout=120 + frames / 10)
        assert camera.returncode == 0, camera.stdout + camera.stderr
        client.spin_for(2.5)
        values = client.diagnostics()
        advised = 'the images are lost in transport' in node.output()
        return (f'{transport:9s} {values.get("frames processed", "0"):>9s} '
                f'{values.get("dropped sync.no_depth", "0"):>8s} '
                f'{values.get("depth loss rate", "n/a"):>10s}  {"yes" if advised else "no"}')
    finally:
        client.destroy()
        node.interrupt()


def main(frames: int = 300) -> None:
    rclpy.init()
    try:
        with tempfile.TemporaryDirectory() as folder:
            print(f'{frames} frames (one body) at 30 Hz, 512x424 depth and body index')
            print('transport processed no depth loss rate  advice logged')
            for transport in TRANSPORTS:
                print(measure(transport, frames, pathlib.Path(folder)), flush=True)
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 300)
