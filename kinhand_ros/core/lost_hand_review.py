"""The last say over an arm's hand: the steps that may take its result over, in order.

Once step 4 has settled one arm (the paper's search, the followed arm's end, or a fallback), each
of these steps looks at the result and either keeps it or replaces the hand (rarely the wrist)
with what it has better evidence for. Most act only on a hand the tracker lost. The order
matters: a later step sees what the earlier ones made.

1. ``hand_at_wrist``: a lost hand beside a TRACKED or trusted wrist is cut there.
2. ``hand_toward_camera``: such a hand at a TRACKED wrist, bent toward the camera, cut so.
3. ``end_over_search_behind``: the followed arm's end over a search hand behind the arm (a
   wrist taken back for the searched hand is the tracker's again: ``pull_unshown``).
4. ``guess_over_arm_end``: the tracker's guess the depth bears out over an arm's end on a thigh.
5. ``guess_over_misplaced_search``: the tracker's guess over a misplaced search.
6. ``end_on_track``: the hand's track over a search hand inside a thigh or a shank.
7. ``hand_at_bend``: a lost hand cut along the arm's carried bend.
8. ``hand_beyond_search_wrist``: a search hand on the wrist cut again beyond it.
9. ``hand_slid_past``: a search hand slid past the hand, onto the body, cut at the wrist.
10. ``hanging_hand_at_bend``: a lost hand hanging beside the thigh cut along its carried bend.
11. ``end_over_frozen_guess``: a frozen guess's hand replaced by the arm's end reaching forward.
12. ``raised_end``: a hand left below a frozen guess replaced by the arm's end raised to the elbow.
13. ``hand_along_pulled_guess``: a lost hand beside an unpulled wrist cut along the guess.
14. ``within_reach``: a lost hand put back within the arm's reach of its TRACKED elbow.
15. ``hand_ahead_of_elbow``: such a hand put back at the wrist, found ahead of the elbow.
"""

from typing import Callable, Optional

import numpy as np

from kinhand_ros.core.arm_reach import within_reach
from kinhand_ros.core.arm_state import norm
from kinhand_ros.core.arm_work import ArmWork
from kinhand_ros.core.frozen_guess_end import end_over_frozen_guess
from kinhand_ros.core.guess_over_arm_end import guess_over_arm_end
from kinhand_ros.core.hand_ahead_of_elbow import hand_ahead_of_elbow
from kinhand_ros.core.hand_bend import hand_at_bend
from kinhand_ros.core.hand_cut import HandCut
from kinhand_ros.core.hand_toward_camera import hand_toward_camera
from kinhand_ros.core.inferred_hand import hand_at_wrist
from kinhand_ros.core.misplaced_search import end_over_search_behind, guess_over_misplaced_search
from kinhand_ros.core.near_wrist_search import hand_beyond_search_wrist
from kinhand_ros.core.pulled_hand_direction import hand_along_pulled_guess
from kinhand_ros.core.pulled_wrist import pull_unshown
from kinhand_ros.core.raised_hand_end import raised_end
from kinhand_ros.core.slid_search import hand_slid_past, hanging_hand_at_bend
from kinhand_ros.core.thigh_search import end_on_track, shank_capsules
from kinhand_ros.core.types import ArmResult

CutAlong = Callable[[np.ndarray, Optional[np.ndarray]], Optional[HandCut]]


def review_lost_hand(result: ArmResult, work: ArmWork, cut_along: CutAlong,
                     guess_wrist_fits: Callable[[], bool], reach_m: float,
                     predicted: Optional[np.ndarray]) -> ArmResult:
    """``result`` after each step of the module's list has had its say.

    Args:
        result: the arm's result from step 4, its wrist already final.
        work: the arm as step 3 and the hand search left it (``work.view``: the body region,
            its intrinsics and the excluded body parts).
        cut_along: the paper's hand cut beyond a wrist along a direction (None: the forearm).
        guess_wrist_fits: whether the tracker's own wrist lies on the arm.
        reach_m: the arm's reach from the elbow (the forearm and the hand's length).
        predicted: the hand's track prediction, taken before the track saw this frame.

    Returns:
        The arm's result, its hand replaced where a step had better evidence.
    """
    region, intrinsics, exclude = work.view
    skeleton, chain, usable = work.skeleton, work.chain, work.usable
    steady = work.state.guess_pair.observe(skeleton, chain, usable, work.stamp_s)
    result = hand_at_wrist(skeleton, usable, chain, work.wrist, result, cut_along, steady)
    result = hand_toward_camera(result, skeleton, chain, cut_along)
    searched = result
    result = end_over_search_behind(result, skeleton, chain, work.lost_end, work.chest_front_m,
                                    predicted)
    if result is not searched:     # a wrist taken back for the searched hand may not be
        result = pull_unshown(result, skeleton, chain, guess_wrist_fits)
    result = guess_over_arm_end(result, skeleton, chain, usable, region, intrinsics,
                                guess_wrist_fits, exclude)
    result = guess_over_misplaced_search(result, work.wrist, skeleton, chain, usable, region,
                                         intrinsics, guess_wrist_fits)
    result = end_on_track(result, work.hand_tracked, work.state.track, work.stamp_s, exclude,
                          lambda: shank_capsules(skeleton.positions, usable))
    result = hand_at_bend(work.state.track, skeleton, usable, chain, result, work.stamp_s,
                          cut_along, intrinsics)
    result = hand_beyond_search_wrist(result, skeleton, chain, work.wrist, cut_along)
    result = hand_slid_past(result, skeleton, usable, chain, cut_along)
    result = hanging_hand_at_bend(result, skeleton, usable, chain, work.state.track.bend,
                                  work.stamp_s, cut_along)
    result = end_over_frozen_guess(result, skeleton, chain, work.trackless_end)
    result = raised_end(result, skeleton, chain, work.trackless_end)
    result = hand_along_pulled_guess(result, skeleton, usable, chain, cut_along, steady)
    result = within_reach(result, skeleton, chain, usable, reach_m,
                          norm(work.kinematic_hand - work.wrist), predicted)
    return hand_ahead_of_elbow(result, skeleton, chain, cut_along)
