"""Tests of ``kinhand_ros.conversions``, one module per module of the package."""
