"""The closed loop of planner, whole-body QP and MuJoCo (sim/closed_loop.py), from standing towards
a goal 1 m ahead, for its first 1.2 s (6 planning cycles, the first from a shipped plan): the
simulated robot does not fall, lifts the planned foot while the other carries its weight, and its
ground forces follow the planned ones. Its sim.mcap, read back by rosbags, holds the planner's
topics of every cycle and the simulated robot's."""

from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from dcc_planner_ros.apps.sim import SimLog, summarize
from dcc_planner_ros.sim.physics_figures import stance_slip
from dcc_planner_ros.core.planning.planning_core import PlanningCore
from dcc_planner_ros.core.planning.references import Goal
from dcc_planner_ros.core.model.robot_model import STANDARD_GRAVITY
from dcc_planner_ros.sim.closed_loop import run_sim


def read_log(path: Path) -> dict:
    """topic -> [(log time, message)] of an MCAP file, by rosbags."""
    out: dict = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, reader.deserialize(raw, conn.msgtype)))
    return out


def test_the_first_step_of_a_plan_is_taken_in_physics(icub_settings, tmp_path):
    goal = Goal(1.0, 0.0, 0.0)
    core = PlanningCore(icub_settings)
    log = SimLog(tmp_path / "sim.mcap", core.problem, icub_settings)
    result, core, sim = run_sim(icub_settings, goal, max_cycles=6, progress=lambda line: None, log=log, core=core)
    log.close()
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
    summary = summarize(result, robot, goal, float(sim.model.opt.timestep), 0.2, settings=icub_settings)
    # its gait: the longest stance without a step runs from the start or a touchdown to the next one
    # or the walk's end, and a step was taken within the 1.2 s
    events = [result.records[0].t] + [td["t"] for td in summary["touchdowns"]] + [result.records[-1].t]
    assert summary["longest_stance_without_step_s"] == pytest.approx(max(np.diff(events)))
    assert summary["longest_stance_from_s"] in events and summary["reached_at_s"] is None
    assert max(summary["tracking"]["normal_force_rms_of_weight"].values()) < 0.15
    assert summary["stance_slip_max_m"] == stance_slip(result.records) < 0.01
    assert summary["fell"] is False and summary["min_base_height_ratio"] > 0.8
    assert np.isfinite(summary["tracking"]["com_rms_m"]) and summary["failed_solves"] == 0
    # the plans followed are physics: complementarity met, CoM state consistent with the joints
    assert summary["max_complementarity_residual"] <= 1e-6 and summary["max_com_consistency_error"] <= 1e-4

    # the log: each cycle's planner input and plan, the simulated robot every 10 control steps
    topics = read_log(tmp_path / "sim.mcap")
    assert len(topics["joint_states"]) == len(topics["dcc_planner/contact_forces"]) == 6
    assert len(topics["goal_pose"]) == 1 and topics["goal_pose"][0][1].pose.position.x == 1.0
    every = 10
    limit = np.where(sim.model.actuator_forcelimited, sim.model.actuator_forcerange[:, 1], np.inf)
    assert len(topics["sim/joint_states"]) == len(result.records) // every
    for (stamp, js), (_, odom), (_, left), (_, right), rec in zip(
            topics["sim/joint_states"], topics["sim/odom"], topics["sim/left_foot_wrench"],
            topics["sim/right_foot_wrench"], result.records[every - 1::every]):
        assert abs(stamp * 1e-9 - 1.0 - rec.t) < 1e-6
        assert np.allclose([odom.pose.pose.position.x, odom.pose.pose.position.y, odom.pose.pose.position.z],
                           rec.base, atol=1e-12)
        assert left.wrench.force.z == rec.normal_simulated["left"]
        assert right.wrench.force.z == rec.normal_simulated["right"]
        assert np.all(np.abs(js.effort) <= limit + 1e-9), "a logged torque beyond the motor's limit"
