"""Planner, whole-body QP and MuJoCo in one loop, without ROS (``dcc-planner sim``).

Each planning cycle plans from the simulated state (the planner's state chi from the simulated
base, joints and their velocities, the forces carried over from the previous plan, as the node
does from an estimate), then the controller tracks the plan's first ``walk.advance_knots``
intervals at the simulation's rate. The simulation waits for each plan: simulated time does not
pass while the planner solves, so a planner slower than real time is not a fall, and the loop
reports how much slower it was.

Between two knots the references are the plan's forward-Euler line (37) of every state: joints,
base, CoM, forces and contact points linear (as the plan check reads them), joint velocities the
interval's controls. A foot is in stance while the plan's foot is on the ground (all its points
within ``STANCE_HEIGHT``), else it swings,
tracked to the plan's sole placement, and carries no force.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from ..core.contact_state import feet_down, load_threshold
from ..core.goal_monitor import GoalMonitor
from ..core.planner_state import forces_at, state_from_estimate
from ..core.planning_core import PlanningCore
from ..core.receding_horizon import Goal
from ..core.settings import Settings
from .physics_model import PhysicsModel
from .whole_body_qp import WholeBodyQP, WholeBodyReference

STANCE_HEIGHT = 1e-3
"""A planned foot whose points are all this close to the ground is in stance [m]."""
ARMATURE = 0.01
"""The joints' rotor inertia [kg m^2], in the simulation and in the controller's model alike."""
FALLEN = 0.8
"""A base lower than this fraction of its standing height has fallen."""


@dataclass
class SimRecord:
    """One control step's planned and simulated values."""

    t: float
    base: np.ndarray
    com: np.ndarray
    com_ref: np.ndarray
    joints_error: float
    normal_planned: dict
    normal_simulated: dict
    stance: dict
    corners: dict        # each sole box's bottom corners (4, 3), world


@dataclass
class SimResult:
    records: list = field(default_factory=list)
    cycles: list = field(default_factory=list)        # one dict per planning cycle
    fell_at: float | None = None
    reached: bool = False
    standing_height: float = 1.0     # the base's height standing [m]
    steps_per_knot: int = 1          # control steps in one of the plan's intervals


def reference_at(problem, robot, model, data, foot_frame_ids, X, U, points, k: int,
                 sigma: float) -> WholeBodyReference:
    """The controller's reference at time sigma (0-1) through interval k of a plan (X, U), whose
    contact points at the knots are `points` (N+1, 3, n_c)."""
    P = problem
    x = X[k] + sigma * (X[k + 1] - X[k])
    rho = P.X.get_np(x, "rho")
    rho = rho / np.linalg.norm(rho)
    s = P.X.get_np(x, "s")
    joints, velocities = np.zeros(robot.n_joints), np.zeros(robot.n_joints)
    joints[robot.joint_index], velocities[robot.joint_index] = s, P.U.get_np(U[k], "u_s")
    q_ref = robot.pin_configuration(P.X.get_np(x, "p_B"), rho, s)
    pin.framesForwardKinematics(model, data, q_ref)
    forces = P.X.get_np(x, "f").copy()
    points = points[k] + sigma * (points[k + 1] - points[k])      # on their line, (38)
    stance, placement = {}, {}
    for foot, idx in P.feet_index.items():
        stance[foot] = bool(points[2, idx].max() < STANCE_HEIGHT)
        if not stance[foot]:
            forces[:, idx] = 0.0
            placement[foot] = data.oMf[foot_frame_ids[foot]].copy()
    return WholeBodyReference(joints=joints, joint_velocities=velocities, com=P.X.get_np(x, "com"),
                              com_velocity=P.X.get_np(x, "h")[:3] / robot.mass, forces=forces, stance=stance,
                              base_rotation=data.oMi[1].rotation.copy(), foot_placement=placement)


