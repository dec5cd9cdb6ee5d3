"""A Kinect-like body tracker: what the Kinect v2 SDK would report for each person.

- Every joint carries noise correlated in time (a first-order autoregressive process with
  ``noise_time_constant_s``), growing with distance.
- A TRACKED hand lies near the centre of the hand's visible surface, a little inside.
- When the hand is in front of the body in the image (or hidden), the hand and wrist are
  reported INFERRED and drift toward the body by an amount that builds up over a few
  frames and differs from episode to episode, as in the paper's Table 1.
- Joints off the image or hidden behind another person are INFERRED and noisier.
- During the warm-up every joint is TRACKED (the paper's protocol).

The matrix models (``SceneConfig.tracker_hand_model`` and ``tracker_inferred_model``) move
the hand joint to the palm centre or the knuckles, and make an INFERRED hand and wrist
freeze at their last reported position or stay close to the truth instead of drifting.
"""

from dataclasses import dataclass, field

import numpy as np

from kinhand_ros.core.joints import ARMS, JOINT_COUNT, Joint, Side, TrackingState
from kinhand_ros.sim.config import SceneConfig

# Hysteresis of the hand's INFERRED state, on the share of the hand in front of the body.
ENTER_OVERLAP = 0.3
LEAVE_OVERLAP = 0.15
# Share of the hand's own pixels that must be visible for it to count as seen.
ENTER_HIDDEN = 0.3
LEAVE_HIDDEN = 0.5
# Each INFERRED episode drifts toward the spine: with probability SMALL_PULL_PROB by a few
# millimetres (SMALL_PULL_M), else by a share (LARGE_PULL) of the hand-to-spine distance.
SMALL_PULL_PROB = 0.5
SMALL_PULL_M = (0.0, 0.012)
LARGE_PULL = (0.2, 0.8)
PULL_TIME_CONSTANT_S = 0.25
WRIST_PULL_SHARE = 0.7
SURFACE_INSET_M = 0.006
INFERRED_NOISE_GAIN = 1.2
# Where the palm and knuckle models put the hand joint: this share of the way from the
# wrist to the hand tip, on the hand's axis (mid-thickness, so behind the visible surface).
HAND_AXIS_SHARE = {'palm': 0.3, 'knuckles': 0.62}


@dataclass(frozen=True)
class HandView:
    """How one hand appears in the rendered image.

    Attributes:
        visible_centre: (3,) mean of the visible hand pixels' surface points.
        visible_pixels: pixels where the hand is the nearest surface.
        own_pixels: pixels the hand covers when nothing occludes it.
        front_overlap: share of the hand's own pixels in front of its body's torso or legs.
        in_image: the hand's centre projects inside the image.
    """

    visible_centre: np.ndarray
    visible_pixels: int
    own_pixels: int
    front_overlap: float
    in_image: bool


@dataclass(frozen=True)
class BodyView:
    """What the tracker sees of one body in a frame."""

    joints: np.ndarray
    joint_visible: np.ndarray
    hands: dict[Side, HandView]


@dataclass
class _BodyState:
    noise: np.ndarray
    inferred: dict[Side, bool] = field(default_factory=lambda: {s: False for s in Side})
    # The drift toward the spine (metres) of the current INFERRED episode, and its goal.
    pull_level: dict[Side, float] = field(default_factory=lambda: {s: 0.0 for s in Side})
    pull_target: dict[Side, float] = field(default_factory=lambda: {s: 0.0 for s in Side})
    # The freeze model: the hand chain's last reported positions, and the frozen ones.
    last_chain: dict[Side, np.ndarray] = field(default_factory=dict)
    frozen_chain: dict[Side, np.ndarray] = field(default_factory=dict)


def _distance_gain(depth_m: np.ndarray) -> np.ndarray:
    """Noise gain: 1 at 2 m, 1.5 at 4 m (Kinect hand accuracy falls beyond about 2 m)."""
    return 0.5 + 0.25 * np.clip(depth_m, 0.5, 8.0)


