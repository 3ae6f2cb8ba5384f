"""A closed-loop walk without ROS (``dcc-planner walk``): the planner and a kinematic robot.

The walk runs the node's receding-horizon loop (planning_core.PlanningCore.advance) against a
robot that follows the references: the mock robot's integrator (core.kinematic_robot) moves its
base and joints under the velocities of the first ``advance_knots`` intervals (eqs. 41-43), and
its forces, centroidal momentum and CoM follow the OCP's dynamics under the same controls
(WalkRobot). The planner re-solves from that state, warm-started.
"""

from __future__ import annotations

import json
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.model.contact_state import feet_down, load_threshold, touchdowns
from ..core.planning.goal_monitor import GoalMonitor
from ..core.model.kinematic_robot import KinematicRobot
from ..core.problem.ocp import DCCProblem
from ..core.planning.plan_data import BaseSample, JointSample
from ..core.planning.planner_state import standing_state, state_from_configuration, state_from_estimate
from ..core.planning.planning_core import PlanningCore, check_values
from ..core.planning.real_time import PlanFollower, RealTimeRecord, knots_spanned
from ..core.planning.references import Goal
from ..core.planning.mode_search import mode_search_text
from ..core.model.robot_model import STANDARD_GRAVITY
from ..core.settings import Settings
from .gait_figures import gait_summary, reached_time, speed_panel, swing_spans


class WalkRobot:
    """The walk's robot: the kinematic robot (core.kinematic_robot) moves the base and the joints
    under the plan's velocities; the rest of its state, which a kinematic robot does not produce
    (forces, centroidal momentum, CoM), follows the OCP's dynamics (37)-(40) under the same controls.

    A robot that recomputed its contact points, CoM and momentum from its joints would put a loaded
    point a fraction of a millimetre above the ground (the plan's constraints hold to 1e-4), and
    the DCC of the next solve's first interval then has no feasible force rate: measured, every warm
    solve after the first step failed that way. The node's estimate puts such points down instead
    (planner_state.state_from_estimate).
    """

    def __init__(self, problem: DCCProblem, chi: np.ndarray):
        self.problem = problem
        X = problem.X
        self.kinematic = KinematicRobot(X.get_np(chi, "p_B"), X.get_np(chi, "rho"), X.get_np(chi, "s"))
        self.chi = chi

    def follow(self, U: np.ndarray, knots: int) -> np.ndarray:
        """Integrate a plan's first `knots` intervals (controls U) from the robot's own state."""
        P, X, Uc = self.problem, self.problem.X, self.problem.U
        chi = self.chi.copy()
        for u in U[:knots]:
            chi = chi + P.dt * np.asarray(P.dynamics(chi, u)).ravel()
            self.kinematic.step(P.dt, Uc.get_np(u, "v_B"), Uc.get_np(u, "u_rho"), Uc.get_np(u, "u_s"))
            for name in ("p_B", "rho", "s"):
                X.set_np(chi, name, getattr(self.kinematic, name))
        self.chi = chi
        return chi


def iteration_costs(rec, first: int = 0) -> dict:
    """What a cycle costs, over the cycles from `first`: the median time per Ipopt iteration, and the
    median share of the solve spent in the compiled functions (the rest is Ipopt itself, mostly the
    sparse factorisation)."""
    times, its, funcs = rec.solve_time_s[first:], rec.iterations[first:], rec.function_time_s[first:]
    corrections, shifts = rec.inertia_corrections[first:], rec.shift_time_s[first:]
    return {"time_per_iteration_ms": float(np.median([1e3 * t / max(i, 1) for t, i in zip(times, its)]
                                                     or [np.nan])),
            "function_time_share": float(np.nanmedian([f / t for f, t in zip(funcs, times) if t > 0]
                                                      or [np.nan])),
            # the share of iterations that factorised the KKT matrix again (inertia correction)
            "inertia_correction_share": float(np.nanmedian([c / i for c, i in zip(corrections, its) if i > 0]
                                                           or [np.nan])),
            # the feasible shift's tail solve, part of each warm cycle's solve time
            "shift_time_s_median": float(np.median(shifts or [0.0]))}


