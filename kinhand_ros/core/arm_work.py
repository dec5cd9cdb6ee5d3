"""What one arm carries through steps 3 and 4 of ``ArmCorrector``.

``ArmWork`` is one arm after step 3 and its hand search, handed on to the steps that settle the
hand; ``DepthHand`` is the hand found at the end of the arm followed through the depth.
"""

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.arm_following import ArmEnd
from kinhand_ros.core.arm_state import ArmState
from kinhand_ros.core.hand_centroid import HandSegment
from kinhand_ros.core.hand_cut import ArmPoints, HandCut
from kinhand_ros.core.joints import ArmChain
from kinhand_ros.core.types import ArmResult, BodySkeleton, JointEstimate, Method


@dataclass
class ArmWork:
    """One arm after step 3 and its hand search (``result``: settled without a search)."""

    state: ArmState
    chain: ArmChain
    skeleton: BodySkeleton
    usable: np.ndarray
    wrist: Optional[np.ndarray] = None
    wrist_method: Method = Method.FAILED
    wrist_reason: str = ''
    axis: Optional[np.ndarray] = None
    kinematic_hand: Optional[np.ndarray] = None
    hand_tracked: bool = False
    all_tracked: bool = False
    reason: str = ''
    segment: Optional[HandSegment] = None
    result: Optional[ArmResult] = None
    stamp_s: float = 0.0
    depth_hand: Optional['DepthHand'] = None
    beside_end: Optional['DepthHand'] = None
    tracked_cut: Optional[HandCut] = None
    arm_points: Optional[ArmPoints] = None
    upper_frame: Optional[np.ndarray] = None
    contact: Optional[Callable[[], float]] = None
    lost_end: Optional[Callable[[], Optional['DepthHand']]] = None   # _depth_hand anyway
    trackless_end: Optional[Callable[[], Optional['DepthHand']]] = None   # ... without the track
    agreed_hand: Optional[JointEstimate] = None
    view: Optional[tuple] = None       # the region, its intrinsics, the excluded body parts
    chest_front_m: Optional[float] = None    # ``ArmSplit.front_m``


@dataclass(frozen=True)
class DepthHand:
    """The hand cut beyond the followed arm's wrist, and its end; ``hand_usable``: False beside
    the body (its hand used only where the search finds none)."""

    cut: HandCut
    end: ArmEnd
    points: ArmPoints
    hand_usable: bool = True
    wrist_hidden: bool = False      # the tracker's wrist lies behind the body
