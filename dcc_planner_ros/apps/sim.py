"""``dcc-planner sim --goal X Y YAW --out DIR``: the plans tracked in MuJoCo by the whole-body QP.

Runs sim/closed_loop.py and writes ``summary.json`` (reached, goal error, whether and when the
robot fell, tracking errors of joints, CoM and normal forces, stance feet's slip, how much slower
than real time the planner was) and ``sim.png`` (footsteps and CoM from above; planned against
simulated normal force per foot; the base's height).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core.receding_horizon import Goal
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
                start = r.soles[foot] if start is None else start
                worst = max(worst, float(np.linalg.norm(r.soles[foot][:2] - start[:2])))
            else:
                start = None
    return worst


def summarize(result, robot, goal: Goal, dt_control: float) -> dict:
    recs = result.records
    weight = robot.mass * STANDARD_GRAVITY
    sim_time = recs[-1].t if recs else 0.0
    solve = sum(c["solve_s"] for c in result.cycles)
    force_rms = {f: float(np.sqrt(np.mean([(r.normal_simulated[f] - r.normal_planned[f]) ** 2 for r in recs]))) / weight
                 for f in ("left", "right")}
    last = result.cycles[-1] if result.cycles else {}
    return {
        "robot": robot.settings.name, "goal": {"x": goal.x, "y": goal.y, "yaw": goal.yaw},
        "reached": result.reached, "final_goal_error_m": last.get("distance_m"),
        "final_yaw_error_rad": last.get("yaw_error_rad"),
        "fell": result.fell_at is not None, "fell_at_s": result.fell_at, "fallen_below_ratio": FALLEN,
        "sim_time_s": round(sim_time, 4), "cycles": len(result.cycles), "control_period_s": dt_control,
        "planner_slower_than_real_time": round(solve / sim_time, 2) if sim_time > 0 else None,
        "min_base_height_ratio": min(c["base_height_ratio"] for c in result.cycles) if result.cycles else None,
        "joints_rms_error_rad": float(np.sqrt(np.mean([r.joints_error ** 2 for r in recs]))),
        "com_rms_error_m": float(np.sqrt(np.mean([np.sum((r.com - r.com_ref) ** 2) for r in recs]))),
        "normal_force_rms_error_of_weight": force_rms,
        "max_stance_slip_m": stance_slip(recs),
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
        soles = np.array([r.soles[foot] for r in recs if r.stance[foot] and r.normal_simulated[foot] > 1.0])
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
    summary = summarize(result, core.problem.robot, goal, float(sim.model.opt.timestep))
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(result, out / "sim.png")
    return summary