@dataclass
class WalkRecord:
    """What the walk did, cycle by cycle."""

    t: list = field(default_factory=list)
    states: list = field(default_factory=list)
    solve_time_s: list = field(default_factory=list)
    function_time_s: list = field(default_factory=list)   # of the last attempt of each cycle
    inertia_corrections: list = field(default_factory=list)  # of the last attempt of each cycle
    shift_time_s: list = field(default_factory=list)      # the feasible shift's tail solve
    iterations: list = field(default_factory=list)
    status: list = field(default_factory=list)
    distance: list = field(default_factory=list)
    yaw_error: list = field(default_factory=list)
    checks: list = field(default_factory=list)
    plans: list = field(default_factory=list)
    success: list = field(default_factory=list)            # whether each cycle's solve converged
    attempts: list = field(default_factory=list)           # each cycle's solves, in order (receding_horizon)
    mode_searches: list = field(default_factory=list)      # (cycle, what it found) of each mode search
    cycle_start: dict = field(default_factory=dict, repr=False)   # each list's length as the cycle began

    def begin_cycle(self) -> None:
        """Note where this cycle's entries begin, so that an interrupted cycle can be dropped."""
        self.cycle_start = {name: len(getattr(self, name)) for name in self.__dataclass_fields__
                            if name != "cycle_start"}

    def drop_unfinished_cycle(self) -> None:
        """Forget what the cycle under way when the walk was stopped had recorded (a KeyboardInterrupt)."""
        for name, n in self.cycle_start.items():
            del getattr(self, name)[n:]


def plan_check_maxima(checks: list) -> dict:
    """The largest residuals and errors of a set of plan checks (plan_checks.PlanCheck)."""
    if not checks:
        return {}
    values = [check_values(c) for c in checks]
    return {k: max(v[k] for v in values) for k in values[0]}


def both_feet_down(problem: DCCProblem, chi: np.ndarray) -> bool:
    """Both feet loaded with their points on the ground (contact_state.foot_down)."""
    return feet_down(problem.points(chi), problem.X.get_np(chi, "f"), problem.feet_index,
                     load_threshold(problem.robot.mass))


def walk_touchdowns(problem: DCCProblem, times: list, states: list) -> list[dict]:
    """Touchdowns of a sequence of planner states (contact_state.touchdowns)."""
    F = problem.X.get_np(np.array(states), "f")
    return touchdowns(times, problem.points(np.array(states)), F, problem.feet_index,
                      load_threshold(problem.robot.mass))


