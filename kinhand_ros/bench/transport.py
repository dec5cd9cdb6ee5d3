"""The DDS transport the node benchmarks run over.

With Fast DDS's defaults (rmw_fastrtps_cpp, the Jazzy default) a 512x424 16UC1 depth image
(434 KB) and its body index (217 KB) overflow the shared-memory transport's 512 KB segment,
and on the best-effort (sensor-data) inputs a large share of them is lost before the node
sees them. The benchmark measures both: the defaults, and a profile with a 16 MB segment
(what a deployment beside a Kinect should use).
"""

import os
from pathlib import Path
from typing import Optional

PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
SEGMENT_BYTES = 16 * 2**20

LARGE_SHM_PROFILE = f'''<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>large_shm</transport_id>
      <type>SHM</type>
      <segment_size>{SEGMENT_BYTES}</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="kinhand_large_shm" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>large_shm</transport_id>
        <transport_id>udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
'''


def write_profile(directory: Path) -> Path:
    """Write the large shared-memory Fast DDS profile into ``directory``; return its path."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / 'fastdds_large_shm.xml'
    path.write_text(LARGE_SHM_PROFILE)
    return path


def environment(profile: Optional[Path]) -> dict[str, str]:
    """This process's environment with the Fast DDS profile set (``None``: the defaults)."""
    env = dict(os.environ)
    env.pop(PROFILE_ENV, None)
    env.pop('FASTDDS_DEFAULT_PROFILES_FILE', None)
    if profile is not None:
        env[PROFILE_ENV] = str(profile)
    return env
