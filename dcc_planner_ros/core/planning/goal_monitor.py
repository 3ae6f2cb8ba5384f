"""When a walk has reached its goal (ROS-free): one rule for ``walk`` and the demo."""

from __future__ import annotations

from ..settings import WalkSettings


def within_tolerance(walk: WalkSettings, distance: float, yaw_error: float) -> bool:
    """Whether the feet's centroid is within ``walk.goal_tolerance`` of the goal and their heading
    within ``walk.yaw_tolerance`` of its yaw."""
    return distance <= walk.goal_tolerance and yaw_error <= walk.yaw_tolerance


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
        if within_tolerance(self.walk, distance, yaw_error) and both_feet_down:
            self.settled += 1
            self.reached = self.reached or self.settled >= self.walk.settle_cycles
        else:
            self.settled = 0
        return self.reached
