"""The pure correction core: numpy, OpenCV and numba only, never rclpy or ROS messages.

One module per step of Guo et al. (2020), "Position inferring of hand joints based on
Kinect": ``body_region`` (step 1), ``arm_segmentation`` (step 2), ``kinematics`` and
``swing_table`` (step 3), ``hand_centroid`` (step 4), and ``corrector``, which runs a
frame through them and keeps the per-body state.

The loops over a body's or a hand's pixels are compiled with numba (``cache=True``: compiled
once after installing, then loaded from the on-disk cache); the rest is numpy.
"""
