"""``dcc-planner sim --goal X Y YAW --out DIR``: the plans tracked in MuJoCo by the whole-body QP.

Runs sim/closed_loop.py and writes ``summary.json`` (the walk's fields, and whether and when the
robot fell, its lowest base height, tracking errors of joints, CoM and normal forces, the stance
feet's slip; docs' interfaces), ``sim.mcap`` (walk.mcap's topics, each cycle's planner input and
outputs, and the simulation's own ``sim/*`` topics: the simulated joints with the controller's
torques, base, and the ground's force on each sole) and ``sim.png`` (footsteps and CoM from above;
planned against simulated normal force per foot; the base's height).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core.planning.references import Goal
from ..core.settings import Settings
from ..sim.closed_loop import run_sim
from ..sim.physics_figures import physics_figures
from .gait_figures import gait_summary, reached_time
from .walk import WalkLog

SIM_TOPICS = {"sim/joint_states": ("sensor_msgs/msg/JointState", "sensor_data"),
              "sim/odom": ("nav_msgs/msg/Odometry", "sensor_data"),
              "sim/left_foot_wrench": ("geometry_msgs/msg/WrenchStamped", "sensor_data"),
              "sim/right_foot_wrench": ("geometry_msgs/msg/WrenchStamped", "sensor_data")}
"""The simulation's topics in sim.mcap: joints (position, velocity, and as effort the torque the
controller applied), the base, and the ground's force on each sole box (world frame; its torque
is not measured, zero)."""


class SimLog(WalkLog):
    """sim.mcap: walk.mcap's topics (the state the planner planned from, the goal, every output),
    and the simulated robot on the ``sim/*`` topics."""

    def __init__(self, path: Path, problem, settings: Settings):
        super().__init__(path, problem, settings)
        for topic, (msgtype, qos) in SIM_TOPICS.items():
            self.log.add_topic(topic, msgtype, qos)
        self.robot = problem.robot

    def physics(self, stamp_ns: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray, sole_forces: dict) -> None:
        from geometry_msgs.msg import WrenchStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import JointState

        from msg_conversion.state import BaseSample, fill_joint_state, fill_odometry, fill_wrench
        ns = self.settings.node
        js, odom = JointState(), Odometry()
        fill_joint_state(js, self.robot.model_joint_names, q[7:], v[6:], stamp_ns)
        js.effort = [float(x) for x in tau]
        p_B, rho, _ = self.robot.planner_state(q)
        fill_odometry(odom, BaseSample(p_B, rho, v[:3], v[3:6], ns.world_frame, ns.base_frame, stamp_ns))
        self.log.write("sim/joint_states", js, stamp_ns)
        self.log.write("sim/odom", odom, stamp_ns)
        for foot, force in sole_forces.items():
            w = WrenchStamped()
            fill_wrench(w, force, np.zeros(3), ns.world_frame, stamp_ns)
            self.log.write(f"sim/{foot}_foot_wrench", w, stamp_ns)


def gait(result, touchdowns: list[dict], goal: Goal, settings: Settings | None) -> dict:
    """The simulated walk's gait fields (gait_figures.gait_summary), as walk's: from the simulated CoM
    and soles, the goal reached at the cycle from which the planner's distances stayed within the
    tolerances."""
    recs = result.records
    if not recs or settings is None:
        return {}
    t = np.array([r.t for r in recs])
    cycles = result.cycles
    reached_at = reached_time([c["t"] for c in cycles], [c["distance_m"] for c in cycles],
                              [c["yaw_error_rad"] for c in cycles], settings.walk.goal_tolerance,
                              settings.walk.yaw_tolerance, result.reached)
    centroid = np.array([np.mean([r.corners[f].mean(axis=0)[:2] for f in r.corners], axis=0) for r in recs])
    return {"reached_at_s": reached_at,
            **gait_summary(t, np.array([r.com[:2] for r in recs]), centroid, (goal.x, goal.y),
                           [td["t"] for td in touchdowns], reached_at if reached_at is not None else float(t[-1]),
                           settings.targets.com_speed)}


def summarize(result, robot, goal: Goal, dt_control: float, advance_s: float, log: str | None = None,
              settings: Settings | None = None) -> dict:
    """summary.json (the interfaces' fields of ``sim``: the walk's, and the physics' own; with
    `settings`, the gait's too)."""
    recs = result.records
    sim_time = recs[-1].t if recs else 0.0
    solves = np.array([c["solve_s"] for c in result.cycles]) if result.cycles else np.zeros(1)
    last = result.cycles[-1] if result.cycles else {}
    physics = physics_figures(result, robot)
    return {
        "robot": robot.settings.name, "goal": {"x": goal.x, "y": goal.y, "yaw": goal.yaw},
        "reached": result.reached, "final_goal_error_m": last.get("distance_m"),
        "final_yaw_error_rad": last.get("yaw_error_rad"),
        "sim_time_s": round(sim_time, 4), "cycles": len(result.cycles), "advance_s": advance_s,
        "control_period_s": dt_control,
        "solve_time_s": {"median": float(np.median(solves)), "p95": float(np.percentile(solves, 95)),
                         "max": float(solves.max())},
        "real_time_factor": float(np.median(solves)) / advance_s,
        "iterations_median": float(np.median([c["iterations"] for c in result.cycles])) if result.cycles else 0.0,
        "failed_solves": sum(not c["success"] for c in result.cycles),
        "mode_searches": sum("mode_search" in c for c in result.cycles),
        "mode_searches_kept": sum(bool(c.get("mode_search", {}).get("kept")) for c in result.cycles),
        # the checks of the converged plans, as walk's and demo's (a failed solve's iterate is not followed)
        **{k: max((c[k] for c in result.cycles if c["success"]), default=0.0)
           for k in ("max_complementarity_residual", "max_com_consistency_error")},
        "log": log,
        **(result.timing.summary() if result.timing is not None else {}),
        **physics,
        **gait(result, physics["touchdowns"], goal, settings),
        "cycle_log": result.cycles,
    }


def skeleton(model, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The robot at q as segments from each joint to its parent's (world), by Pinocchio's kinematics."""
    import pinocchio as pin
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return [(data.oMi[model.parents[i]].translation.copy(), data.oMi[i].translation.copy())
            for i in range(2, model.njoints)]


def plot(result, path: Path, model=None, snapshots: int = 6) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    recs = result.records
    t = np.array([r.t for r in recs])
    fig, ax = plt.subplots(1, 4 if model is not None else 3, figsize=(20 if model is not None else 15, 4.5))
    com, ref = np.array([r.com for r in recs]), np.array([r.com_ref for r in recs])
    ax[0].plot(ref[:, 0], ref[:, 1], "k--", lw=1, label="CoM planned")
    ax[0].plot(com[:, 0], com[:, 1], "k", lw=1.5, label="CoM simulated")
    for foot, colour in (("left", "tab:blue"), ("right", "tab:red")):
        soles = np.array([r.corners[foot].mean(axis=0) for r in recs
                          if r.stance[foot] and r.normal_simulated[foot] > 1.0])
        if len(soles):
            ax[0].plot(soles[:, 0], soles[:, 1], "s", ms=4, color=colour, alpha=0.3, label=f"{foot} sole in stance")
        ax[1].plot(t, [r.normal_planned[foot] for r in recs], "--", color=colour, label=f"{foot} planned")
        ax[1].plot(t, [r.normal_simulated[foot] for r in recs], color=colour, lw=1, label=f"{foot} simulated")
    ax[0].set(xlabel="x [m]", ylabel="y [m]", title="from above")
    ax[0].axis("equal")
    ax[0].legend(fontsize=7)
    ax[1].set(xlabel="t [s]", ylabel="normal force [N]", title="normal force per foot")
    ax[1].legend(fontsize=7)
    ax[2].plot(t, [r.base[2] for r in recs])
    ax[2].set(xlabel="t [s]", ylabel="base height [m]", title="base height")
    if model is not None and recs:
        # snapshots from the side, drawn from the simulated joints; later ones darker
        picks = np.linspace(0, len(recs) - 1, snapshots).round().astype(int)
        for n, i in enumerate(picks):
            shade = 0.75 * (1 - n / max(len(picks) - 1, 1))
            for a, b in skeleton(model, recs[i].q):
                ax[3].plot([a[0], b[0]], [a[2], b[2]], color=str(shade), lw=1.2)
            for foot, colour in (("left", "tab:blue"), ("right", "tab:red")):
                c = recs[i].corners[foot]
                ax[3].plot(c[:, 0], c[:, 2], ".", color=colour, ms=3)
            ax[3].annotate(f"{recs[i].t:.1f} s", (recs[i].base[0], recs[i].base[2] + 0.12), fontsize=7, ha="center")
        ax[3].axhline(0.0, color="k", lw=0.8)
        ax[3].set(xlabel="x [m]", ylabel="z [m]", title="snapshots from the side (simulated)")
        ax[3].axis("equal")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(settings: Settings, goal: Goal, out: Path, max_cycles: int, progress=print, real_time: bool = False) -> dict:
    from ..core.planning.planning_core import PlanningCore
    out.mkdir(parents=True, exist_ok=True)
    core = PlanningCore(settings)
    log = SimLog(out / "sim.mcap", core.problem, settings)
    try:
        result, core, sim = run_sim(settings, goal, max_cycles, progress, log=log, core=core, real_time=real_time)
    finally:
        log.close()
    summary = summarize(result, core.problem.robot, goal, float(sim.model.opt.timestep),
                        settings.walk.advance_knots * settings.horizon.dt, str(out / "sim.mcap"), settings)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(result, out / "sim.png", sim.robot.model)
    return summary
