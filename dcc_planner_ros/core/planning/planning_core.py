"""The receding-horizon loop: one planning cycle from a state, with what to publish when a solve
fails (ROS-free). The node, ``replay``, ``walk``, the demo's node and the planner bench all run it.

The node and ``dcc-planner replay`` call :meth:`PlanningCore.cycle` with the
newest joint and base samples (msg_conversion.state) and the goal; ``walk``
calls :meth:`PlanningCore.advance` with its kinematic robot's planner state.
Either returns the references to publish (a PlanData), the plan they come from,
and what happened. The data flow:

    samples -> chi (planner_state.state_from_estimate, forces carried over from
    the last plan) -> RecedingHorizonPlanner.plan (warm-started, shifted by the
    knots elapsed since the previous cycle) -> plan_output.plan_data

The failure policy, one for every entry point: a failed solve publishes the last
converged plan shifted by the time elapsed (``previous-plan``) while it lasts;
after ``node.max_consecutive_failures`` failures in a row, or with no plan left,
the safe standing reference (``standing``), and the warm start is reset. Nothing
non-finite is ever returned.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from ..problem.ocp import DCCProblem

from ..solvers.solution import Solution

from ..problem.plan import shifted_plan
from .plan_data import BaseSample, JointSample, PlanData
from .plan_output import plan_data, standing_states
from .planner_state import forces_at, state_from_estimate
from .receding_horizon import Goal, PlanCheck, RecedingHorizonPlanner
from ..model.robot_model import RobotModel
from ..settings import Settings


@dataclass
class CycleResult:
    plan: PlanData            # the references to publish
    info: dict                # what happened: mode, status, times, distances, the plan's checks
    X: np.ndarray             # the states and controls the references come from (standing: chi, at rest)
    U: np.ndarray
    solution: Solution        # this cycle's solve, converged or not
    check: PlanCheck          # its checks at every knot (plan_checks.PlanChecker.check)


def check_values(check: PlanCheck) -> dict:
    """A plan's checks as the status and summaries report them."""
    return {"max_complementarity_residual": check.max_complementarity_residual,
            "max_com_consistency_error": check.max_com_consistency_error,
            "max_contact_point_error": check.max_contact_point_error,
            "max_friction_violation": check.max_friction_violation,
            "max_loaded_slip_speed_m_s": check.max_loaded_slip_speed,
            "max_contact_product_N_m": check.max_contact_product,
            "max_loaded_sway_m": check.max_loaded_sway}


