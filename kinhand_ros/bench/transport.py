"""The DDS transport the node benchmarks run over.

With Fast DDS's defaults (rmw_fastrtps_cpp, the Jazzy default) a 512x424 16UC1 depth image
(434 KB) and its body index (217 KB) overflow the shared-memory transport's 512 KB segment,
and on the best-effort (sensor-data) inputs a large share of them is lost before the node
sees them. The benchmark measures both: the defaults, and a profile with a 16 MB segment
(``params/fastdds_kinect.xml``, what a deployment beside a Kinect should use).
"""

import os
import random
from pathlib import Path
from typing import Optional

PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
# The profile the package ships: a 16 MB shared-memory segment, UDP kept on loopback.
SHIPPED_PROFILE = Path(__file__).resolve().parents[2] / 'params' / 'fastdds_kinect.xml'


def stay_private() -> None:
    """Keep this run's nodes on this machine and on a ROS domain of this process's own
    (unless the caller set one), as the tests do: two benchmarks on one host, on one
    domain, would feed each other's nodes and take each other's outputs, whose stamps are
    the same (every run counts from ``harness.START_STAMP_NS``)."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(1, 100)))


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
