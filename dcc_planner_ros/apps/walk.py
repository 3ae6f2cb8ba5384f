"""A closed-loop walk without ROS (``dcc-planner walk``): the planner and a kinematic robot.

The kinematic robot follows the plan's references: it integrates the base and
joint velocities of the first ``advance_knots`` intervals (eqs. 41-43), and its
contact points, CoM and momentum are then recomputed from its own kinematics
(eqs. 44-46). The contact forces, which a kinematic robot cannot produce, are
the plan's. The planner re-solves from that state, warm-started.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.ocp import DCCProblem, Solution, shifted_plan
from ..core.plan_output import foot_down, load_threshold
from ..core.planner_state import standing_state, state_from_estimate
from ..core.receding_horizon import Goal, RecedingHorizonPlanner
from ..core.robot_model import RobotModel
from ..core.settings import Settings


class KinematicRobot:
    """Follows the plan's references by integrating its control intervals (eqs. 37-43).

    The robot's state advances with the planner's own dynamics (forward Euler, as in the
    OCP) under the plan's controls, from the robot's own current state; the quaternion is
    re-normalised. A kinematic robot that recomputed its contact points from its joints would
    put a loaded point a fraction of a millimetre above the ground (the plan's constraints hold
    to 1e-4), and the DCC of the next solve's first interval then has no feasible force rate:
    measured, every warm solve after the first step failed that way.
    """

    def __init__(self, problem: DCCProblem, chi: np.ndarray):
        self.problem = problem
        self.chi = chi

    def follow(self, sol: Solution, knots: int, start: int = 0) -> np.ndarray:
        """Integrate intervals start..start+knots-1 of a plan from the robot's own state."""
        P, X = self.problem, self.problem.X
        chi = self.chi.copy()
        for k in range(start, start + knots):
            chi = chi + P.dt * np.asarray(P.dynamics(chi, sol.U[k])).ravel()
            rho = X.get_np(chi, "rho")
            X.set_np(chi, "rho", rho / np.linalg.norm(rho))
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
    checks: list = field(default_factory=list)
    plans: list = field(default_factory=list)
    success: list = field(default_factory=list)            # whether each cycle's solve converged
    attempts: list = field(default_factory=list)           # each cycle's solves, in order (receding_horizon)


def plan_check_maxima(checks: list) -> dict:
    """The largest residuals and errors of a set of plan checks (receding_horizon.PlanCheck)."""
    if not checks:
        return {}
    return {"max_complementarity_residual": max(c.max_complementarity_residual for c in checks),
            "max_com_consistency_error": max(c.max_com_consistency_error for c in checks),
            "max_contact_point_error": max(c.max_contact_point_error for c in checks),
            "max_friction_violation": max(c.max_friction_violation for c in checks),
            "max_loaded_slip_speed_m_s": max(c.max_loaded_slip_speed for c in checks),
            "max_contact_product_N_m": max(c.max_contact_product for c in checks)}


def foot_contact(problem: DCCProblem, chi: np.ndarray, foot: str, threshold: float) -> bool:
    """A foot is in contact when its normal force exceeds `threshold` [N] and its points are down."""
    return bool(foot_down(problem.points(chi), problem.X.get_np(chi, "f"), problem.feet_index[foot],
                          threshold))


def touchdowns_from(times, P: np.ndarray, F: np.ndarray, feet_index: dict, threshold: float) -> list[dict]:
    """Each lift-off then touch-down of a foot, with where it landed; P, F are (T, 3, n_c)."""
    out = []
    for foot, idx in feet_index.items():
        was = True
        for t, p, f in zip(times, P, F):
            now = bool(foot_down(p, f, idx, threshold))
            if now and not was:
                c = p[:, idx].mean(axis=1)
                out.append({"foot": foot, "t": float(t), "x": float(c[0]), "y": float(c[1])})
            was = now
    return sorted(out, key=lambda d: d["t"])