def run_sim(settings: Settings, goal: Goal, max_cycles: int, progress=print) -> tuple[SimResult, PlanningCore, PhysicsModel]:
    """The closed loop from standing towards `goal`, at most `max_cycles` planning cycles."""
    core = PlanningCore(settings)
    P, planner = core.problem, core.planner
    robot = P.robot
    sim = PhysicsModel(robot, armature=ARMATURE)
    wbc = WholeBodyQP(robot, armature=ARMATURE)
    q0 = robot.standing_configuration()
    sim.set_state(q0)
    ref_data = wbc.model.createData()
    steps = int(round(P.dt / sim.model.opt.timestep))
    advance = settings.walk.advance_knots
    result = SimResult(standing_height=float(q0[2]), steps_per_knot=steps)
    plan_X, t = None, 0.0
    monitor = GoalMonitor(settings.walk)
    for cycle in range(max_cycles):
        q, v = sim.state()
        p_B, rho, s = robot.planner_state(q)
        forces = forces_at(P, plan_X, P.dt * advance) if plan_X is not None else None
        chi = state_from_estimate(P, p_B, rho, s, v[:3], v[3:6], v[6:][robot.joint_index], forces)
        t0 = time.perf_counter()
        r = core.advance(chi, goal, 1_000_000_000 + int(round(t * 1e9)))
        solve_wall = time.perf_counter() - t0
        plan_X, plan_points = r.X, P.points(r.X)
        dist, yaw = planner.goal_errors(chi, goal)
        for k in range(advance):
            for i in range(steps):
                ref = reference_at(P, robot, wbc.model, ref_data, wbc.foot_frame_ids, r.X, r.U, plan_points, k,
                                   i / steps)
                qs, vs = sim.state()
                tau, _ = wbc.torques(qs, vs, ref)
                sim.data.ctrl[:] = tau
                mujoco.mj_step(sim.model, sim.data)
                qs, _ = sim.state()
                F = sim.sole_contact_forces()
                result.records.append(SimRecord(
                    t=t + (k * steps + i + 1) * sim.model.opt.timestep, base=qs[:3].copy(), com=sim.com(),
                    com_ref=ref.com.copy(), joints_error=float(np.sqrt(np.mean((qs[7:] - ref.joints) ** 2))),
                    normal_planned={f: float(ref.forces[2, idx].sum()) for f, idx in P.feet_index.items()},
                    normal_simulated={f: float(F[f][2]) for f in F}, stance=dict(ref.stance),
                    corners=sim.sole_corners()))
                if qs[2] < FALLEN * q0[2] and result.fell_at is None:
                    result.fell_at = result.records[-1].t
        t += advance * P.dt
        rec = result.records[-1]
        info = {"cycle": cycle, "t": round(t, 3), "status": r.solution.status, "mode": r.info["mode"],
                "success": bool(r.info["success"]), "iterations": int(r.solution.iterations),
                "solve_s": round(solve_wall, 3), "distance_m": round(dist, 4), "yaw_error_rad": round(yaw, 4),
                "base_height_ratio": round(float(rec.base[2] / q0[2]), 4),
                "max_complementarity_residual": r.check.max_complementarity_residual,
                "max_com_consistency_error": r.check.max_com_consistency_error}
        result.cycles.append(info)
        progress(f"sim cycle {cycle:3d}  t {t:5.1f} s  {r.solution.status[:22]:22s} solve {solve_wall:6.2f} s  "
                 f"distance {dist:.3f} m  base {info['base_height_ratio'] * 100:.0f} % of standing  "
                 f"normal force L {rec.normal_simulated['left']:5.0f} R {rec.normal_simulated['right']:5.0f} N "
                 f"(planned {rec.normal_planned['left']:5.0f} {rec.normal_planned['right']:5.0f})")
        if result.fell_at is not None:
            progress(f"sim: the robot fell at {result.fell_at:.2f} s (base below {FALLEN:.0%} of standing)")
            break
        down = feet_down(P.points(chi), P.X.get_np(chi, "f"), P.feet_index, load_threshold(robot.mass))
        if monitor.update(dist, yaw, down):
            result.reached = True
            break
    return result, core, sim
