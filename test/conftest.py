"""Shared pytest set-up: keep DDS traffic on this machine and out of other runs' way."""

import os
import pathlib
import random

# Discovery stays on loopback, and each test session gets its own domain, so parallel runs
# (and a developer's live nodes) never see each other's topics.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(1, 100)))
# Depth images need a shared-memory segment larger than Fast DDS's 512 KB default.
os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(
    pathlib.Path(__file__).resolve().parents[1] / 'params' / 'fastdds_kinect.xml'))
