"""Planner, whole-body QP and MuJoCo in one loop, without ROS (``dcc-planner sim``).

Each planning cycle plans from the simulated state (the planner's state chi from the simulated
base, joints and their velocities, the forces carried over from the previous plan, as the node
does from an estimate), then the controller tracks the plan's first ``walk.advance_knots``
intervals at the simulation's rate. The simulation waits for each plan: simulated time does not
pass while the planner solves, so a planner slower than real time is not a fall, and the loop
reports how much slower it was. The simulated robot (MuJoCo, the controller and the reference
of its newest plan) is a SimulatedRobot, which the mock robot with physics drives from the node's
messages in the same way.

Between two knots the references are the plan's forward-Euler line (37) of every state
(sim/plan_reference.py). A foot the plan puts down is in stance for the controller once the ground
pushes it (SimulatedRobot.touch_down); until then it keeps descending: measured on a 1 m walk's
plans, the swinging soles were 2-14 mm above the ground at the planned touch-downs (7-16 mm without
their velocities fed forward), and, held there rigid, the robot fell onto them 11-68 ms later.

A `log` (apps/sim.py's SimLog) receives the goal, every cycle's state and plan, and the simulated
state, torques and ground forces every ``log_every`` control steps.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..core.model.contact_state import feet_down, load_threshold
from ..core.planning.goal_monitor import GoalMonitor
from ..core.planning.plan_data import BaseSample, JointSample
from ..core.planning.plan_output import plan_data, standing_states
from ..core.planning.planning_core import PlanningCore
from ..core.planning.real_time import RealTimeRecord, knots_spanned
from ..core.planning.references import Goal
from ..core.planning.mode_search import mode_search_text
from ..core.model.robot_model import STANDARD_GRAVITY
from ..core.settings import Settings
from .physics_model import PhysicsModel
from .plan_reference import PlanReference
from .whole_body_qp import WholeBodyQP

ARMATURE = 0.01
"""The joints' rotor inertia [kg m^2], in the simulation and in the controller's model alike."""
FALLEN = 0.8
"""A base lower than this fraction of its standing height has fallen."""
TOUCH_LOAD = 0.02
"""A planned touch-down is made when the ground pushes the sole with this fraction of the weight."""
LATE_TOUCHDOWN_DEPTH = 0.01
"""A late foot is tracked to its planned placement this much lower [m] ..."""
LATE_TOUCHDOWN_SPEED = 0.1
"""... descending at this speed [m/s] until it touches."""


@dataclass
class SimRecord:
    """One control step's planned and simulated values."""

    t: float
    base: np.ndarray
    com: np.ndarray
    com_ref: np.ndarray
    joints_error: float
    normal_planned: dict     # each foot's normal force in the plan, also while it has not yet touched down
    normal_simulated: dict
    stance: dict             # the feet the controller holds on the ground (touch_down)
    corners: dict        # each sole box's bottom corners (4, 3), world
    q: np.ndarray | None = None     # the simulated configuration (Pinocchio's), for snapshots


@dataclass
class SimResult:
    records: list = field(default_factory=list)
    cycles: list = field(default_factory=list)        # one dict per planning cycle
    fell_at: float | None = None
    reached: bool = False
    standing_height: float = 1.0     # the base's height standing [m]
    steps_per_knot: int = 1          # control steps in one of the plan's intervals
    timing: RealTimeRecord | None = None    # with real_time: each plan's take-up (core.real_time)


