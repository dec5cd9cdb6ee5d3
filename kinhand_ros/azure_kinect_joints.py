"""The K4ABT joints and confidence levels, and their mapping onto the Kinect v2 skeleton.

The 32-joint K4ABT order, its confidence levels and the marker colours the Azure Kinect
driver (and its confidence-colouring forks) publishes, and ``JOINT_TABLE``: each Kinect v2
joint as an affine combination of K4ABT joints, with why. ``kinhand_ros.azure_kinect`` applies
them to a frame of markers.
"""

from enum import IntEnum
from typing import Iterable

import numpy as np

from kinhand_ros.core.joints import JOINT_COUNT, Joint, TrackingState


class K4abtJoint(IntEnum):
    """Azure Kinect Body Tracking SDK ``k4abt_joint_id_t`` (32 joints)."""

    PELVIS = 0
    SPINE_NAVEL = 1
    SPINE_CHEST = 2
    NECK = 3
    CLAVICLE_LEFT = 4
    SHOULDER_LEFT = 5
    ELBOW_LEFT = 6
    WRIST_LEFT = 7
    HAND_LEFT = 8
    HANDTIP_LEFT = 9
    THUMB_LEFT = 10
    CLAVICLE_RIGHT = 11
    SHOULDER_RIGHT = 12
    ELBOW_RIGHT = 13
    WRIST_RIGHT = 14
    HAND_RIGHT = 15
    HANDTIP_RIGHT = 16
    THUMB_RIGHT = 17
    HIP_LEFT = 18
    KNEE_LEFT = 19
    ANKLE_LEFT = 20
    FOOT_LEFT = 21
    HIP_RIGHT = 22
    KNEE_RIGHT = 23
    ANKLE_RIGHT = 24
    FOOT_RIGHT = 25
    HEAD = 26
    NOSE = 27
    EYE_LEFT = 28
    EAR_LEFT = 29
    EYE_RIGHT = 30
    EAR_RIGHT = 31


K4ABT_JOINT_COUNT = 32


class Confidence(IntEnum):
    """K4ABT ``k4abt_joint_confidence_level_t``."""

    NONE = 0     # out of range (too far from the depth camera)
    LOW = 1      # predicted: not observed, likely occluded
    MEDIUM = 2   # observed
    HIGH = 3     # placeholder in K4ABT; not produced by current SDKs


CONFIDENCE_STATES = {
    Confidence.NONE: TrackingState.NOT_TRACKED,
    Confidence.LOW: TrackingState.INFERRED,
    Confidence.MEDIUM: TrackingState.TRACKED,
    Confidence.HIGH: TrackingState.TRACKED,
}

# The confidence-colouring forks: (r, g, b) -> confidence. Green stands for MEDIUM or HIGH.
CONFIDENCE_COLOURS = (
    ((1.0, 0.0, 0.0), Confidence.NONE),
    ((0.0, 0.0, 1.0), Confidence.LOW),
    ((0.0, 1.0, 0.0), Confidence.MEDIUM),
)

# The upstream driver's body colours (k4a_ros_types.h), indexed by body_id % 8.
BODY_COLOUR_PALETTE = (
    (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 0.0),
    (1.0, 0.0, 1.0), (0.0, 1.0, 1.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0),
)

K = K4abtJoint

