"""When a walk has reached its goal (ROS-free): one rule for ``walk`` and the demo."""

from __future__ import annotations

from .settings import WalkSettings


class GoalMonitor:
    """Reached: the feet's centroid within ``walk.goal_tolerance`` of the goal and their heading within
    ``walk.yaw_tolerance``, both feet down (contact_state.foot_down), for ``walk.settle_cycles``
    cycles in a row (measured: without the feet, a demo counted as reached in mid-swing)."""

    def __init__(self, walk: WalkSettings):
        self.walk = walk
        self.settled = 0
        self.reached = False

    def update(self, distance: float, yaw_error: float, both_feet_down: bool) -> bool:
        """One cycle's distances and feet; whether the goal is reached now."""
        w = self.walk
        if distance <= w.goal_tolerance and yaw_error <= w.yaw_tolerance and both_feet_down:
            self.settled += 1
            self.reached = self.reached or self.settled >= w.settle_cycles
        else:
            self.settled = 0
        return self.reached
