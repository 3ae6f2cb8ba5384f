"""``dcc-planner demo``: node and mock robot as processes over DDS; a separate plain rclpy process
(this test) receives every output topic while it runs; the run folder holds its outputs."""

import json
import os
import random
import subprocess
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from dcc_planner_ros.node_topics import OUTPUT_TOPICS


def test_demo_runs_over_dds_and_another_process_receives_every_output(tmp_path):
    domain = random.randint(100, 200)
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "OMP_NUM_THREADS": "1"}
    out = tmp_path / "run"
    demo = subprocess.Popen([sys.executable, "-m", "dcc_planner_ros.cli", "demo", "--max-cycles", "2",
                             "--out", str(out)], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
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
    with open(out / "demo.mcap", "rb") as f:
        from mcap.reader import make_reader
        assert make_reader(f).get_summary().statistics.message_count > 0
