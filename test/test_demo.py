"""``dcc-planner demo``: node and mock robot as processes over DDS; a separate plain rclpy process
(this test) receives every output topic while it runs; the run folder holds its outputs."""

import json
import os
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from dcc_planner_ros.ros.node_topics import OUTPUT_TOPICS


@pytest.mark.parametrize("physics", [False, True], ids=["kinematic", "physics"])
def test_demo_runs_over_dds_and_another_process_receives_every_output(tmp_path, physics, ros_domain):
    """With --physics the mock robot is the MuJoCo robot, its controller tracking the plans it reads
    back from the node's messages: it stands on, carrying the planned forces."""
    domain = ros_domain()
    env = {**os.environ, "ROS_DOMAIN_ID": "0", "OMP_NUM_THREADS": "1"}      # the demo's own, not the caller's
    out = tmp_path / "run"
    demo = subprocess.Popen([sys.executable, "-m", "dcc_planner_ros.apps.cli", "demo", "--max-cycles", "2",
                             "--domain-id", str(domain),
                             "--out", str(out), *(["--physics"] if physics else [])], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    probe = rclpy.create_node("listener", context=ctx)
    got = {t: 0 for t in OUTPUT_TOPICS}
    qos = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE)
    for topic, cls in OUTPUT_TOPICS.items():
        probe.create_subscription(cls, topic, lambda m, t=topic: got.__setitem__(t, got[t] + 1), qos)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(probe)
    t0 = time.monotonic()
    while demo.poll() is None and time.monotonic() - t0 < 300:
        executor.spin_once(timeout_sec=0.2)
    text = demo.communicate(timeout=60)[0]
    probe.destroy_node()
    rclpy.shutdown(context=ctx)
    missing = [t for t, n in got.items() if n == 0]
    assert not missing, f"not received: {missing}\n{text[-2000:]}"
    assert got["dcc_planner/joint_trajectory"] == 2
    assert "cycle   1" in text and "cycle   2" in text and f"outputs in {out}" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cycles"] == 2 and summary["failed_solves"] == 0
    assert summary["node_exit_code"] == 0 and summary["mock_robot_exit_code"] == 0
    for key in ("robot", "complementarity", "goal", "reached", "final_goal_error_m", "final_yaw_error_rad",
                "sim_time_s", "cycles", "advance_s", "solve_time_s", "real_time_factor", "iterations_median",
                "failed_solves", "touchdowns", "max_complementarity_residual", "max_com_consistency_error", "log"):
        assert key in summary
    assert (out / "demo.png").stat().st_size > 10_000
    if physics:
        ph = summary["physics"]
        assert ph is not None, text[-2000:]
        assert ph["sim_time_s"] >= 0.2 - 1e-9 and ph["fell"] is False and ph["min_base_height_ratio"] > 0.9
        assert max(ph["tracking"]["normal_force_rms_of_weight"].values()) < 0.15
        assert ph["stance_slip_max_m"] < 0.01
    else:
        assert "physics" not in summary
    with open(out / "demo.mcap", "rb") as f:
        from mcap.reader import make_reader
        assert make_reader(f).get_summary().statistics.message_count > 0


def test_the_demo_counts_a_foot_in_the_air_as_not_settled(icub, icub_settings, icub_symbolic):
    """The check behind the demo's reached (run_demo counts a cycle as settled only when it holds): both
    feet bearing load on the ground, as walk's foot_contact asks."""
    import dataclasses

    from dcc_planner_ros.apps.demo import _both_feet_down, _feet_and_mass
    from dcc_planner_ros.core.problem.ocp import DCCProblem
    from dcc_planner_ros.core.model.contact_state import load_threshold
    from dcc_planner_ros.core.planning.plan_output import standing_plan
    from dcc_planner_ros.core.planning.planner_state import standing_state
    from msg_conversion.plan import contact_forces, contact_points

    problem = DCCProblem(icub, icub_settings, icub_symbolic)
    feet, mass = _feet_and_mass(icub_settings)
    assert mass == pytest.approx(icub.mass) and feet == problem.feet_index
    weight, threshold = mass * 9.81, load_threshold(mass)
    plan = standing_plan(problem, standing_state(problem), 10**9, "world")
    assert plan.contact_forces[0, :, 2].sum() == pytest.approx(weight, rel=1e-6)   # the weight is borne
    assert _both_feet_down({1: contact_points(plan)}, {0: contact_forces(plan)}, feet, threshold)
    left = feet["left"]
    pos, frc = plan.contact_positions.copy(), plan.contact_forces.copy()
    pos[:, left, 2] += 0.03                      # the left foot 3 cm up, its load on the right foot
    frc[:, feet["right"], :] += frc[:, left, :].sum(axis=1, keepdims=True) / len(feet["right"])
    frc[:, left, :] = 0.0
    swing = dataclasses.replace(plan, contact_positions=pos, contact_forces=frc)
    assert not _both_feet_down({1: contact_points(swing)}, {0: contact_forces(swing)}, feet, threshold)
    # the newest messages count: points by their stamp, forces by arrival
    stand_p, stand_f, swing_p, swing_f = (contact_points(plan), contact_forces(plan), contact_points(swing),
                                          contact_forces(swing))
    assert not _both_feet_down({1: stand_p, 2: swing_p}, {0: stand_f, 1: swing_f}, feet, threshold)
    assert _both_feet_down({2: stand_p, 1: swing_p}, {0: swing_f, 1: stand_f}, feet, threshold)
    # each condition alone: a foot up but still loaded, and a foot down but unloaded
    up_loaded = dataclasses.replace(plan, contact_positions=pos)
    down_unloaded = dataclasses.replace(plan, contact_forces=frc)
    assert not _both_feet_down({1: contact_points(up_loaded)}, {0: stand_f}, feet, threshold)
    assert not _both_feet_down({1: stand_p}, {0: contact_forces(down_unloaded)}, feet, threshold)
    assert not _both_feet_down({}, {}, feet, threshold)
