"""The ROS 2 adapters: the planner node, its topics, the mock robot, and the rosbag2 MCAP log. They
convert between messages and the core's data with msg_conversion/."""
