"""The node as a process: SIGINT during a solve and SIGTERM while waiting both stop it cleanly, with
the planning thread joined and the MCAP log finished (indexed, readable)."""

import os
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader


def _start(args, env):
    return subprocess.Popen([sys.executable, "-m", "dcc_planner_ros.apps.cli", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _env(domain: int):
    return {**os.environ, "ROS_DOMAIN_ID": str(domain), "OMP_NUM_THREADS": "1"}


def _counts(path):
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        assert summary is not None and summary.chunk_indexes is not None
    with AnyReader([path]) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def test_sigterm_while_waiting_finishes_the_log(tmp_path, ros_domain):
    log = tmp_path / "node.mcap"
    proc = _start(["node", "--ros-args", "-p", f"node.log:={log}", "-p", "node.status_period:=0.2"], _env(ros_domain()))
    time.sleep(8.0)
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    assert _counts(log)["dcc_planner/status"] >= 5


def test_sigint_during_a_solve_stops_the_solve_joins_the_thread_and_finishes_the_log(tmp_path, ros_domain):
    import rclpy
    from geometry_msgs.msg import PoseStamped

    env = _env(ros_domain())
    log = tmp_path / "node.mcap"
    node = _start(["node", "--ros-args", "-p", "use_sim_time:=true", "-p", f"node.log:={log}"], env)
    mock = _start(["mock-robot", "--ros-args", "-p", "lockstep:=0.2"], env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    probe = rclpy.create_node("probe", context=ctx)
    pub = probe.create_publisher(PoseStamped, "goal_pose", 10)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 8.0:        # the goal, until the node has it (its log says so)
            g = PoseStamped()
            g.header.frame_id = "world"
            g.pose.position.x, g.pose.orientation.w = 1.0, 1.0
            pub.publish(g)
            time.sleep(0.5)
        time.sleep(4.0)                            # a solve is under way (the warm cycles take seconds)
        stopped = time.monotonic()
        node.send_signal(signal.SIGINT)
        out, _ = node.communicate(timeout=60)
        took = time.monotonic() - stopped
    finally:
        mock.send_signal(signal.SIGINT)
        mock.communicate(timeout=30)
        probe.destroy_node()
        rclpy.shutdown(context=ctx)
    assert node.returncode == 0, out
    assert "goal (1.000, 0.000" in out
    assert took < 15.0, f"the node took {took:.1f} s to stop: the solve was not interrupted"
    counts = _counts(log)
    assert counts["goal_pose"] >= 1 and counts["joint_states"] >= 1
