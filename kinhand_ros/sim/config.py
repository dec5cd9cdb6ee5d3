"""The settings of a synthetic scene, and the named presets.

A scene is one or more people walking toward a Kinect v2 that stands ``camera_height_m``
above the floor, looking level along +Z at a back wall. Every random draw comes from
``seed``, so the same config always renders byte-identical frames.
"""

import dataclasses
from dataclasses import dataclass
from typing import Any

from kinhand_ros.core.types import Intrinsics


TRACKER_HAND_MODELS = ('visible', 'palm', 'knuckles')
TRACKER_INFERRED_MODELS = ('drift', 'freeze', 'close')
FLYING_MODELS = ('classic', 'mixed')
FLYING_SIDES = ('both', 'near', 'far')
POSTURES = ('standing', 'sitting')


@dataclass(frozen=True)
class SceneConfig:
    """Settings of a synthetic Kinect v2 scene (lengths in metres, angles in degrees).

    Attributes:
        seed: seed of every random draw (noise, holes, tracker, extra bodies' heights).
        n_frames: number of depth frames.
        fps: frame rate; the stamps are ``start_stamp_ns + k / fps``.
        camera: the depth camera's size and intrinsics, a key of ``CAMERAS``
            (``kinect_v2``, 512x424, is the default; the others render the same scene at
            another resolution and field of view).
        start_stamp_ns: stamp of the first frame.
        camera_height_m: height of the sensor above the floor (the paper: 0.8 m).
        wall_distance_m: depth of the back wall.
        height_m: height of the first person (1.60-1.95 m).
        start_distance_m: depth of the first person's pelvis at the start (the paper: 4 m).
        min_distance_m: people stop walking (and keep swinging) at this depth.
        walking_speed_mps: speed toward the camera.
        swing_amplitude_deg: peak shoulder flexion of the arm swing.
        swing_period_s: period of one full arm swing (one stride).
        elbow_flex_deg: elbow flexion at the back of the swing.
        elbow_flex_gain_deg: extra elbow flexion at the front of the swing.
        out_of_plane_deg: yaw of the arms' swing plane toward the body's midline
            (0 = the paper's Y-Z plane; larger = the hands swing across the body).
        arm_abduction_deg: how far the hanging arms stand out from the body.
        warmup_s: the first seconds, in which the tracker reports every joint TRACKED.
        lateral_offsets_m: lateral (x) position of each person walking toward the camera;
            the number of entries is the number of such people.
        crossing: add a person who walks across the view, in front of the others.
        crossing_distance_m: depth of the crossing person's path.
        crossing_speed_mps: lateral speed of the crossing person.
        crossing_start_s: when the crossing person is at the left edge of the view.
        depth_noise: add Kinect v2 axial depth noise.
        flying_pixels: add mixed (flying) pixels along depth edges.
        holes: add holes (edges, dark hair, dropouts, grazing floor).
        tracker_noise: add time-correlated noise to the tracker's joints.
        tracker_pull: pull INFERRED hands and wrists toward the body, as the Kinect does.
        hand_noise_m: per-axis sigma of the TRACKED hand joint's noise at 2 m.
        joint_noise_m: per-axis sigma of the other joints' noise at 2 m.
        noise_time_constant_s: time constant of the tracker noise's correlation.
        tracker_hand_model: (this and the fields below are issue 13's matrix models; each
            default reproduces the scenes of before byte for byte) where the tracker puts a
            hand joint: ``visible`` (the centre of the hand's visible surface, a little
            inside), ``palm`` (the palm centre on the hand's axis, behind the visible
            surface) or ``knuckles`` (on the axis, toward the fingers).
        tracker_inferred_model: what an INFERRED hand and wrist do: ``drift`` toward the
            body (``tracker_pull``), ``freeze`` at the last position reported before the
            episode, or stay ``close`` to the truth (TRACKED noise, no drift).
        flying_model: ``classic`` (a share of the 3x3 edge pixels takes a depth anywhere
            between the edge's two sides) or ``mixed`` (each pixel within
            ``flying_width_px`` of an edge, on ``flying_side``, mixes its own depth with
            the other side's at a uniform 0-1 ratio, with probability ``flying_share``).
        flying_side: for ``mixed``: ``near`` (the foreground's rim, e.g. a hand over the
            background, flies back), ``far`` (the background beside a foreground flies
            forward) or ``both``.
        flying_width_px: for ``mixed``: how many pixels from an edge can be mixed.
        flying_share: for ``mixed``: probability that such a pixel is mixed.
        motion: ``walk`` (the swing generator) or a name of ``sim.motion.MOTIONS``
            (keyframed arm poses, torso still).
        posture: for a motion: ``standing`` or ``sitting`` (on a seat, thighs forward).
    """

    seed: int = 0
    n_frames: int = 300
    fps: float = 30.0
    # The depth camera (issue 14: the bench's three depth sizes).
    camera: str = 'kinect_v2'
    start_stamp_ns: int = 1_700_000_000_000_000_000
    camera_height_m: float = 0.8
    wall_distance_m: float = 5.5
    height_m: float = 1.75
    start_distance_m: float = 4.0
    min_distance_m: float = 1.6
    walking_speed_mps: float = 0.2
    swing_amplitude_deg: float = 30.0
    swing_period_s: float = 1.2
    elbow_flex_deg: float = 12.0
    elbow_flex_gain_deg: float = 30.0
    out_of_plane_deg: float = 0.0
    arm_abduction_deg: float = 0.0
    warmup_s: float = 1.5
    lateral_offsets_m: tuple[float, ...] = (0.0,)
    crossing: bool = False
    crossing_distance_m: float = 2.2
    crossing_speed_mps: float = 0.8
    crossing_start_s: float = 2.0
    depth_noise: bool = True
    flying_pixels: bool = True
    holes: bool = True
    tracker_noise: bool = True
    tracker_pull: bool = True
    hand_noise_m: float = 0.0065
    joint_noise_m: float = 0.008
    noise_time_constant_s: float = 0.15
    # --- matrix models (issue 13): defaults reproduce the scenes above ---
    tracker_hand_model: str = 'visible'
    tracker_inferred_model: str = 'drift'
    flying_model: str = 'classic'
    flying_side: str = 'both'
    flying_width_px: int = 1
    flying_share: float = 0.35
    motion: str = 'walk'
    posture: str = 'standing'
    # --- end of the matrix models ---

    @property
    def n_bodies(self) -> int:
        """Return the number of people in the scene."""
        return len(self.lateral_offsets_m) + int(self.crossing)

    @property
    def duration_s(self) -> float:
        """Return the length of the scene in seconds."""
        return self.n_frames / self.fps

    @property
    def intrinsics(self) -> Intrinsics:
        """Return the depth camera's intrinsics (``CAMERAS[camera]``)."""
        return CAMERAS[self.camera]

    def validate(self) -> None:
        """Raise ValueError when a setting is outside its sensible range."""
        checks = [
            (self.n_frames >= 1, 'n_frames must be >= 1'),
            (1.0 <= self.fps <= 120.0, 'fps must be within 1-120'),
            (self.camera in CAMERAS, f'camera must be one of {", ".join(CAMERAS)}'),
            (1.60 <= self.height_m <= 1.95, 'height_m must be within 1.60-1.95'),
            (0.3 <= self.camera_height_m <= 2.0, 'camera_height_m must be within 0.3-2.0'),
            (0.8 <= self.min_distance_m <= self.start_distance_m,
             'min_distance_m must be within 0.8 and start_distance_m'),
            (self.start_distance_m < self.wall_distance_m - 0.5,
             'start_distance_m must be at least 0.5 m in front of the wall'),
            (self.walking_speed_mps >= 0.0, 'walking_speed_mps must be >= 0'),
            (0.0 <= self.swing_amplitude_deg <= 80.0, 'swing_amplitude_deg must be 0-80'),
            (self.swing_period_s > 0.1, 'swing_period_s must be > 0.1'),
            (0.0 <= self.out_of_plane_deg <= 60.0, 'out_of_plane_deg must be 0-60'),
            (1 <= self.n_bodies <= 6, 'a Kinect tracks 1-6 bodies'),
            (self.warmup_s >= 0.0, 'warmup_s must be >= 0'),
        ]
        for ok, reason in checks + self._model_checks():
            if not ok:
                raise ValueError(reason)

    def _model_checks(self) -> list[tuple[bool, str]]:
        """Return the range checks of the matrix models' settings."""
        from kinhand_ros.sim.motion import MOTIONS  # motion imports this module
        return [
            (self.tracker_hand_model in TRACKER_HAND_MODELS,
             f'tracker_hand_model must be one of {", ".join(TRACKER_HAND_MODELS)}'),
            (self.tracker_inferred_model in TRACKER_INFERRED_MODELS,
             f'tracker_inferred_model must be one of {", ".join(TRACKER_INFERRED_MODELS)}'),
            (self.flying_model in FLYING_MODELS,
             f'flying_model must be one of {", ".join(FLYING_MODELS)}'),
            (self.flying_side in FLYING_SIDES,
             f'flying_side must be one of {", ".join(FLYING_SIDES)}'),
            (1 <= self.flying_width_px <= 3, 'flying_width_px must be 1-3'),
            (0.0 <= self.flying_share <= 1.0, 'flying_share must be 0-1'),
            (self.motion == 'walk' or self.motion in MOTIONS,
             f'motion must be walk or one of {", ".join(sorted(MOTIONS))}'),
            (self.posture in POSTURES, f'posture must be one of {", ".join(POSTURES)}'),
        ]

    def replace(self, **changes: Any) -> 'SceneConfig':
        """Return a copy with ``changes`` applied."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Return the settings as JSON-ready values."""
        values = dataclasses.asdict(self)
        values['lateral_offsets_m'] = list(self.lateral_offsets_m)
        return values

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> 'SceneConfig':
        """Build a config from ``to_dict`` output (unknown keys are ignored)."""
        known = {item.name for item in dataclasses.fields(cls)}
        kept = {key: value for key, value in values.items() if key in known}
        if 'lateral_offsets_m' in kept:
            kept['lateral_offsets_m'] = tuple(float(x) for x in kept['lateral_offsets_m'])
        return cls(**kept)


