"""``dcc-planner sim --goal X Y YAW --out DIR``: the plans tracked in MuJoCo by the whole-body QP.

Runs sim/closed_loop.py and writes ``summary.json`` (the walk's fields, and whether and when the
robot fell, its lowest base height, tracking errors of joints, CoM and normal forces, the stance
feet's slip; docs' interfaces) and ``sim.png`` (footsteps and CoM from above; planned against
simulated normal force per foot; the base's height).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core.receding_horizon import Goal
from ..core.contact_state import load_threshold, touchdowns
from ..core.robot_model import STANDARD_GRAVITY
from ..core.settings import Settings
from ..sim.closed_loop import FALLEN, run_sim


def stance_slip(records) -> float:
    """The largest distance a sole's centre moved within one stretch of stance [m]."""
    worst = 0.0
    for foot in ("left", "right"):
        start = None
        for r in records:
            if r.stance[foot] and r.normal_simulated[foot] > 0.0:
                centre = r.corners[foot].mean(axis=0)
                start = centre if start is None else start
                worst = max(worst, float(np.linalg.norm(centre[:2] - start[:2])))
            else:
                start = None
    return worst


def simulated_touchdowns(records, robot, every: int) -> list[dict]:
    """Each simulated touchdown, by contact_state.touchdowns on the sole boxes' corners and the
    ground's normal force on each sole (shared evenly by its corners), read at every `every`-th
    control step, the plan's knots as the walk reads them: at 1 kHz a landing foot's force and
    height cross the thresholds several times within a few milliseconds."""
    records = records[every - 1::every]
    feet_index = {foot: [i for i, cp in enumerate(robot.contact_points) if cp.foot == foot]
                  for foot in ("left", "right")}
    points = np.zeros((len(records), 3, len(robot.contact_points)))
    forces = np.zeros_like(points)
    for k, r in enumerate(records):
        for foot, idx in feet_index.items():
            points[k][:, idx] = r.corners[foot].T
            forces[k][2, idx] = r.normal_simulated[foot] / len(idx)
    return touchdowns([r.t for r in records], points, forces, feet_index, load_threshold(robot.mass))


def summarize(result, robot, goal: Goal, dt_control: float, advance_s: float) -> dict:
    """summary.json (the interfaces' fields of ``sim``: the walk's, and the physics' own)."""
    recs = result.records
    weight = robot.mass * STANDARD_GRAVITY
    sim_time = recs[-1].t if recs else 0.0
    solves = np.array([c["solve_s"] for c in result.cycles]) if result.cycles else np.zeros(1)
    force_rms = {f: float(np.sqrt(np.mean([(r.normal_simulated[f] - r.normal_planned[f]) ** 2 for r in recs])))
                 for f in ("left", "right")}
    last = result.cycles[-1] if result.cycles else {}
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
        "touchdowns": simulated_touchdowns(recs, robot, result.steps_per_knot),
        "max_complementarity_residual": max((c["max_complementarity_residual"] for c in result.cycles), default=0.0),
        "max_com_consistency_error": max((c["max_com_consistency_error"] for c in result.cycles), default=0.0),
        "log": None,
        "fell": result.fell_at is not None, "fall_time_s": result.fell_at, "fallen_below_ratio": FALLEN,
        "min_base_height_ratio": min(float(r.base[2]) for r in recs) / result.standing_height if recs else None,
        "stance_slip_max_m": stance_slip(recs),
        "tracking": {"joint_position_rms_rad": float(np.sqrt(np.mean([r.joints_error ** 2 for r in recs]))),
                     "com_rms_m": float(np.sqrt(np.mean([np.sum((r.com - r.com_ref) ** 2) for r in recs]))),
                     "normal_force_rms_N": force_rms,
                     "normal_force_rms_of_weight": {f: v / weight for f, v in force_rms.items()}},
        "cycle_log": result.cycles,
    }


def plot(result, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    recs = result.records
    t = np.array([r.t for r in recs])
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(settings: Settings, goal: Goal, out: Path, max_cycles: int, progress=print) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    result, core, sim = run_sim(settings, goal, max_cycles, progress)
    summary = summarize(result, core.problem.robot, goal, float(sim.model.opt.timestep),
                        settings.walk.advance_knots * settings.horizon.dt)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(result, out / "sim.png")
    return summary
