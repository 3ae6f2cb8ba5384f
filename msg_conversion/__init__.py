"""Pure conversions between planner data and standard ROS 2 messages (no node in here)."""