def touchdowns(problem: DCCProblem, times: list, states: list) -> list[dict]:
    """Touchdowns of a sequence of planner states."""
    X = problem.X
    P = problem.points(np.array(states))
    F = np.array([X.get_np(c, "f") for c in states])
    return touchdowns_from(times, P, F, problem.feet_index, load_threshold(problem.robot.mass))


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
        g = PoseStamped()
        g.header.frame_id = self.settings.node.world_frame
        g.header.stamp.sec, g.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        g.pose.position.x, g.pose.position.y = goal.x, goal.y
        g.pose.orientation.z, g.pose.orientation.w = np.sin(goal.yaw / 2), np.cos(goal.yaw / 2)
        self.log.write("goal_pose", g, stamp_ns)

    def cycle(self, chi: np.ndarray, X: np.ndarray, U: np.ndarray, stamp_ns: int, holding: bool = False) -> None:
        """One cycle: the robot's state chi and the plan (states X, controls U) it follows from now, or,
        `holding`, a failed plan it does not follow (the robot then holds its state, at rest)."""
        from msg_conversion.plan import plan_messages
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import JointState

        from msg_conversion.state import BaseSample, fill_joint_state, fill_odometry
        from ..core.plan_output import plan_data
        from ..core.planning_core import sole_placements
        P, ns = self.problem, self.settings.node
        plan = plan_data(P, X, U, stamp_ns, ns.world_frame)
        js, odom = JointState(), Odometry()
        # the pose is the robot's own; the velocities are those it executes now, the plan's first
        still = 0.0 if holding else 1.0
        fill_joint_state(js, plan.joint_names, P.X.get_np(chi, "s"), still * plan.joint_velocities[0], stamp_ns)
        fill_odometry(odom, BaseSample(P.X.get_np(chi, "p_B"), P.X.get_np(chi, "rho"),
                                       still * plan.base_linear_velocities[0], still * plan.base_angular_velocities[0],
                                       ns.world_frame, ns.base_frame, stamp_ns))
        self.log.write("joint_states", js, stamp_ns)
        self.log.write("odom", odom, stamp_ns)
        for topic, msg in plan_messages(plan, sole_placements(P, plan)).items():
            self.log.write(topic, msg, stamp_ns)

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
             start_log: tuple[Path, int | None] | None = None) -> tuple[dict, WalkRecord]:
    """Walk to the goal from a standing start, or from the state at a cycle of an earlier walk's
    log, `start_log` = (walk.mcap, cycle or None for its last); returns summary.json's content and
    the record. A log that cannot give that state raises WalkLogError before any solve.

    With `out` and `log`, every cycle's state and outputs go to ``out/walk.mcap``.
    """
    t_start = time.perf_counter()
    if problem is None:
        problem = DCCProblem(RobotModel(settings.robot), settings)
    startup_s = time.perf_counter() - t_start
    planner = RecedingHorizonPlanner(problem)
    start = "standing"
    if start_log is None:
        chi = standing_state(problem)
    else:
        chi, cycle = state_from_walk_log(problem, start_log[0], start_log[1], settings.node.contact_height)
        start = {"log": str(start_log[0]), "cycle": cycle}
        progress(f"starting from cycle {cycle} of {start_log[0]}")
    robot = KinematicRobot(problem, chi)
    w = settings.walk
    advance = w.advance_knots
    rec = WalkRecord()
    rec.t.append(0.0)
    rec.states.append(chi)
    settled = 0
    reached = False
    failed = 0
    t = 0.0
    committed, offset = None, 0
    failed_in_row = 0
    walk_log = WalkLog(out / "walk.mcap", problem, settings) if out is not None and log else None
    t0_ns = 1_000_000_000       # the log's time starts at 1 s
    if walk_log is not None:
        walk_log.goal(goal, t0_ns)
    for cycle in range(w.max_cycles):
        sol = planner.plan(chi, goal)
        # the plan the robot follows from now: this one, or after a failed solve the last converged
        # one from the knot it has reached, while that plan lasts; else none, and the robot holds
        if sol.success:
            committed, offset = sol, 0
        elif committed is not None:
            offset += advance
            if offset + advance > problem.N:
                committed = None
        if walk_log is not None:
            if committed is None:      # holding: the failed plan is logged, with the robot at rest
                walk_log.cycle(chi, sol.X, sol.U, t0_ns + int(round(t * 1e9)), holding=True)
            else:
                # (logged unshifted, the state's velocities would lag the robot)
                walk_log.cycle(chi, *shifted_plan(committed.X, committed.U, offset), t0_ns + int(round(t * 1e9)))
        if not sol.success:
            failed += 1
        failed_in_row = 0 if sol.success else failed_in_row + 1
        check = planner.check(sol)
        rec.solve_time_s.append(sol.solve_time_s)
        rec.function_time_s.append(sol.extra.get("function_time_s", float("nan")))
        rec.inertia_corrections.append(sol.extra.get("inertia_corrections", 0))
        rec.shift_time_s.append(sol.extra.get("shift_time_s", 0.0))
        rec.iterations.append(sol.iterations)
        rec.status.append(sol.status)
        rec.checks.append(check)
        rec.success.append(sol.success)
        rec.attempts.append(list(sol.extra.get("attempts", [])))
        rec.plans.append(sol.X)
        chi = robot.chi if committed is None else robot.follow(committed, advance, start=offset)
        t += advance * problem.dt
        dist, yaw_err = planner.goal_errors(chi, goal)
        rec.t.append(t)
        rec.states.append(chi)
        rec.distance.append(dist)
        tail = f"  tail {sol.extra['shift_iterations']} it ({sol.extra['shift_held']} held)" \
            if "shift_iterations" in sol.extra else ""
        progress(f"cycle {cycle + 1:3d}  t {t:5.1f} s  solve {sol.solve_time_s:6.2f} s  it {sol.iterations:4d}  "
                 f"{sol.status[:24]:24s} distance to goal {dist:.3f} m  yaw error {yaw_err:.3f} rad{tail}")
        if failed_in_row >= w.max_failed_cycles:
            progress(f"giving up: {failed_in_row} failed cycles in a row")
            break
        both_down = all(foot_contact(problem, chi, f, load_threshold(problem.robot.mass)) for f in ("left", "right"))
        if dist <= w.goal_tolerance and yaw_err <= w.yaw_tolerance and both_down:
            settled += 1
            if settled >= w.settle_cycles:
                reached = True
                break
        else:
            settled = 0
    dist, yaw_err = planner.goal_errors(chi, goal)
    times = np.array(rec.solve_time_s)
    summary = {
        "robot": settings.robot.name, "complementarity": settings.contact.normal,
        "planar": settings.contact.planar,
        "goal": {"x": goal.x, "y": goal.y, "yaw": goal.yaw}, "reached": reached,
        "final_goal_error_m": dist, "final_yaw_error_rad": yaw_err, "sim_time_s": t,
        "cycles": len(rec.solve_time_s), "advance_s": advance * problem.dt,
        "solve_time_s": {"median": float(np.median(times)), "p95": float(np.percentile(times, 95)),
                         "max": float(times.max())},
        "real_time_factor": float(np.median(times)) / (advance * problem.dt),
        "iterations_median": float(np.median(rec.iterations)), "failed_solves": failed,
        **iteration_costs(rec),
        "touchdowns": touchdowns(problem, rec.t, rec.states),
        # the checks of every solve (a loaded foot should not slide: the relaxed planar condition
        # (102) lets it, measured), then over the converged plans alone, the ones the robot followed
        # (a failed solve's plan is not: the previous plan is, shifted)
        **plan_check_maxima(rec.checks),
        "converged_plans": plan_check_maxima([c for c, ok in zip(rec.checks, rec.success) if ok]),
        "average_speed_m_s": float(np.linalg.norm(planner.centroid(chi) - planner.centroid(rec.states[0])) / max(t, 1e-9)),
        "startup_s": startup_s, "log": str(out / "walk.mcap") if walk_log is not None else None,
        "start": start,
        # the first plan: from a shipped plan (plan_library) or the cold start, and what it took
        "first_plan_s": rec.solve_time_s[0] if rec.solve_time_s else None,
        "first_plan_attempts": rec.attempts[0] if rec.attempts else [],
    }
    if walk_log is not None:
        walk_log.close()
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        plot_walk(problem, rec, summary, out / "walk.png")
    return summary, rec