# The depth cameras a scene can be seen by (issue 14). Kinect v1 at 320x240 as its SDK
# projects (the UTD-MHAD recordings; cx 159 once the image is un-mirrored); the Azure
# Kinect's narrow field of view, unbinned, with one real device's calibration (its
# principal point sits off the image centre, as on every unit).
CAMERAS: dict[str, Intrinsics] = {
    'kinect_v1': Intrinsics(285.63, 285.63, 159.0, 120.0, 320, 240),
    'kinect_v2': Intrinsics.kinect_v2(),
    'azure_kinect_nfov': Intrinsics(503.93, 503.98, 332.06, 325.88, 640, 576),
}

SCENES: dict[str, SceneConfig] = {
    # The paper's protocol: one person, 4 m away, walking toward a camera 0.8 m high,
    # arms swinging in the Y-Z plane.
    'paper': SceneConfig(seed=1),
    # The paper's open problem: the hands swing across the body (elbow and wrist X differ).
    'out_of_plane': SceneConfig(seed=2, height_m=1.68, out_of_plane_deg=30.0,
                                swing_amplitude_deg=35.0, elbow_flex_gain_deg=40.0),
    # Two people side by side.
    'two_bodies': SceneConfig(seed=3, lateral_offsets_m=(-0.55, 0.6), start_distance_m=4.2,
                              min_distance_m=2.0, height_m=1.85),
    # One person walks toward the camera while another crosses in front of them.
    'crossing': SceneConfig(seed=4, crossing=True, height_m=1.80, crossing_start_s=3.0),
}