class SimulatedRobot:
    """The robot in MuJoCo, standing, with its whole-body QP controller tracking plans (PlanData),
    and the record of every control step."""

    def __init__(self, robot, knot_dt: float, log=None, log_every: int = 10, t0_ns: int = 1_000_000_000):
        self.robot = robot
        self.sim = PhysicsModel(robot, armature=ARMATURE)
        self.wbc = WholeBodyQP(robot, armature=ARMATURE)
        self.reference = PlanReference(robot, self.wbc)
        q0 = robot.standing_configuration()
        self.sim.set_state(q0)
        self.h = float(self.sim.model.opt.timestep)
        self.result = SimResult(standing_height=float(q0[2]), steps_per_knot=int(round(knot_dt / self.h)))
        self.t = 0.0                     # simulated time from the start [s]
        self.log, self.log_every, self.t0_ns = log, log_every, t0_ns
        self._steps = 0
        self.contact = {"left": True, "right": True}     # the feet the ground carries (touch_down)

    def estimate(self):
        """(p_B, rho (w, x, y, z), s, v_B, omega (base frame), s_dot) now, as an estimator gives them."""
        q, v = self.sim.state()
        p_B, rho, s = self.robot.planner_state(q)
        return p_B, rho, s, v[:3], v[3:6], v[6:][self.robot.joint_index]

    def samples(self, stamp_ns: int) -> tuple[JointSample, BaseSample]:
        """The estimate as the node receives it (its joint states and odometry), stamped `stamp_ns`."""
        p_B, rho, s, v_B, omega, s_dot = self.estimate()
        return (JointSample(s, s_dot, stamp_ns),
                BaseSample(p_B, rho, v_B, omega, "world", "base", stamp_ns))

    def touch_down(self, ref, sole_forces: dict):
        """`ref` with a foot that the plan has put down, but that has not yet touched the ground,
        still swinging: towards its planned placement lowered by LATE_TOUCHDOWN_DEPTH at
        LATE_TOUCHDOWN_SPEED, with no force, until the ground pushes it with TOUCH_LOAD of the
        weight. A foot held rigid in the air (the stance rows of the controller) would wait there
        for the robot to fall onto it, the plan's forces on it unrealisable meanwhile."""
        touch = TOUCH_LOAD * self.robot.mass * STANDARD_GRAVITY
        for foot, idx in self.wbc.feet_index.items():
            if not ref.stance[foot]:
                self.contact[foot] = False
                continue
            if not self.contact[foot] and sole_forces[foot][2] > touch:
                self.contact[foot] = True
            if not self.contact[foot]:
                ref.stance[foot] = False
                ref.forces[:, idx] = 0.0
                placement = ref.foot_placement[foot].copy()
                placement.translation = placement.translation - np.array([0.0, 0.0, LATE_TOUCHDOWN_DEPTH])
                ref.foot_placement[foot] = placement
                ref.foot_velocity[foot] = np.array([0.0, 0.0, -LATE_TOUCHDOWN_SPEED, 0.0, 0.0, 0.0])
        return ref

    def track(self, plan, duration: float, offset: float = 0.0) -> None:
        """`duration` seconds of simulated time tracking `plan` from `offset` seconds after its stamp
        (0: the plan starts now; past its horizon its last knot is held)."""
        sim, wbc, feet = self.sim, self.wbc, self.wbc.feet_index
        F = sim.sole_contact_forces()       # the ground's forces now; each step's are read after it
        for j in range(int(round(duration / self.h))):
            ref = self.reference.at(plan, offset + j * self.h)
            planned = {f: float(ref.forces[2, idx].sum()) for f, idx in feet.items()}   # the plan's, as tracked
            ref = self.touch_down(ref, F)
            qs, vs = sim.state()
            tau, _ = wbc.torques(qs, vs, ref)
            sim.data.ctrl[:] = tau
            mujoco.mj_step(sim.model, sim.data)
            qs, vs = sim.state()
            F = sim.sole_contact_forces()
            self.t += self.h
            self._steps += 1
            if self.log is not None and self._steps % self.log_every == 0:
                self.log.physics(self.t0_ns + int(round(self.t * 1e9)), qs, vs, tau, F)
            self.result.records.append(SimRecord(
                t=self.t, base=qs[:3].copy(), com=sim.com(),
                com_ref=ref.com.copy(), joints_error=float(np.sqrt(np.mean((qs[7:] - ref.joints) ** 2))),
                normal_planned=planned,
                normal_simulated={f: float(F[f][2]) for f in F}, stance=dict(ref.stance),
                corners=sim.sole_corners(), q=qs.copy()))
            if qs[2] < FALLEN * self.result.standing_height and self.result.fell_at is None:
                self.result.fell_at = self.t

    @property
    def base_height_ratio(self) -> float:
        return float(self.sim.data.qpos[2]) / self.result.standing_height