def plot_walk(problem: DCCProblem, rec: WalkRecord, summary: dict, path: Path) -> None:
    """walk.png of a walk's record."""
    X = problem.X
    P = problem.points(np.array(rec.states))
    F = np.array([X.get_np(c, "f") for c in rec.states])
    com = np.array([X.get_np(c, "com") for c in rec.states])
    plot_run(np.array(rec.t), P, F, com, problem.feet_index, problem.robot.mass * 9.81, summary, path)


def plot_run(t: np.ndarray, P: np.ndarray, F: np.ndarray, com: np.ndarray, feet: dict, weight: float,
             summary: dict, path: Path) -> None:
    """Footsteps and CoM path from above; contact forces per foot; feet heights over time.

    P, F: contact points and forces (T, 3, n_c) at times t; com (T, 3).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"left": "tab:blue", "right": "tab:red"}
    order = [0, 1, 3, 2, 0]
    fig = plt.figure(figsize=(12, 8))
    ax = fig.add_subplot(1, 2, 1)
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
    ax.set_aspect("equal")
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{summary['robot']}, {summary['complementarity']}: from above")
    ax.grid(alpha=0.3)
    ax2 = fig.add_subplot(2, 2, 2)
    for foot, idx in feet.items():
        ax2.plot(t, F[:, 2, idx].sum(axis=1), color=colors[foot], label=f"{foot} foot")
    ax2.axhline(weight, color="k", ls=":", lw=1, label="m|g|")
    ax2.set(ylabel="normal force [N]", title="contact forces per foot")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    ax3 = fig.add_subplot(2, 2, 4, sharex=ax2)
    for foot, idx in feet.items():
        ax3.plot(t, 100 * P[:, 2, idx].max(axis=1), color=colors[foot], label=f"{foot} foot (highest point)")
    ax3.set(xlabel="time [s]", ylabel="height [cm]", title="feet heights")
    ax3.legend(fontsize=8)
    ax3.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
