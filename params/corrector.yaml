# Parameters of the kinhand_ros corrector node, with their defaults.
# Load: python -m kinhand_ros.node --ros-args --params-file params/corrector.yaml
# Regenerate after a setting changes: python -m kinhand_ros.node_config
corrector:
  ros__parameters:
    # --- correction core (kinhand_ros.core.config.CorrectorConfig) ---
    # Kernel size (pixels, odd) of the depth median filter that smooths the body region. (range [1,
    #   15]; odd)
    median_kernel: 5
    # Without a body index map: half-width of the depth band around the spine joints that is taken
    #   as the body. (range [0.05, 1.5])
    body_band_m: 0.4
    # Levels of the pyramid segmentation into uniform depth blocks. (range [1, 5])
    pyramid_levels: 2
    # Side (pixels) of the depth blocks at full resolution. (range [1, 32])
    block_size_px: 4
    # Bin width of the block-depth histogram H_d. (range [0.002, 0.2])
    histogram_bin_m: 0.02
    # Upper-arm-angle bins of the arm-swing table, per swing direction. (range [8, 720])
    swing_table_bins: 90
    # Entries of the arm-swing table older than this are forgotten. (range [1.0, 3600.0])
    swing_table_max_age_s: 30.0
    # TRACKED frames needed before the forearm length estimate is used. (range [1, 1000])
    forearm_min_samples: 5
    # Hand pixels are kept up to this distance beyond the wrist along the forearm. (range [0.05,
    #   0.5])
    hand_length_m: 0.22
    # Hand pixels are kept within this distance of the forearm axis. (range [0.02, 0.4])
    hand_radius_m: 0.08
    # Fewer segmented hand pixels than this fall back to the kinematic hand. (range [1, 10000])
    min_hand_pixels: 4
    # A corrected joint farther than this from the kinematic prediction is refused. (range [0.05,
    #   2.0])
    max_correction_m: 0.35
    # Margin around every projected joint of the body's region of interest. (range [0.0, 1.0])
    roi_margin_m: 0.12
    # Reach around each elbow kept in the region of interest (forearm plus hand). (range [0.2,
    #   1.5])
    arm_reach_m: 0.6
    # Bodies corrected per frame; further bodies are passed through. (range [1, 6])
    max_bodies: 6
    # A body not seen for this long is forgotten (its swing tables reset). (range [0.1, 600.0])
    body_timeout_s: 2.0
    # Largest depth spread of a uniform block of the pyramid segmentation. (range [0.002, 0.5])
    block_tolerance_m: 0.03
    # Depth removed on each side of the dominant (torso) depth of H_d (eq. 1). (range [0.0, 0.5])
    torso_half_width_m: 0.06
    # Forearm length used until enough TRACKED frames were seen. (range [0.12, 0.45])
    default_forearm_m: 0.26
    # A TRACKED wrist whose distance from the elbow differs from the forearm length by more than
    #   this is replaced by kinematics. (range [0.005, 0.5])
    wrist_tolerance_m: 0.06
    # Two swing-table entries farther apart in alpha than this are not interpolated. (range [1.0,
    #   180.0])
    swing_max_gap_deg: 25.0
    # A lone swing-table entry serves upper-arm angles at most this far from it. (range [0.0,
    #   90.0])
    swing_max_extrapolation_deg: 10.0
    # The hand grown around the mean shift's core keeps pixels at most this far in depth from the
    #   core's median depth (the torso behind it is farther). (range [0.005, 0.5])
    hand_depth_m: 0.03
    # The hand is grown from the mean shift's narrow core to the pixels within this distance of its
    #   line along the forearm (a hand seen flat is wider than the core). (range [0.02, 0.4])
    hand_refine_radius_m: 0.045
    # Wrist to visible hand centre along the forearm, used by the kinematic hand until it is
    #   learned from TRACKED frames. (range [0.0, 0.25])
    hand_offset_m: 0.07
    # A TRACKED hand whose difference from the depth centroid, less its learned steady offset, is
    #   within this on every axis across the forearm (twice this along it) is kept, moved by that
    #   offset. (range [0.0, 0.2])
    agree_tolerance_m: 0.0075
    # Final radius of the hand-shaped mean shift that finds the hand in 3D: hand pixels lie within
    #   it of a line along the forearm through the hand centre. (range [0.005, 0.1])
    hand_kernel_m: 0.02
    # Pixels within this distance of a thigh (hip to knee) are never taken as hand (0 = off).
    #   (range [0.0, 0.2])
    thigh_radius_m: 0.075
    # The arm is cut this far beyond the wrist: the forearm's rounded end, which reaches past the
    #   wrist joint, is not hand. (range [0.0, 0.1])
    wrist_cut_m: 0.01
    # A TRACKED hand farther than this from the depth centroid (after the learned steady offset) is
    #   kept: the depth segment is wrong, not the tracker. (range [0.01, 1.0])
    tracker_trust_m: 0.04
    # A body is worked on every s-th pixel of every s-th row, s the largest integer keeping at
    #   least this many pixels per metre at its spine's depth (0 = always full resolution);
    #   median_kernel, block_size_px and min_hand_pixels count pixels of that grid. (range [0.0,
    #   2000.0])
    pixel_density_px_per_m: 120.0
    # --- node (kinhand_ros.node_config) ---
    # Largest stamp difference paired as one frame; 0 pairs exact stamps only. (range [0.0, 0.05])
    sync_tolerance_s: 0.0
    # A frame that is still incomplete after this wait is released as it is, or dropped when its
    #   depth image never came. (range [0.01, 5.0])
    sync_max_wait_s: 0.2
    # Stamps held per input while waiting for their partners; the oldest is dropped beyond this.
    #   (range [2, 300])
    sync_buffer_frames: 30
    # auto: pair the body index image when its topic has a publisher; off: ignore it. (one of auto,
    #   off)
    body_index_mode: 'auto'
    # Skip a frame whose skeleton and depth frame_ids are both set and differ.
    check_frame_id: true
    # frame_id written on every output; empty keeps the input frame_id.
    output_frame_id: ''
    # Window of the body_id churn check. (range [0.1, 60.0])
    churn_window_s: 2.0
    # More new body ids than this within churn_window_s is reported as body_id_churn. (range [1,
    #   1000])
    churn_max_new_ids: 6
    # Which body the hand_*/wrist_* points follow: closest (smallest spine depth), first (first in
    #   the frame), largest_id, smallest_id, most_tracked. (one of closest, first, largest_id,
    #   smallest_id, most_tracked)
    primary_body: 'closest'
    # Publish hand_left, hand_right, wrist_left and wrist_right for the primary body.
    publish_points: true
    # Publish skeleton_corrected for every body (built only while someone subscribes).
    publish_skeleton: true
    # Publish skeleton_corrected/status (kinhand_msgs/CorrectionStatus) for every body (built only
    #   while someone subscribes).
    publish_status: true
    # Publish the markers MarkerArray (built only while someone subscribes).
    publish_markers: true
    # Publish /diagnostics.
    publish_diagnostics: true
    # Lifetime of every marker; stale markers vanish after it. (range [0.0, 60.0])
    marker_lifetime_s: 0.5
    # Diameter of the joint spheres; the arm segment is a quarter of it. (range [0.005, 0.5])
    marker_scale_m: 0.04
    # Colour of the tracker's raw hand and wrist. (one of red, green, blue, yellow, cyan, magenta,
    #   orange, white, gray)
    marker_raw_colour: 'red'
    # Colour of the corrected hand, wrist and arm segment. (one of red, green, blue, yellow, cyan,
    #   magenta, orange, white, gray)
    marker_corrected_colour: 'green'
    # Opacity of every marker. (range [0.0, 1.0])
    marker_alpha: 0.9
    # Period of /diagnostics. (range [0.1, 60.0]; read-only at runtime)
    diagnostics_period_s: 1.0
    # Window over which input rates and core time percentiles are computed. (range [0.5, 600.0])
    diagnostics_window_s: 5.0
    # The same warning is logged at most once per this period. (range [0.0, 3600.0])
    warn_throttle_s: 5.0
    # Share of skeleton frames without their depth image (over diagnostics_window_s, while the
    #   depth topic has a publisher) that logs how to fix the transport. (range [0.01, 1.0])
    depth_loss_warn_share: 0.1
    # That advice is repeated at most once per this period. (range [1.0, 86400.0])
    depth_loss_repeat_s: 600.0
    # History depth of the sensor-data (best effort) input subscriptions; the skeleton subscription
    #   holds 6 times as many, one message per body. (range [1, 100]; read-only at runtime)
    input_queue_depth: 5
    # History depth of the reliable output publishers. (range [1, 1000]; read-only at runtime)
    output_queue_depth: 10
    # Focal length x (pixels) until a CameraInfo arrives. (range [1.0, 10000.0])
    default_fx: 365.456
    # Focal length y (pixels) until a CameraInfo arrives. (range [1.0, 10000.0])
    default_fy: 365.456
    # Principal point x (pixels) until a CameraInfo arrives. (range [0.0, 10000.0])
    default_cx: 254.878
    # Principal point y (pixels) until a CameraInfo arrives. (range [0.0, 10000.0])
    default_cy: 205.395
    # Depth image width until a CameraInfo arrives. (range [1, 8192])
    default_width: 512
    # Depth image height until a CameraInfo arrives. (range [1, 8192])
    default_height: 424
    # File the swing tables are loaded from at start and saved to at shutdown; empty disables it.
    #   (read-only at runtime)
    state_file: ''
    # --- QoS overrides (rclpy QoSOverridingOptions; read-only, applied at start) ---
    # Every subscription and publisher takes its history, depth and reliability from
    #   qos_overrides.<topic>.<subscription|publisher>.<policy>, where <topic> is the fully
    #   qualified topic: with the node in a namespace /ns, /ns/depth/image_raw; remapped, the new
    #   name. A key naming no topic of the node is reported at start. Uncomment to use:
    # Depth input reliable, where the camera driver publishes reliably (a best-effort publisher
    #   then no longer connects): a fix for depth images lost in transport.
    # qos_overrides./depth/image_raw.subscription.reliability: reliable
    # History depth of the depth input (default: input_queue_depth).
    # qos_overrides./depth/image_raw.subscription.depth: 5
    # History depth of the skeleton input (default: 6 x input_queue_depth).
    # qos_overrides./skeleton.subscription.depth: 30
    # Body index input reliable, like the depth (same driver).
    # qos_overrides./body_index/image_raw.subscription.reliability: reliable
    # Corrected skeletons best effort, for a consumer that prefers the newest over every one.
    # qos_overrides./skeleton_corrected.publisher.reliability: best_effort
    # Keep every hand point until it is sent (keep_all; default keep_last).
    # qos_overrides./hand_left.publisher.history: keep_all
    # History depth of /diagnostics (default: output_queue_depth).
    # qos_overrides./diagnostics.publisher.depth: 10