class WalkLog:
    """walk.mcap: each cycle's robot state (as the node would receive it), the goal, and every output."""

    def __init__(self, path: Path, problem: DCCProblem, settings: Settings):
        from ..ros.mcap_log import McapLog
        from ..ros.node_topics import declare_topics
        self.log = McapLog(path)
        self.problem, self.settings = problem, settings
        declare_topics(self.log)

    def goal(self, goal: Goal, stamp_ns: int) -> None:
        from geometry_msgs.msg import PoseStamped

        from msg_conversion.plan import yaw_quaternion
        g = PoseStamped()
        g.header.frame_id = self.settings.node.world_frame
        g.header.stamp.sec, g.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        g.pose.position.x, g.pose.position.y = goal.x, goal.y
        g.pose.orientation = yaw_quaternion(goal.yaw)
        self.log.write("goal_pose", g, stamp_ns)

    def cycle(self, chi: np.ndarray, plan, holding: bool = False) -> None:
        """One cycle: the robot's state chi and the references (a PlanData) it follows from now, or,
        `holding`, the standing reference (the robot then holds its state, at rest)."""
        P, ns = self.problem, self.settings.node
        stamp_ns = plan.stamp_ns
        # the pose is the robot's own; the velocities are those it executes now, the plan's first
        still = 0.0 if holding else 1.0
        self.state(JointSample(P.X.get_np(chi, "s"), still * plan.joint_velocities[0], stamp_ns),
                   BaseSample(P.X.get_np(chi, "p_B"), P.X.get_np(chi, "rho"), still * plan.base_linear_velocities[0],
                              still * plan.base_angular_velocities[0], ns.world_frame, ns.base_frame, stamp_ns))
        self.plan(plan, stamp_ns)

    def state(self, joints: JointSample, base: BaseSample) -> None:
        """The robot's state as the node receives it: joint_states and odom, at their stamp."""
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import JointState

        from msg_conversion.state import fill_joint_state, fill_odometry
        js, odom = JointState(), Odometry()
        fill_joint_state(js, list(self.problem.robot.settings.joints), joints.positions, joints.velocities,
                         joints.stamp_ns)
        fill_odometry(odom, base)
        self.log.write("joint_states", js, joints.stamp_ns)
        self.log.write("odom", odom, base.stamp_ns)

    def plan(self, plan, log_time_ns: int) -> None:
        """Every output of a plan, logged at `log_time_ns` (when the robot takes it up), stamped with
        the state's time it was planned from."""
        from msg_conversion.plan import plan_messages
        from ..core.planning.planning_core import sole_placements
        for topic, msg in plan_messages(plan, sole_placements(self.problem, plan)).items():
            self.log.write(topic, msg, log_time_ns, plan.stamp_ns)

    def close(self) -> None:
        self.log.close()


class WalkLogError(ValueError):
    """A walk's log that cannot give the state asked of it; the message says why."""


def state_from_walk_log(problem: DCCProblem, path: Path, cycle: int | None = None,
                        contact_height: float = 2e-3) -> tuple[np.ndarray, int]:
    """(chi, cycle): the robot's state at the start of a cycle (from 0; None: the last) of a walk's log.

    As the node would estimate it from the same messages: joints and floating base from
    joint_states and odom, so the contact points, CoM and centroidal momentum follow from the
    kinematics (eqs. 44-46, h = CMM nu); the forces are those of the plan the robot follows from
    there (contact_forces, knot 0). Raises WalkLogError for an unreadable log or a cycle it lacks.
    """
    from rosbags.highlevel import AnyReader, AnyReaderError

    from msg_conversion.plan import forces_from_message
    from msg_conversion.state import InputError, joint_state_to_joints, odometry_to_base
    topics = ("joint_states", "odom", "dcc_planner/contact_forces")
    got = {topic: [] for topic in topics}
    try:
        with AnyReader([Path(path)]) as reader:
            for con, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic in topics]):
                got[con.topic].append(reader.deserialize(raw, con.msgtype))
    except (AnyReaderError, OSError) as exc:
        raise WalkLogError(f"{path} cannot be read: {exc}") from None
    logged = min(len(msgs) for msgs in got.values())
    cycle = logged - 1 if cycle is None else cycle
    if not 0 <= cycle < logged:
        raise WalkLogError(f"{path} logs {logged} walk cycles (0 to {logged - 1}); it has no cycle {cycle}")
    try:
        joints = joint_state_to_joints(got["joint_states"][cycle], problem.robot.settings.joints)
        base = odometry_to_base(got["odom"][cycle])
    except InputError as exc:
        raise WalkLogError(f"{path}, cycle {cycle}: {exc}") from None
    forces = forces_from_message(got["dcc_planner/contact_forces"][cycle])[0].T
    chi = state_from_estimate(problem, base.position, base.quaternion, joints.positions, base.linear_velocity,
                              base.angular_velocity, joints.velocities, forces, contact_height)
    return chi, cycle


