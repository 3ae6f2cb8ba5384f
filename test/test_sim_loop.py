"""The closed loop of planner, whole-body QP and MuJoCo (sim/closed_loop.py), from standing towards
a goal 1 m ahead, for its first 1.2 s (6 planning cycles, the first from a shipped plan): the
simulated robot does not fall, lifts the planned foot while the other carries its weight, and its
ground forces follow the planned ones."""

import numpy as np

from dcc_planner_ros.apps.sim import stance_slip, summarize
from dcc_planner_ros.core.receding_horizon import Goal
from dcc_planner_ros.core.robot_model import STANDARD_GRAVITY
from dcc_planner_ros.sim.closed_loop import run_sim


def test_the_first_step_of_a_plan_is_taken_in_physics(icub_settings):
    goal = Goal(1.0, 0.0, 0.0)
    result, core, sim = run_sim(icub_settings, goal, max_cycles=6, progress=lambda line: None)
    robot = core.problem.robot
    weight = robot.mass * STANDARD_GRAVITY
    assert result.fell_at is None and len(result.cycles) == 6
    assert min(c["base_height_ratio"] for c in result.cycles) > 0.8
    # a foot the plan lifts is off the ground in the simulation, the other one carrying the weight
    lifted = [r for r in result.records if not r.stance["left"] or not r.stance["right"]]
    assert lifted, "no foot was planned in the air in 1.2 s"
    off = [r for r in lifted if min(r.normal_simulated.values()) < 0.01 * weight]
    assert len(off) > 0.5 * len(lifted)
    for r in off:
        assert abs(sum(r.normal_simulated.values()) - weight) < 0.15 * weight
    summary = summarize(result, robot, goal, float(sim.model.opt.timestep), 0.2)
    assert max(summary["tracking"]["normal_force_rms_of_weight"].values()) < 0.15
    assert summary["stance_slip_max_m"] == stance_slip(result.records) < 0.01
    assert summary["fell"] is False and summary["min_base_height_ratio"] > 0.8
    assert np.isfinite(summary["tracking"]["com_rms_m"]) and summary["failed_solves"] == 0
