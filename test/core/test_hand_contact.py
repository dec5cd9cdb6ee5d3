"""Tests of kinhand_ros.core.hand_contact: a hand's rim on another surface at its depth."""

import numpy as np

from kinhand_ros.core.body_region import BodyRegion, Roi
from kinhand_ros.core.hand_centroid import HandSegment
from kinhand_ros.core.hand_contact import contact_share
from kinhand_ros.core.types import Intrinsics

# 5 mm pixels at the hand's depth.
CAMERA = Intrinsics(200.0, 200.0, 40.0, 30.0, 80, 60)
HAND_DEPTH_M = 1.0
# The arm runs along the image's x axis, left to right: the forearm to the wrist at column
# 40, then an 8 cm hand.
ELBOW = np.array([-0.15, 0.0, HAND_DEPTH_M])
WRIST = np.array([0.0, 0.0, HAND_DEPTH_M])
HAND_ROWS, HAND_COLS = slice(26, 34), slice(41, 57)


def _scene(surface_depth=None, origin=(0, 0)):
    """The body's region: the forearm and the hand, and a surface below the hand."""
    depth = np.zeros((CAMERA.height, CAMERA.width), dtype=np.float32)
    depth[28:32, 10:40] = HAND_DEPTH_M                   # the forearm, to the wrist
    depth[HAND_ROWS, HAND_COLS] = HAND_DEPTH_M
    if surface_depth is not None:
        depth[34:50, 30:70] = surface_depth             # a lap just below the hand
    region = BodyRegion(Roi(0, 0, CAMERA.height, CAMERA.width), depth > 0, depth, 'test',
                        depth)
    rows, cols = np.mgrid[HAND_ROWS, HAND_COLS]
    rows, cols = rows.ravel() - origin[0], cols.ravel() - origin[1]
    # The segment's crop starts at ``origin``: its centroid is in image coordinates.
    centroid = (float(cols.mean()) + origin[1], float(rows.mean()) + origin[0])
    segment = HandSegment(rows, cols, np.full(rows.size, HAND_DEPTH_M), centroid,
                          np.array([0.0, 0.0, HAND_DEPTH_M]))
    return segment, region


def test_a_free_hand_touches_nothing():
    segment, region = _scene()
    assert contact_share(segment, region, CAMERA, ELBOW, WRIST) == 0.0


def test_a_hand_on_a_surface_at_its_depth_touches_it():
    segment, region = _scene(surface_depth=HAND_DEPTH_M + 0.01)
    share = contact_share(segment, region, CAMERA, ELBOW, WRIST)
    # The lap is below the hand, along one of its long sides; its part within the forearm's
    # radius of the wrist is not counted.
    assert 0.1 < share < 0.4


def test_a_surface_well_behind_the_hand_is_not_contact():
    segment, region = _scene(surface_depth=HAND_DEPTH_M + 0.2)
    assert contact_share(segment, region, CAMERA, ELBOW, WRIST) == 0.0


def test_the_forearm_beside_the_wrist_is_not_contact():
    segment, region = _scene()
    # Without the forearm's exclusion its pixels at the wrist would count.
    far_elbow = np.array([-0.5, 0.3, HAND_DEPTH_M])
    assert contact_share(segment, region, CAMERA, ELBOW, WRIST) == 0.0
    assert contact_share(segment, region, CAMERA, far_elbow, far_elbow + 0.01) > 0.0


def test_the_segment_crop_offset_is_recovered_from_its_centroid():
    shifted, region = _scene(surface_depth=HAND_DEPTH_M, origin=(20, 33))
    unshifted, _ = _scene(surface_depth=HAND_DEPTH_M)
    assert (contact_share(shifted, region, CAMERA, ELBOW, WRIST)
            == contact_share(unshifted, region, CAMERA, ELBOW, WRIST) > 0.0)


def test_an_empty_segment_touches_nothing():
    _, region = _scene(surface_depth=HAND_DEPTH_M)
    empty = HandSegment(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0),
                        (np.nan, np.nan), np.full(3, np.nan))
    assert contact_share(empty, region, CAMERA, ELBOW, WRIST) == 0.0