def run_sim(settings: Settings, goal: Goal, max_cycles: int, progress=print, log=None,
            log_every: int = 10, core: PlanningCore | None = None, real_time: bool = False,
            clock=time.perf_counter) -> tuple[SimResult, PlanningCore, PhysicsModel]:
    """The closed loop from standing towards `goal`, at most `max_cycles` planning cycles.

    `log`, if given, has ``goal(goal, stamp_ns)``, ``cycle(chi, plan, holding)`` and
    ``physics(stamp_ns, q, v, tau, sole_forces)`` (q, v Pinocchio's, sole_forces the ground's force
    on each sole box, world). `core` is a planning core of `settings` to reuse.

    With `real_time` the simulation does not wait for a plan (core.real_time): while a cycle
    solves, for its wall time (`clock`), the controller tracks the plan it has (before the first,
    the standing posture), and the new plan is taken up at its knot of then."""
    core = core or PlanningCore(settings)
    P, planner = core.problem, core.planner
    robot = P.robot
    t0_ns = 1_000_000_000       # the log's time starts at 1 s, as walk's
    body = SimulatedRobot(robot, P.dt, log, log_every, t0_ns)
    result = body.result
    advance = settings.walk.advance_knots
    monitor = GoalMonitor(settings.walk)
    if log is not None:
        log.goal(goal, t0_ns)
    followed, followed_t0 = None, 0.0      # real time: the plan the controller tracks, its stamp's time
    result.timing = RealTimeRecord() if real_time else None
    for cycle in range(max_cycles):
        stamp_ns = t0_ns + int(round(body.t * 1e9))
        t0 = clock()
        chi = core.state(*body.samples(stamp_ns), stamp_ns)
        r = core.advance(chi, goal, stamp_ns)
        solve_wall = clock() - t0
        if log is not None:
            log.cycle(chi, r.plan, holding=r.info["mode"] == "standing")
        dist, yaw = planner.goal_errors(chi, goal)
        if real_time:
            # the controller goes on with the plan it has while this one is computed, then takes it up
            knots = knots_spanned(solve_wall, P.dt, advance)
            start = body.t
            if followed is None:     # before the first plan: the standing posture, held
                body.track(plan_data(P, *standing_states(P, chi), stamp_ns, core.frame), knots * P.dt)
                # the robot held still in the state the first plan was planned from: from its first knot
                followed, followed_t0 = r.plan, body.t
            else:
                horizon = followed_t0 + P.N * P.dt
                result.timing.without_plan_s += max(0.0, start + knots * P.dt - max(horizon, start))
                body.track(followed, knots * P.dt, offset=start - followed_t0)
                followed, followed_t0 = r.plan, start
            result.timing.add(solve_wall, knots * P.dt, body.t)
        else:
            body.track(r.plan, advance * P.dt)
        rec = result.records[-1]
        info = {"cycle": cycle, "t": round(body.t, 3), "status": r.solution.status, "mode": r.info["mode"],
                "success": bool(r.info["success"]), "iterations": int(r.solution.iterations),
                "solve_s": round(solve_wall, 3), "distance_m": round(dist, 4), "yaw_error_rad": round(yaw, 4),
                "base_height_ratio": round(body.base_height_ratio, 4),
                "max_complementarity_residual": r.check.max_complementarity_residual,
                "max_com_consistency_error": r.check.max_com_consistency_error}
        tail = ""
        if r.solution.report.mode_search is not None:    # a stalled cycle's search (mode_search.ModeSearch.search)
            info["mode_search"] = r.solution.report.mode_search.as_dict()
            tail = "  " + mode_search_text(info["mode_search"])
        result.cycles.append(info)
        progress(f"sim cycle {cycle:3d}  t {body.t:5.1f} s  {r.solution.status[:22]:22s} solve {solve_wall:6.2f} s  "
                 f"distance {dist:.3f} m  base {info['base_height_ratio'] * 100:.0f} % of standing  "
                 f"normal force L {rec.normal_simulated['left']:5.0f} R {rec.normal_simulated['right']:5.0f} N "
                 f"(planned {rec.normal_planned['left']:5.0f} {rec.normal_planned['right']:5.0f}){tail}")
        if result.fell_at is not None:
            progress(f"sim: the robot fell at {result.fell_at:.2f} s (base below {FALLEN:.0%} of standing)")
            break
        down = feet_down(P.points(chi), P.X.get_np(chi, "f"), P.feet_index, load_threshold(robot.mass))
        if monitor.update(dist, yaw, down):
            result.reached = True
            if result.timing is not None:
                result.timing.wall_time_to_goal_s = body.t
            break
    return result, core, body.sim