# Kinect v2 joint <- affine combination of K4ABT joints (weights sum to 1). A joint's state
# is the weakest state of its sources; a joint with a missing source is NOT_TRACKED at the
# origin. Every Kinect v2 joint has a sensible source in K4ABT; K4ABT's NOSE, EYE_*, EAR_*
# have no Kinect v2 counterpart and are dropped. The spine proportions quoted are medians
# over the recording in test/data/azure_kinect_body_tracking.
JOINT_TABLE: tuple[tuple[Joint, tuple[tuple[K4abtJoint, float], ...]], ...] = (
    # Direct: both are the pelvis centre, the root of either skeleton.
    (Joint.SPINE_BASE, ((K.PELVIS, 1.0),)),
    # Derived: v2's SpineMid sits about halfway up the spine (base to shoulders); K4ABT's
    # navel is at 38 % of that and its chest at 69 %, so their midpoint (53 %) is closest.
    (Joint.SPINE_MID, ((K.SPINE_NAVEL, 0.5), (K.SPINE_CHEST, 0.5))),
    # Direct: the base of the skull / top of the cervical spine in both.
    (Joint.NECK, ((K.NECK, 1.0),)),
    # Direct: the head centre in both.
    (Joint.HEAD, ((K.HEAD, 1.0),)),
    # Direct: the shoulder, elbow, wrist and palm-centre hand joints exist in both.
    (Joint.SHOULDER_LEFT, ((K.SHOULDER_LEFT, 1.0),)),
    (Joint.ELBOW_LEFT, ((K.ELBOW_LEFT, 1.0),)),
    (Joint.WRIST_LEFT, ((K.WRIST_LEFT, 1.0),)),
    (Joint.HAND_LEFT, ((K.HAND_LEFT, 1.0),)),
    (Joint.SHOULDER_RIGHT, ((K.SHOULDER_RIGHT, 1.0),)),
    (Joint.ELBOW_RIGHT, ((K.ELBOW_RIGHT, 1.0),)),
    (Joint.WRIST_RIGHT, ((K.WRIST_RIGHT, 1.0),)),
    (Joint.HAND_RIGHT, ((K.HAND_RIGHT, 1.0),)),
    # Direct: hips, knees, ankles and feet exist in both.
    (Joint.HIP_LEFT, ((K.HIP_LEFT, 1.0),)),
    (Joint.KNEE_LEFT, ((K.KNEE_LEFT, 1.0),)),
    (Joint.ANKLE_LEFT, ((K.ANKLE_LEFT, 1.0),)),
    (Joint.FOOT_LEFT, ((K.FOOT_LEFT, 1.0),)),
    (Joint.HIP_RIGHT, ((K.HIP_RIGHT, 1.0),)),
    (Joint.KNEE_RIGHT, ((K.KNEE_RIGHT, 1.0),)),
    (Joint.ANKLE_RIGHT, ((K.ANKLE_RIGHT, 1.0),)),
    (Joint.FOOT_RIGHT, ((K.FOOT_RIGHT, 1.0),)),
    # Derived: v2's SpineShoulder is on the spine at the height of the shoulders. K4ABT's
    # clavicles start 3.4 cm below the neck, beside the spine, and the shoulders' midpoint
    # lies about twice that below the neck, so the neck mirrored through the clavicles'
    # midpoint, neck + 2 * (clavicle mid - neck) = clavicle L + clavicle R - neck, lands on
    # the spine at shoulder height without following shoulder shrugs.
    (Joint.SPINE_SHOULDER, ((K.CLAVICLE_LEFT, 1.0), (K.CLAVICLE_RIGHT, 1.0), (K.NECK, -1.0))),
    # Direct: hand tip and thumb exist in both.
    (Joint.HAND_TIP_LEFT, ((K.HANDTIP_LEFT, 1.0),)),
    (Joint.THUMB_LEFT, ((K.THUMB_LEFT, 1.0),)),
    (Joint.HAND_TIP_RIGHT, ((K.HANDTIP_RIGHT, 1.0),)),
    (Joint.THUMB_RIGHT, ((K.THUMB_RIGHT, 1.0),)),
)


def _weight_matrix(table: Iterable[tuple[Joint, tuple[tuple[K4abtJoint, float], ...]]]
                   ) -> np.ndarray:
    """Return the (25, 32) matrix W with Kinect v2 positions = W @ K4ABT positions."""
    weights = np.zeros((JOINT_COUNT, K4ABT_JOINT_COUNT))
    for joint, sources in table:
        for source, weight in sources:
            weights[joint, source] = weight
    return weights


JOINT_WEIGHTS = _weight_matrix(JOINT_TABLE)
JOINT_SOURCES = JOINT_WEIGHTS != 0.0
