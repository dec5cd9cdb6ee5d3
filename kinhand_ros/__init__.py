"""kinhand_ros: corrects the hand and wrist joints of Kinect-style body trackers."""

__version__ = '0.1.0'