def run_walk(settings: Settings, goal: Goal, out: Path | None = None, progress=print,
             problem: DCCProblem | None = None, log: bool = True,
             start_log: tuple[Path, int | None] | None = None, save_cycles: Path | None = None,
             resume: Path | None = None, real_time: bool = False, clock=time.perf_counter) -> tuple[dict, WalkRecord]:
    """Walk to the goal from a standing start, or from the state at a cycle of an earlier walk's
    log, `start_log` = (walk.mcap, cycle or None for its last); returns summary.json's content and
    the record. A log that cannot give that state raises WalkLogError before any solve.

    With `out` and `log`, every cycle's state and outputs go to ``out/walk.mcap``. With
    `save_cycles`, the start of every cycle (the state, the planner's warm start and mode-search
    record, the goal monitor's count) is pickled to ``save_cycles/cycle_NNN.pkl``; `resume` walks
    on from one such file, warm, as the walk did from there (save_cycle, load_cycle): a study of
    one cycle or of a walk's end costs that cycle or that end, not the walk from standing.

    In lockstep (the default) the robot waits for each plan and follows its first
    ``walk.advance_knots`` intervals. With `real_time` it does not wait (core.real_time): it follows
    the plan it has for the wall time (`clock`) each cycle takes, and plans are taken up late.
    """
    if real_time and (resume is not None or start_log is not None or save_cycles is not None):
        raise WalkLogError("a walk in wall-clock time starts standing: --resume, --from-log and "
                           "--save-cycles are the lockstep walk's")
    t_start = time.perf_counter()
    core = PlanningCore(settings, problem)
    problem, planner = core.problem, core.planner
    startup_s = time.perf_counter() - t_start
    start = "standing"
    monitor = GoalMonitor(settings.walk)
    t, first_cycle = 0.0, 0
    if resume is not None:
        saved = load_cycle(resume, problem)
        chi, t, first_cycle, monitor = saved["chi"], saved["t"], saved["cycle"], saved["monitor"]
        if first_cycle >= settings.walk.max_cycles:
            raise WalkLogError(f"{resume} is the start of cycle {first_cycle}, and walk.max_cycles "
                               f"({settings.walk.max_cycles}) counts the cycles from the walk's start: "
                               f"give --max-cycles more than {first_cycle}")
        core.restore(saved["core"])
        start = {"saved_cycle": str(resume), "cycle": first_cycle}
        progress(f"resuming at cycle {first_cycle} (t {t:.1f} s) from {resume}")
    elif start_log is None:
        chi = standing_state(problem)
    else:
        chi, cycle = state_from_walk_log(problem, start_log[0], start_log[1], settings.node.contact_height)
        start = {"log": str(start_log[0]), "cycle": cycle}
        progress(f"starting from cycle {cycle} of {start_log[0]}")
    rec = WalkRecord()
    rec.t.append(t)
    rec.states.append(chi)
    walk_log = WalkLog(out / "walk.mcap", problem, settings) if out is not None and log else None
    t0_ns = 1_000_000_000       # the log's time starts at 1 s
    if walk_log is not None:
        walk_log.goal(goal, t0_ns)
    timing = RealTimeRecord() if real_time else None
    interrupted = False
    try:
        if real_time:
            chi, t = _real_time_cycles(core, goal, chi, t, first_cycle, rec, monitor, progress, walk_log,
                                       t0_ns, timing, clock)
        else:
            chi, t = _lockstep_cycles(core, goal, chi, t, first_cycle, rec, monitor, progress, walk_log,
                                      t0_ns, save_cycles)
    except KeyboardInterrupt:
        # stopped by a KeyboardInterrupt (Ctrl-C outside Ipopt, whose solve CasADi keeps from it): the
        # cycles walked so far are summarised, plotted and logged as any walk's, the cycle under way dropped
        rec.drop_unfinished_cycle()
        if not rec.solve_time_s:
            if walk_log is not None:
                walk_log.close()
            raise
        interrupted = True
        chi, t = rec.states[-1], rec.t[-1]
        progress(f"interrupted after {len(rec.solve_time_s)} cycles ({t:.1f} s): writing what was walked")
    reached = monitor.reached
    dist, yaw_err = planner.goal_errors(chi, goal)
    times = np.array(rec.solve_time_s)
    advance = settings.walk.advance_knots
    summary = {
        "robot": settings.robot.name, "complementarity": settings.contact.normal,
        "planar": settings.contact.planar,
        "goal": {"x": goal.x, "y": goal.y, "yaw": goal.yaw}, "reached": reached, "interrupted": interrupted,
        "final_goal_error_m": dist, "final_yaw_error_rad": yaw_err, "sim_time_s": t,
        "cycles": len(rec.solve_time_s), "advance_s": advance * problem.dt,
        "solve_time_s": {"median": float(np.median(times)), "p95": float(np.percentile(times, 95)),
                         "max": float(times.max())},
        "real_time_factor": float(np.median(times)) / (advance * problem.dt),
        "iterations_median": float(np.median(rec.iterations)), "iterations_total": int(sum(rec.iterations)),
        "failed_solves": sum(not ok for ok in rec.success),
        **iteration_costs(rec),
        "touchdowns": walk_touchdowns(problem, rec.t, rec.states),
        # the checks of every solve (a loaded foot should not slide: the relaxed planar condition
        # (102) lets it, measured), then over the converged plans alone, the ones the robot followed
        # (a failed solve's plan is not: the previous plan is, shifted)
        **plan_check_maxima(rec.checks),
        "converged_plans": plan_check_maxima([c for c, ok in zip(rec.checks, rec.success) if ok]),
        "average_speed_m_s": float(np.linalg.norm(planner.centroid(chi) - planner.centroid(rec.states[0])) / max(t, 1e-9)),
        "reached_at_s": reached_time(rec.t[1:], rec.distance, rec.yaw_error, settings.walk.goal_tolerance,
                                     settings.walk.yaw_tolerance, reached),
        "startup_s": startup_s, "log": str(out / "walk.mcap") if walk_log is not None else None,
        "start": start,
        # the first plan: from a shipped plan (plan_library) or the cold start, and what it took
        "first_plan_s": rec.solve_time_s[0] if rec.solve_time_s else None,
        "first_plan_attempts": rec.attempts[0] if rec.attempts else [],
        # the stalled cycles' mode searches (mode_search.ModeSearch.search): how often, how often kept
        "mode_searches": len(rec.mode_searches), "mode_searches_kept": sum(bool(m["kept"]) for m in rec.mode_searches),
        "mode_search_cycles": rec.mode_searches,
        # each failed cycle's solves in turn (receding_horizon.plan: warm, without multipliers, recovery)
        "failed_cycles": [{"cycle": first_cycle + i, "attempts": a, "iterations": it}
                          for i, (ok, a, it) in enumerate(zip(rec.success, rec.attempts, rec.iterations)) if not ok],
    }
    # how it walked (gait_figures): its longest stance without a step before the goal, its pace
    summary.update(gait_summary(rec.t, _com_xy(problem, rec.states), _centroid_xy(planner, rec.states),
                                (goal.x, goal.y), [td["t"] for td in summary["touchdowns"]],
                                summary["reached_at_s"] if reached else t, settings.targets.com_speed))
    if timing is not None:
        if reached:
            timing.wall_time_to_goal_s = t
        summary.update(timing.summary())
        # what the robot did: its own contact points under the forces the plans it followed command,
        # at every knot and between them (PlanChecker.between_knots on the executed states)
        slip, product, _ = planner.checker.between_knots(np.array(rec.states))
        summary["executed"] = {"max_loaded_slip_speed_m_s": slip, "max_contact_product_N_m": max(product, 0.0)}
    if walk_log is not None:
        walk_log.close()
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        plot_walk(problem, rec, summary, out / "walk.png")
    return summary, rec