def _closest_on_segment(point: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    axis = end - start
    share = np.clip((point - start) @ axis / max(axis @ axis, 1e-12), 0.0, 1.0)
    return start + share * axis


def _toward(point: np.ndarray, anchor: np.ndarray, length_m: float) -> np.ndarray:
    """Return the step of ``length_m`` from ``point`` toward ``anchor`` (never past it)."""
    offset = anchor - point
    distance = float(np.linalg.norm(offset))
    if distance < 1e-9:
        return np.zeros(3)
    return offset * min(length_m / distance, 1.0)


class KinectTracker:
    """Turns true poses into Kinect-like skeletons; one instance per scene (it has state)."""

    def __init__(self, cfg: SceneConfig, rng: np.random.Generator) -> None:
        self._cfg = cfg
        self._rng = rng
        self._dt = 1.0 / cfg.fps
        self._decay = float(np.exp(-self._dt / cfg.noise_time_constant_s))
        self._pull_rate = 1.0 - float(np.exp(-self._dt / PULL_TIME_CONSTANT_S))
        self._bodies: dict[int, _BodyState] = {}

    def _state(self, body_id: int) -> _BodyState:
        if body_id not in self._bodies:
            self._bodies[body_id] = _BodyState(self._rng.standard_normal((JOINT_COUNT, 3)))
        return self._bodies[body_id]

    def _hand_inferred(self, state: _BodyState, side: Side, hand: HandView) -> bool:
        seen = hand.visible_pixels / max(hand.own_pixels, 1)
        if not hand.in_image or hand.own_pixels == 0:
            return True
        if state.inferred[side]:
            return not (hand.front_overlap < LEAVE_OVERLAP and seen > LEAVE_HIDDEN)
        return hand.front_overlap >= ENTER_OVERLAP or seen < ENTER_HIDDEN

    def observe(self, body_id: int, view: BodyView, warmup: bool) -> tuple[np.ndarray,
                                                                           np.ndarray]:
        """Report one body in one frame.

        Args:
            body_id: the body's id (keeps its noise and INFERRED episodes apart).
            view: the body's true joints and how its hands appear.
            warmup: report every joint TRACKED, without drift.

        Returns:
            (25, 3) positions and (25,) uint8 tracking states.
        """
        cfg = self._cfg
        state = self._state(body_id)
        innovation = self._rng.standard_normal((JOINT_COUNT, 3))
        draws = self._rng.random((len(Side), 2))
        state.noise = (self._decay * state.noise
                       + np.sqrt(1.0 - self._decay ** 2) * innovation)
        positions = view.joints.copy()
        states = np.where(view.joint_visible | warmup, TrackingState.TRACKED,
                          TrackingState.INFERRED).astype(np.uint8)
        sigma = np.full(JOINT_COUNT, cfg.joint_noise_m) * _distance_gain(view.joints[:, 2])
        sigma = np.where(states == TrackingState.INFERRED, sigma * INFERRED_NOISE_GAIN, sigma)
        spine = (view.joints[Joint.SPINE_BASE], view.joints[Joint.SPINE_MID])

        for index, side in enumerate(Side):
            arm = ARMS[side]
            hand = view.hands[side]
            inferred = (not warmup) and self._hand_inferred(state, side, hand)
            level = self._pull(state, side, inferred, draws[index], view.joints[arm.hand], spine)

            self._place_hand(positions, view, side)
            hand_sigma = cfg.hand_noise_m * _distance_gain(np.array(view.joints[arm.hand, 2]))
            sigma[arm.hand] = hand_sigma
            if inferred:
                states[[arm.wrist, arm.hand, arm.hand_tip, arm.thumb]] = TrackingState.INFERRED
            if inferred and cfg.tracker_inferred_model != 'close':
                sigma[[arm.wrist, arm.hand, arm.hand_tip, arm.thumb]] *= INFERRED_NOISE_GAIN
            if inferred and cfg.tracker_inferred_model == 'drift':
                drift = _toward(positions[arm.hand], _closest_on_segment(
                    positions[arm.hand], *spine), level)
                positions[arm.hand] += drift
                positions[arm.hand_tip] += drift
                positions[arm.thumb] += drift
                positions[arm.wrist] += _toward(positions[arm.wrist], _closest_on_segment(
                    positions[arm.wrist], *spine), WRIST_PULL_SHARE * level)
        if cfg.tracker_noise:
            positions = positions + state.noise * sigma[:, None]
        if cfg.tracker_inferred_model == 'freeze':
            self._freeze(state, positions)
        return positions, states

    def _pull(self, state: _BodyState, side: Side, inferred: bool, draws: np.ndarray,
              hand: np.ndarray, spine: tuple[np.ndarray, np.ndarray]) -> float:
        """The INFERRED hand's pull toward the spine this frame (0 while it is TRACKED).

        An INFERRED episode draws its pull's target when it begins (small, or a share of
        the hand's reach to the spine); the pull then rises toward it frame by frame.
        """
        if inferred and not state.inferred[side]:
            if draws[0] < SMALL_PULL_PROB:
                low, high = SMALL_PULL_M
            else:
                anchor = _closest_on_segment(hand, *spine)
                reach = float(np.linalg.norm(anchor - hand))
                low, high = LARGE_PULL[0] * reach, LARGE_PULL[1] * reach
            state.pull_target[side] = low + (high - low) * draws[1]
            state.pull_level[side] = 0.0
        state.inferred[side] = inferred
        if inferred and self._cfg.tracker_pull:
            state.pull_level[side] += self._pull_rate * (
                state.pull_target[side] - state.pull_level[side])
        else:
            state.pull_level[side] = 0.0
        return state.pull_level[side]

    def _place_hand(self, positions: np.ndarray, view: BodyView, side: Side) -> None:
        """Put the hand joint where the tracker's hand model says (before noise)."""
        arm, hand = ARMS[side], view.hands[side]
        model = self._cfg.tracker_hand_model
        if model == 'visible':
            if hand.visible_pixels > 0:
                ray = hand.visible_centre / np.linalg.norm(hand.visible_centre)
                positions[arm.hand] = hand.visible_centre + SURFACE_INSET_M * ray
            return
        wrist, tip = view.joints[arm.wrist], view.joints[arm.hand_tip]
        positions[arm.hand] = wrist + HAND_AXIS_SHARE[model] * (tip - wrist)

    def _freeze(self, state: _BodyState, positions: np.ndarray) -> None:
        """Hold an INFERRED hand chain at its last position reported before the episode."""
        for side in Side:
            arm = ARMS[side]
            chain = [arm.wrist, arm.hand, arm.hand_tip, arm.thumb]
            if state.inferred[side]:
                if side not in state.frozen_chain:
                    state.frozen_chain[side] = state.last_chain.get(
                        side, positions[chain].copy())
                positions[chain] = state.frozen_chain[side]
            else:
                state.frozen_chain.pop(side, None)
            state.last_chain[side] = positions[chain].copy()

    def forget(self, body_id: int) -> None:
        """Drop a body that left the view (a new episode starts if it returns)."""
        self._bodies.pop(body_id, None)
