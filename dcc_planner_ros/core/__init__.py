"""The planning core: robot model, symbolic model, complementarity, the DCC problem, the planner and its
plan data. It imports no ROS package at all (test_core_without_ros.py)."""