def _com_xy(problem: DCCProblem, states: list) -> np.ndarray:
    return problem.X.get_np(np.array(states), "com")[:, :2]


def _centroid_xy(planner, states: list) -> np.ndarray:
    return np.array([planner.centroid(c) for c in states])


def _record(rec: WalkRecord, cycle: int, result, wall_s: float | None = None) -> None:
    """One cycle's solve in the walk's record."""
    sol = result.solution
    rec.solve_time_s.append(sol.solve_time_s if wall_s is None else wall_s)
    report = sol.report
    rec.function_time_s.append(report.function_time_s)
    rec.inertia_corrections.append(report.inertia_corrections)
    rec.shift_time_s.append(report.tail.time_s if report.tail is not None else 0.0)
    rec.iterations.append(sol.iterations)
    rec.status.append(sol.status)
    rec.checks.append(result.check)
    rec.success.append(sol.success)
    rec.attempts.append(list(report.attempts))
    rec.plans.append(sol.X)
    if report.mode_search is not None:
        rec.mode_searches.append({"cycle": cycle, **report.mode_search.as_dict()})


def _cycle_line(cycle: int, t: float, result, solve_s: float, dist: float, yaw_err: float, rec: WalkRecord,
                extra: str = "") -> str:
    sol = result.solution
    shift, search = sol.report.tail, sol.report.mode_search
    tail = f"  tail {shift.iterations} it ({shift.held} held, violation {shift.violation:.2g})" if shift else ""
    if search is not None:
        tail += "  " + mode_search_text(search.as_dict())
    if not sol.success:
        tail += "  attempts: " + ", ".join(rec.attempts[-1])
    return (f"cycle {cycle + 1:3d}  t {t:5.1f} s  solve {solve_s:6.2f} s  it {sol.iterations:4d}  "
            f"{sol.status[:24]:24s} distance to goal {dist:.3f} m  yaw error {yaw_err:.3f} rad{extra}{tail}")


