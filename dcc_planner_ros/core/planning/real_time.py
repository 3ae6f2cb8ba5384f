"""A robot that does not wait for its planner: the timing of a walk in wall-clock time (ROS-free).

A robot beside a planner goes on moving while the next plan is computed. So ``walk --real-time``
and ``sim --real-time`` run the loop as the node runs beside a robot: each cycle plans from the
robot's state at its start; for the wall time the solve takes, the robot follows the plan it
has; the new plan is taken up at its knot that corresponds to then, the first knot at or after
the solve's end, and never before ``walk.advance_knots`` knots (the planning period, at which a
planner faster than real time is the lockstep walk). A robot whose plan is used up before the next
arrives holds the last knot, at rest, and that time is reported (``time_without_plan_s``). A robot
that held still with no plan (before the first, or on the standing reference) is still in the
state the next plan was planned from, and takes it up from its first knot.

The figures (``RealTimeRecord.summary``, the names of the interfaces): how old each plan was when
taken up (``plan_age_s``: from the state it was planned from to its take-up), the interval between
plans (``publish_interval_s``), the time spent without plan, and the wall time to the goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.kinematic_robot import KinematicRobot
from .plan_data import BaseSample, JointSample, PlanData


def knots_spanned(wall_s: float, dt: float, min_knots: int) -> int:
    """The knots a solve of `wall_s` seconds spans: its plan is taken up at the first knot at or
    after the solve's end, and not before `min_knots` (the planning period)."""
    return max(int(min_knots), int(math.ceil(wall_s / dt - 1e-9)))


@dataclass
class RealTimeRecord:
    """Each plan's take-up: the cycle's wall time, the plan's age, the robot's time then."""

    solve_wall_s: list = field(default_factory=list)     # from the state's time to the plan, per cycle
    plan_age_s: list = field(default_factory=list)       # the plan's age when taken up
    taken_up_at_s: list = field(default_factory=list)    # the robot's time at each take-up
    without_plan_s: float = 0.0      # time holding a used-up plan's last knot, after the first plan
    wall_time_to_goal_s: float | None = None

    def add(self, wall_s: float, age_s: float, t_s: float) -> None:
        self.solve_wall_s.append(float(wall_s))
        self.plan_age_s.append(float(age_s))
        self.taken_up_at_s.append(float(t_s))

    def summary(self) -> dict:
        """The summary.json fields of a walk in wall-clock time (interfaces.md)."""
        ages, gaps = np.array(self.plan_age_s), np.diff(self.taken_up_at_s)

        def stats(a, keys=("median", "p95", "max")):
            if not len(a):
                return {k: None for k in keys}
            values = {"median": np.median(a), "p95": np.percentile(a, 95), "max": np.max(a)}
            return {k: float(values[k]) for k in keys}
        return {"real_time": True,
                "plan_age_s": stats(ages),
                "time_without_plan_s": float(self.without_plan_s),
                "publish_interval_s": stats(gaps, ("median", "p95")),
                "wall_time_to_goal_s": self.wall_time_to_goal_s,
                "cycle_wall_time_s": stats(np.array(self.solve_wall_s))}


class PlanFollower:
    """The kinematic robot (core.kinematic_robot) following a plan's references (a PlanData) in the
    plan's own time, as the mock robot does: each interval's base twist and joint velocities,
    piecewise constant (41)-(43). Past the plan's horizon, or with no plan, it holds still.

    `state_at` gives the planner state of the robot's own configuration, its velocities and the
    forces the plan commands now: what a robot executes, whose checks say whether the plans it
    followed, taken up late, still were physics."""

    def __init__(self, p_B, rho, s, dt: float):
        self.kinematic = KinematicRobot(p_B, rho, s)
        self.dt = dt
        self.plan: PlanData | None = None
        self.plan_t0 = 0.0          # the robot's time of the plan's first knot [s]
        self.knots = 0              # the intervals the robot has moved (its time, counted without round-off)
        self.velocities = (np.zeros(3), np.zeros(3), np.zeros(len(self.kinematic.s)))   # v_B, omega_B, s'

    @property
    def t(self) -> float:
        """The robot's time [s]."""
        return self.knots * self.dt

    def take_up(self, plan: PlanData | None, t0: float) -> None:
        """Follow `plan` from now on, its first knot at the robot's time `t0`; None: hold still."""
        self.plan, self.plan_t0 = plan, t0

    def knot(self) -> int | None:
        """The followed plan's interval that the robot is in now, or None: no plan, or used up."""
        if self.plan is None:
            return None
        k = int(math.floor((self.t - self.plan_t0) / self.dt + 1e-9))
        return k if 0 <= k < len(self.plan.t) - 1 else None

    def _apply(self) -> bool:
        """The velocities of the interval the robot is in; False if it holds still."""
        k = self.knot()
        if k is None:
            self.velocities = (np.zeros(3), np.zeros(3), np.zeros(len(self.kinematic.s)))
            return False
        p = self.plan
        self.velocities = (p.base_linear_velocities[k], p.base_angular_velocities[k], p.joint_velocities[k])
        return True

    def advance(self, knots: int) -> int:
        """`knots` intervals of the followed plan from now; the number of them spent holding still."""
        held = 0
        for _ in range(knots):
            if not self._apply():
                held += 1
            v_B, omega, s_dot = self.velocities
            self.kinematic.step_twist(self.dt, v_B, omega, s_dot)
            self.knots += 1
        self._apply()
        return held

    def forces(self) -> np.ndarray:
        """(3, n_c) the followed plan's forces now, on its line between knots; its last knot's once
        used up; the last plan's, held, with none."""
        p = self.plan
        if p is None:
            return None
        s = np.clip((self.t - self.plan_t0) / self.dt, 0.0, len(p.t) - 1)
        k = min(int(s), len(p.t) - 2)
        a = s - k
        return ((1 - a) * p.contact_forces[k] + a * p.contact_forces[k + 1]).T

    def samples(self, stamp_ns: int, world_frame: str = "world",
                base_frame: str = "base") -> tuple[JointSample, BaseSample]:
        """The robot's joints and base now, as its estimator would publish them."""
        self._apply()
        r = self.kinematic
        v_B, omega, s_dot = self.velocities
        return (JointSample(r.s.copy(), np.array(s_dot, float), stamp_ns),
                BaseSample(r.p_B.copy(), r.rho.copy(), np.array(v_B, float), np.array(omega, float),
                           world_frame, base_frame, stamp_ns))