class PlanningCore:
    """The receding-horizon planner fed with states; keeps the last plan for forces and failures."""

    def __init__(self, settings: Settings, problem: DCCProblem | None = None, abort: threading.Event | None = None):
        self.settings = settings
        self.problem = problem or DCCProblem(RobotModel(settings.robot), settings)
        self.planner = RecedingHorizonPlanner(self.problem)
        if abort is not None:
            self.planner.solver.abort = abort
        # built before the first goal arrives, not in the first cycles: the Ipopt solver and its compiled
        # NLP, the shipped first plans, and the feasible shift's tail problem (about 100 MB and a second,
        # in the first warm cycle otherwise)
        _ = self.planner.solver.ipopt
        _ = self.planner.library
        self.planner.warm_start.prepare()
        self.last_plan = None           # (X, U, stamp_ns) of the last converged solve
        self.last_cycle_ns = None       # the stamp of the previous cycle's state
        self.failures = 0
        self.frame = settings.node.world_frame

    def memory(self) -> dict:
        """What the next cycle starts from besides its state (RecedingHorizonPlanner.memory, and the
        last plan for a failed cycle to fall back on)."""
        return {"planner": self.planner.memory(), "last_plan": self.last_plan,
                "last_cycle_ns": self.last_cycle_ns, "failures": self.failures}

    def restore(self, memory: dict) -> None:
        """Start the next cycle from a memory()."""
        self.planner.restore(memory["planner"])
        self.last_plan, self.last_cycle_ns, self.failures = (memory["last_plan"], memory["last_cycle_ns"],
                                                             memory["failures"])

    # ------------------------------------------------------------------ state
    def state(self, joints: JointSample, base: BaseSample, stamp_ns: int) -> np.ndarray:
        """chi from the samples; forces from the last plan at this time, or the standing distribution."""
        forces = None
        if self.last_plan is not None:
            X, _, t0 = self.last_plan
            t = (stamp_ns - t0) * 1e-9
            if 0 <= t <= self.problem.N * self.problem.dt:
                forces = forces_at(self.problem, X, t)
        return state_from_estimate(self.problem, base.position, base.quaternion, joints.positions,
                                   base.linear_velocity, base.angular_velocity, joints.velocities, forces,
                                   self.settings.node.contact_height)

    def _knots_since(self, stamp_ns: int | None, now_ns: int) -> int:
        if stamp_ns is None:
            return 0
        return max(0, int(round((now_ns - stamp_ns) * 1e-9 / self.problem.dt)))

    # ------------------------------------------------------------------ one cycle
    def cycle(self, joints: JointSample, base: BaseSample, goal: Goal, stamp_ns: int) -> CycleResult:
        """One cycle from estimated joint and base samples (the node, replay)."""
        return self.advance(self.state(joints, base, stamp_ns), goal, stamp_ns)

    def advance(self, chi: np.ndarray, goal: Goal, stamp_ns: int) -> CycleResult:
        """One cycle from the planner state chi at stamp_ns (walk; cycle after estimating chi)."""
        P = self.problem
        # the warm start shifts by the knots since the previous cycle (the planner counts them up
        # over failed cycles, to the last converged plan)
        shift = self._knots_since(self.last_cycle_ns, stamp_ns)
        self.last_cycle_ns = stamp_ns
        sol = self.planner.plan(chi, goal, shift_knots=shift)
        check = self.planner.check(sol)
        dist, yaw_err = self.planner.goal_errors(chi, goal)
        info = {"state_stamp_ns": int(stamp_ns), "success": sol.success, "status": sol.status,
                "solve_time_s": round(sol.solve_time_s, 4),
                "iterations": sol.iterations, "distance_to_goal_m": round(dist, 4),
                "yaw_error_rad": round(yaw_err, 4), "attempts": ",".join(sol.report.attempts),
                **check_values(check)}
        if sol.success and np.all(np.isfinite(sol.w)):
            self.failures = 0
            self.last_plan = (sol.X, sol.U, stamp_ns)
            info["mode"] = "planning"
            return CycleResult(plan_data(P, sol.X, sol.U, stamp_ns, self.frame), info, sol.X, sol.U, sol, check)
        self.failures += 1
        info["success"] = False
        info["consecutive_failures"] = self.failures
        knots = self._knots_since(self.last_plan[2] if self.last_plan else None, stamp_ns)
        info["knots_since_last_plan"] = knots if self.last_plan is not None else None
        if self.last_plan is not None and self.failures < self.settings.node.max_consecutive_failures \
                and knots < P.N:
            X, U, _ = self.last_plan
            Xs, Us = shifted_plan(X, U, knots)
            info["mode"] = "previous-plan"
            return CycleResult(plan_data(P, Xs, Us, stamp_ns, self.frame), info, Xs, Us, sol, check)
        self.planner.reset()
        self.last_plan = None
        info["mode"] = "standing"
        X, U = standing_states(P, chi)
        return CycleResult(plan_data(P, X, U, stamp_ns, self.frame), info, X, U, sol, check)


def sole_placements(problem: DCCProblem, plan: PlanData) -> dict:
    """'left'/'right' -> (position, rotation, frame name) of the soles at a plan's first knot (wrenches)."""
    rs = problem.robot.settings
    feet = problem.sym.feet(plan.base_positions[0], plan.base_quaternions[0], plan.joint_positions[0])
    return {"left": (np.asarray(feet[0]).ravel(), np.asarray(feet[1]), rs.left_foot_frame),
            "right": (np.asarray(feet[2]).ravel(), np.asarray(feet[3]), rs.right_foot_frame)}