def _lockstep_cycles(core: PlanningCore, goal: Goal, chi: np.ndarray, t: float, first_cycle: int, rec: WalkRecord,
                     monitor: GoalMonitor, progress, walk_log, t0_ns: int, save_cycles: Path | None = None):
    """The walk whose robot waits for each plan: (the last state, its time, None)."""
    problem, planner, settings = core.problem, core.planner, core.settings
    robot = WalkRobot(problem, chi)
    advance = settings.walk.advance_knots
    for cycle in range(first_cycle, settings.walk.max_cycles):
        rec.begin_cycle()
        if save_cycles is not None:
            save_cycle(save_cycles, cycle, t, chi, goal, core, monitor)
        # the receding-horizon loop of the node (planning_core): the plan the robot follows from now,
        # after a failed solve the last converged one from the knot it has reached while it lasts, or
        # with none the standing reference, which the robot holds
        result = core.advance(chi, goal, t0_ns + int(round(t * 1e9)))
        holding = result.info["mode"] == "standing"
        if walk_log is not None:
            walk_log.cycle(chi, result.plan, holding=holding)
        _record(rec, cycle, result)
        chi = robot.chi if holding else robot.follow(result.U, advance)
        t += advance * problem.dt
        dist, yaw_err = planner.goal_errors(chi, goal)
        rec.t.append(t)
        rec.states.append(chi)
        rec.distance.append(dist)
        rec.yaw_error.append(yaw_err)
        progress(_cycle_line(cycle, t, result, result.solution.solve_time_s, dist, yaw_err, rec))
        if _walk_ends(core, monitor, chi, dist, yaw_err, progress):
            break
    return chi, t


def _walk_ends(core: PlanningCore, monitor: GoalMonitor, chi: np.ndarray, dist: float, yaw_err: float,
               progress) -> bool:
    """Whether the walk stops after this cycle: too many failed cycles in a row, or the goal reached."""
    if core.failures >= core.settings.node.max_consecutive_failures:
        progress(f"giving up: {core.failures} failed cycles in a row")
        return True
    return monitor.update(dist, yaw_err, both_feet_down(core.problem, chi))


