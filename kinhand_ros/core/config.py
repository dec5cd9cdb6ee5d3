"""The core's settings, in one frozen dataclass.

Every field carries its own description and range in ``dataclasses.field`` metadata, so
the node declares each ROS parameter (with a ``ParameterDescriptor``) from this single
source, and ``params/corrector.yaml`` documents the same keys.
"""

import dataclasses
from dataclasses import dataclass
from typing import Any, Optional


def setting(default: Any, description: str, low: Optional[float] = None,
            high: Optional[float] = None, odd: bool = False,
            choices: Optional[tuple[str, ...]] = None) -> Any:
    """Declare a config field with its description and inclusive range.

    Args:
        default: the default value; its type is the parameter's type.
        description: one sentence for ``ros2 param describe``.
        low: inclusive lower bound, or None.
        high: inclusive upper bound, or None.
        odd: for integers that must be odd (median kernel sizes).
        choices: for strings, the allowed values.

    Returns:
        A dataclass field.
    """
    return dataclasses.field(default=default, metadata={
        'description': description, 'low': low, 'high': high, 'odd': odd,
        'choices': choices})


class Settings:
    """What every frozen settings dataclass declared with ``setting()`` can do."""

    def validate(self) -> Optional[str]:
        """Check every field against its declared range.

        Returns:
            None when valid, else a reason naming the first offending field.
        """
        for item in dataclasses.fields(self):
            reason = validate_value(item.name, getattr(self, item.name), type(self))
            if reason:
                return reason
        return None

    def replace(self, **changes: Any) -> Any:
        """Return a copy with ``changes`` applied (not validated)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class CorrectorConfig(Settings):
    """Settings of the correction core (all lengths in metres, angles in degrees)."""

    # Step 1: body region.
    median_kernel: int = setting(
        5, 'Kernel size (pixels, odd) of the depth median filter that smooths the body region.',
        1, 15, odd=True)
    body_band_m: float = setting(
        0.4, 'Without a body index map: half-width of the depth band around the spine joints '
        'that is taken as the body.', 0.05, 1.5)

    # Step 2: arm segmentation.
    pyramid_levels: int = setting(
        2, 'Levels of the pyramid segmentation into uniform depth blocks.', 1, 5)
    block_size_px: int = setting(
        4, 'Side (pixels) of the depth blocks at full resolution.', 1, 32)
    histogram_bin_m: float = setting(
        0.02, 'Bin width of the block-depth histogram H_d.', 0.002, 0.2)

    # Step 3: kinematics and the arm-swing table.
    swing_table_bins: int = setting(
        90, 'Upper-arm-angle bins of the arm-swing table, per swing direction.', 8, 720)
    swing_table_max_age_s: float = setting(
        30.0, 'Entries of the arm-swing table older than this are forgotten.', 1.0, 3600.0)
    forearm_min_samples: int = setting(
        5, 'TRACKED frames needed before the forearm length estimate is used.', 1, 1000)

    # Step 4: hand.
    hand_length_m: float = setting(
        0.22, 'Hand pixels are kept up to this distance beyond the wrist along the forearm.',
        0.05, 0.5)
    hand_radius_m: float = setting(
        0.08, 'Hand pixels are kept within this distance of the forearm axis.', 0.02, 0.4)
    min_hand_pixels: int = setting(
        4, 'Fewer segmented hand pixels than this fall back to the kinematic hand.', 1, 10000)
    max_correction_m: float = setting(
        0.35, 'A corrected joint farther than this from the kinematic prediction is refused.',
        0.05, 2.0)

    # Added by the core (issue 3). Regions of interest.
    roi_margin_m: float = setting(
        0.12, 'Margin around every projected joint of the body\'s region of interest.',
        0.0, 1.0)
    arm_reach_m: float = setting(
        0.6, 'Reach around each elbow kept in the region of interest (forearm plus hand).',
        0.2, 1.5)
    max_bodies: int = setting(
        6, 'Bodies corrected per frame; further bodies are passed through.', 1, 6)
    body_timeout_s: float = setting(
        2.0, 'A body not seen for this long is forgotten (its swing tables reset).', 0.1, 600.0)

    # Step 2, continued.
    block_tolerance_m: float = setting(
        0.03, 'Largest depth spread of a uniform block of the pyramid segmentation.',
        0.002, 0.5)
    torso_half_width_m: float = setting(
        0.06, 'Depth removed on each side of the dominant (torso) depth of H_d (eq. 1).',
        0.0, 0.5)

    # Step 3, continued.
    default_forearm_m: float = setting(
        0.26, 'Forearm length used until enough TRACKED frames were seen.', 0.12, 0.45)
    wrist_tolerance_m: float = setting(
        0.06, 'A TRACKED wrist whose distance from the elbow differs from the forearm length '
        'by more than this is replaced by kinematics.', 0.005, 0.5)
    swing_max_gap_deg: float = setting(
        25.0, 'Two swing-table entries farther apart in alpha than this are not interpolated.',
        1.0, 180.0)
    swing_max_extrapolation_deg: float = setting(
        10.0, 'A lone swing-table entry serves upper-arm angles at most this far from it.',
        0.0, 90.0)

    # Step 4, continued.
    hand_depth_m: float = setting(
        0.03, 'The hand grown around the mean shift\'s core keeps pixels at most this far in '
        'depth from the core\'s median depth (the torso behind it is farther).', 0.005, 0.5)
    hand_refine_radius_m: float = setting(
        0.045, 'The hand is grown from the mean shift\'s narrow core to the pixels within this '
        'distance of its line along the forearm (a hand seen flat is wider than the core).',
        0.02, 0.4)
    hand_offset_m: float = setting(
        0.07, 'Wrist to visible hand centre along the forearm, used by the kinematic hand '
        'until it is learned from TRACKED frames.', 0.0, 0.25)
    agree_tolerance_m: float = setting(
        0.0075, 'A TRACKED hand whose difference from the depth centroid, less its learned '
        'steady offset, is within this on every axis across the forearm (twice this along '
        'it) is kept, moved by that offset.', 0.0, 0.2)

    # Added by the core (issue 3, second round). Step 4 in 3D.
    hand_kernel_m: float = setting(
        0.02, 'Final radius of the hand-shaped mean shift that finds the hand in 3D: hand '
        'pixels lie within it of a line along the forearm through the hand centre.',
        0.005, 0.1)

    # Added by the core (issue 3, third round). Other body parts the hand is not.
    thigh_radius_m: float = setting(
        0.075, 'Pixels within this distance of a thigh (hip to knee) are never taken as hand '
        '(0 = off).', 0.0, 0.2)

    wrist_cut_m: float = setting(
        0.01, 'The arm is cut this far beyond the wrist: the forearm\'s rounded end, which '
        'reaches past the wrist joint, is not hand.', 0.0, 0.1)

    tracker_trust_m: float = setting(
        0.04, 'A TRACKED hand farther than this from the depth centroid (after the learned '
        'steady offset) is kept: the depth segment is wrong, not the tracker.', 0.01, 1.0)

    # Added by the core (issue 14). A cost per body that does not grow as the body nears.
    # 120 px/m: a Kinect v2 body is decimated nearer than 1.52 m only, so the paper's scenes
    # (2-4 m) are unchanged; 75 px/m (decimated from 2.44 m) met 3.5 medianBlurs everywhere
    # but lost a third of the INFERRED hands at 2-2.4 m (tools/density_timing.py).
    pixel_density_px_per_m: float = setting(
        120.0, 'A body is worked on every s-th pixel of every s-th row, s the largest integer '
        'keeping at least this many pixels per metre at its spine\'s depth (0 = always full '
        'resolution); median_kernel, block_size_px and min_hand_pixels count pixels of that '
        'grid.', 0.0, 2000.0)


def validate_value(name: str, value: Any, config_type: type = CorrectorConfig) -> Optional[str]:
    """Check one value against the range declared for field ``name``.

    Args:
        name: the field name.
        value: the candidate value.
        config_type: the dataclass that declares the field.

    Returns:
        None when valid, else the reason it is not.
    """
    fields = {item.name: item for item in dataclasses.fields(config_type)}
    if name not in fields:
        return f'unknown setting {name!r}'
    item = fields[name]
    default = item.default
    meta = item.metadata
    if isinstance(default, bool):
        if not isinstance(value, bool):
            return f'{name} must be a bool, got {value!r}'
        return None
    if isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f'{name} must be a number, got {value!r}'
        if isinstance(default, int) and not isinstance(value, int):
            return f'{name} must be an integer, got {value!r}'
        if value != value or value in (float('inf'), float('-inf')):
            return f'{name} must be finite, got {value!r}'
        low, high = meta.get('low'), meta.get('high')
        if low is not None and value < low:
            return f'{name} must be >= {low}, got {value}'
        if high is not None and value > high:
            return f'{name} must be <= {high}, got {value}'
        if meta.get('odd') and int(value) % 2 == 0:
            return f'{name} must be odd, got {value}'
        return None
    if isinstance(default, str) and not isinstance(value, str):
        return f'{name} must be a string, got {value!r}'
    choices = meta.get('choices')
    if choices and value not in choices:
        return f'{name} must be one of {", ".join(choices)}, got {value!r}'
    return None
