"""The figures of a walk in physics (a SimResult): whether and when the robot fell, its lowest base
height, its stance feet's slip, its touchdowns, and how closely it tracked the plans (joints, CoM,
normal force per foot). ``dcc-planner sim`` and the mock robot with physics report them alike.
"""

from __future__ import annotations

import numpy as np

from ..core.model.contact_state import load_threshold, touchdowns
from ..core.model.robot_model import STANDARD_GRAVITY
from .closed_loop import FALLEN, SimResult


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


def physics_figures(result: SimResult, robot) -> dict:
    """summary.json's physics fields (docs' interfaces: ``sim``), and the simulated touchdowns."""
    recs = result.records
    if not recs:
        return {"fell": False, "fall_time_s": None, "fallen_below_ratio": FALLEN, "min_base_height_ratio": None,
                "stance_slip_max_m": 0.0, "touchdowns": [], "tracking": None}
    weight = robot.mass * STANDARD_GRAVITY
    force_rms = {f: float(np.sqrt(np.mean([(r.normal_simulated[f] - r.normal_planned[f]) ** 2 for r in recs])))
                 for f in ("left", "right")}
    return {
        "fell": result.fell_at is not None, "fall_time_s": result.fell_at, "fallen_below_ratio": FALLEN,
        "min_base_height_ratio": min(float(r.base[2]) for r in recs) / result.standing_height,
        "stance_slip_max_m": stance_slip(recs),
        "touchdowns": simulated_touchdowns(recs, robot, result.steps_per_knot),
        "tracking": {"joint_position_rms_rad": float(np.sqrt(np.mean([r.joints_error ** 2 for r in recs]))),
                     "com_rms_m": float(np.sqrt(np.mean([np.sum((r.com - r.com_ref) ** 2) for r in recs]))),
                     "normal_force_rms_N": force_rms,
                     "normal_force_rms_of_weight": {f: v / weight for f, v in force_rms.items()}},
    }