def executed_state(problem: DCCProblem, robot: PlanFollower) -> np.ndarray:
    """The planner state of what the robot does now: its own configuration and velocities (contact
    points, CoM and momentum from its kinematics, eqs. 44-46), the forces its plan commands."""
    r = robot.kinematic
    v_B, omega, s_dot = robot.velocities
    return state_from_configuration(problem, r.p_B, r.rho, r.s, np.concatenate([v_B, omega, s_dot]),
                                    robot.forces())


def _real_time_cycles(core: PlanningCore, goal: Goal, chi: np.ndarray, t: float, first_cycle: int, rec: WalkRecord,
                      monitor: GoalMonitor, progress, walk_log, t0_ns: int, timing: RealTimeRecord,
                      clock=time.perf_counter):
    """The walk whose robot does not wait (core.real_time): each cycle plans from the robot's state
    estimated as the node estimates it (PlanningCore.cycle); while it solves, the robot follows the
    plan it has; the new plan is taken up at its knot of then. Its timing goes to `timing`. (The
    last executed state, its time.)"""
    problem, planner, settings = core.problem, core.planner, core.settings
    ns = settings.node
    X = problem.X
    robot = PlanFollower(X.get_np(chi, "p_B"), X.get_np(chi, "rho"), X.get_np(chi, "s"), problem.dt)
    for cycle in range(first_cycle, settings.walk.max_cycles):
        rec.begin_cycle()
        stamp_ns = t0_ns + int(round(t * 1e9))
        joints, base = robot.samples(stamp_ns, ns.world_frame, ns.base_frame)
        began = clock()
        result = core.cycle(joints, base, goal, stamp_ns)
        wall = clock() - began
        knots = knots_spanned(wall, problem.dt, settings.walk.advance_knots)
        if walk_log is not None:
            walk_log.state(joints, base)
        _record(rec, cycle, result, wall)
        # the robot goes on with the plan it has while this one is computed, knot by knot
        for _ in range(knots):
            held = robot.advance(1)
            if robot.plan is not None:
                timing.without_plan_s += held * problem.dt
            rec.t.append(robot.t)
            rec.states.append(executed_state(problem, robot) if robot.plan is not None else rec.states[-1])
        t = robot.t
        # ... then takes this one up at its knot of now (the standing reference: it holds still). A
        # robot that held still without a plan is still in the state this one was planned from: it
        # takes it up from its first knot
        robot.take_up(None if result.info["mode"] == "standing" else result.plan,
                      t - knots * problem.dt if robot.plan is not None else t)
        timing.add(wall, knots * problem.dt, t)
        if walk_log is not None:
            walk_log.plan(result.plan, t0_ns + int(round(t * 1e9)))
        chi = executed_state(problem, robot) if robot.plan is not None else rec.states[-1]
        dist, yaw_err = planner.goal_errors(chi, goal)
        rec.distance.append(dist)
        rec.yaw_error.append(yaw_err)
        progress(_cycle_line(cycle, t, result, wall, dist, yaw_err, rec,
                             f"  plan taken up {knots * problem.dt:.1f} s old"))
        if _walk_ends(core, monitor, chi, dist, yaw_err, progress):
            break
    return chi, t


def save_cycle(folder: Path, cycle: int, t: float, chi: np.ndarray, goal: Goal, core: PlanningCore,
               monitor: GoalMonitor) -> Path:
    """``folder/cycle_NNN.pkl``: the start of a walk's cycle, as run_walk(resume=...) walks on from it."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"cycle_{cycle:03d}.pkl"
    with path.open("wb") as f:
        pickle.dump({"cycle": cycle, "t": t, "chi": chi, "goal": goal, "n_w": core.problem.n_w,
                     "core": core.memory(), "monitor": monitor}, f)
    return path


def load_cycle(path: Path, problem: DCCProblem) -> dict:
    """A save_cycle file, for `problem`; WalkLogError for one that is unreadable or of another NLP's size."""
    try:
        with Path(path).open("rb") as f:
            saved = pickle.load(f)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError) as exc:
        raise WalkLogError(f"{path} cannot be read as a saved cycle: {exc}") from None
    except ImportError as exc:     # a module of the package that saved it is gone: an older version's
        raise WalkLogError(f"{path} was saved by another version of the package ({exc}); save the cycles "
                           "again with this one") from None
    if saved.get("n_w") != problem.n_w or saved["chi"].shape != (problem.X.size,):
        raise WalkLogError(f"{path} is a cycle of a problem with {saved.get('n_w')} variables; this one "
                           f"has {problem.n_w} (another robot, horizon or contact model)")
    return saved


