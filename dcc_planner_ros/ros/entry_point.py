"""What the ROS entry points (the planner node, the mock robot) do as they end."""

from __future__ import annotations

import rclpy


def shut_down(node, finish) -> None:
    """`finish(node)` (its last words: a log closed, a summary written) if the node was made, the node
    destroyed, and the ROS context shut down unless Ctrl-C already did."""
    if node is not None:
        finish(node)
        node.destroy_node()
    if rclpy.ok():
        rclpy.shutdown()
