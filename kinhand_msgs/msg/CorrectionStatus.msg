# How each joint of one corrected skeleton was obtained. Published by the corrector on
# `skeleton_corrected/status`, one message per `skeleton_corrected` message, with the same
# header and body_id, so a downstream node can pair the two exactly.
# The method codes equal kinhand_ros.core.types.Method.
uint8 PASSED_THROUGH=0     # the tracker's value, unchanged
uint8 DEPTH_CENTROID=1     # hand: centroid of the segmented hand pixels
uint8 KINEMATICS=2         # wrist (or hand fallback): forward kinematics with the swing table
uint8 DEPTH_REFINED=3      # wrist: kinematic estimate snapped onto the arm's depth evidence
uint8 TRACKER_FALLBACK=4   # nothing better was possible; the tracker's value is passed on
uint8 FAILED=5             # no sensible output; the tracker's value is passed on unchanged

std_msgs/Header header          # stamp and frame_id of the input frame (as skeleton_corrected)
uint64 body_id                  # the tracker's id for this body
uint8[25] methods               # per joint, Kinect v2 JointType order (see Skeleton.msg)
string[25] reasons              # per joint, a short machine-readable note; '' when none
uint32 swing_table_size_left    # entries in this body's left arm-swing table
uint32 swing_table_size_right   # entries in this body's right arm-swing table
uint32 hand_pixels_left         # segmented hand pixels of the left hand (0 when none)
uint32 hand_pixels_right        # segmented hand pixels of the right hand (0 when none)