def plot_walk(problem: DCCProblem, rec: WalkRecord, summary: dict, path: Path) -> None:
    """walk.png of a walk's record."""
    X = problem.X
    P = problem.points(np.array(rec.states))
    F = np.array([X.get_np(c, "f") for c in rec.states])
    com = np.array([X.get_np(c, "com") for c in rec.states])
    plot_run(np.array(rec.t), P, F, com, problem.feet_index, problem.robot.mass * STANDARD_GRAVITY, summary, path,
             summary["target_com_speed_m_s"])


def plot_run(t: np.ndarray, P: np.ndarray, F: np.ndarray, com: np.ndarray, feet: dict, weight: float,
             summary: dict, path: Path, target_speed: float) -> None:
    """Footsteps and CoM path from above; contact forces per foot; feet heights over time; the CoM's
    speed over time against `target_speed`, with the steps' timing (gait_figures.speed_panel).

    P, F: contact points and forces (T, 3, n_c) at times t; com (T, 3).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"left": "tab:blue", "right": "tab:red"}
    order = [0, 1, 3, 2, 0]
    # the path from above across the whole width (a walk is longer than it is wide), forces and heights below
    fig = plt.figure(figsize=(12, 11.5))
    grid = fig.add_gridspec(3, 2, height_ratios=[1.1, 1.0, 0.8])
    ax = fig.add_subplot(grid[0, :])
    for foot, idx in feet.items():
        corners = [idx[i] for i in order]
        ax.fill(P[0, 0, corners], P[0, 1, corners], color=colors[foot], alpha=0.15, label=f"{foot} start")
        for td in summary["touchdowns"]:
            if td["foot"] == foot:
                k = int(np.argmin(np.abs(t - td["t"])))
                ax.fill(P[k, 0, corners], P[k, 1, corners], color=colors[foot], alpha=0.5,
                        label=f"{foot} touchdowns")
        ax.plot(P[:, 0, idx].mean(axis=1), P[:, 1, idx].mean(axis=1), color=colors[foot], lw=0.8)
    ax.plot(com[:, 0], com[:, 1], "k-", lw=1.5, label="CoM")
    g = summary["goal"]
    ax.plot(g["x"], g["y"], "g*", ms=15, label="goal")
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{summary['robot']}, {summary['complementarity']}: from above")
    ax.grid(alpha=0.3)
    ax2 = fig.add_subplot(grid[1, 0])
    for foot, idx in feet.items():
        ax2.plot(t, F[:, 2, idx].sum(axis=1), color=colors[foot], label=f"{foot} foot")
    ax2.axhline(weight, color="k", ls=":", lw=1, label="m|g|")
    ax2.set(xlabel="time [s]", ylabel="normal force [N]", title="contact forces per foot")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    ax3 = fig.add_subplot(grid[1, 1], sharex=ax2)
    for foot, idx in feet.items():
        ax3.plot(t, 100 * P[:, 2, idx].max(axis=1), color=colors[foot], label=f"{foot} foot (highest point)")
    ax3.set(xlabel="time [s]", ylabel="height [cm]", title="feet heights")
    ax3.legend(fontsize=8)
    ax3.grid(alpha=0.3)
    ax4 = fig.add_subplot(grid[2, :], sharex=ax2)
    ok = np.all(np.isfinite(com[:, :2]), axis=1)
    speed_panel(ax4, t[ok], com[ok, :2], target_speed, summary["touchdowns"], swing_spans(t, P[:, 2, :], feet),
                colors, summary.get("reached_at_s"))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
