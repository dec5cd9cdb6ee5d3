"""The pure correction core: numpy and OpenCV only, never rclpy or ROS messages.

One module per step of Guo et al. (2020), "Position inferring of hand joints based on
Kinect": ``body_region`` (step 1), ``arm_segmentation`` (step 2), ``kinematics`` and
``swing_table`` (step 3), ``hand_centroid`` (step 4), and ``corrector``, which runs a
frame through them and keeps the per-body state.
"""
