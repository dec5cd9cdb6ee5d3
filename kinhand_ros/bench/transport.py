"""The DDS transport the node benchmarks run over.

With Fast DDS's defaults (rmw_fastrtps_cpp, the Jazzy default) a 512x424 16UC1 depth image
(434 KB) and its body index (217 KB) overflow the shared-memory transport's 512 KB segment,
and on the best-effort (sensor-data) inputs a large share of them is lost before the node
sees them. The benchmark measures both: the defaults, and a profile with a 16 MB segment
(``params/fastdds_kinect.xml``, what a deployment beside a Kinect should use).
"""

import os
from pathlib import Path
from typing import Optional

PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
# The profile the package ships: a 16 MB shared-memory segment, UDP kept on loopback.
SHIPPED_PROFILE = Path(__file__).resolve().parents[2] / 'params' / 'fastdds_kinect.xml'


def large_shm_profile() -> Path:
    """Return the large shared-memory Fast DDS profile (the one in ``params/``)."""
    return SHIPPED_PROFILE


def environment(profile: Optional[Path]) -> dict[str, str]:
    """This process's environment with the Fast DDS profile set (``None``: the defaults)."""
    env = dict(os.environ)
    env.pop(PROFILE_ENV, None)
    env.pop('FASTDDS_DEFAULT_PROFILES_FILE', None)
    if profile is not None:
        env[PROFILE_ENV] = str(profile)
    return env
