"""The mock robot and the node as a new user starts them, in two processes with their defaults and the
shipped params file, in real time over DDS, and a goal sent from an outside rclpy client: every output
arrives, the first plan is a warm solve from a shipped plan, the mock robot walks, bad input is
named and planning goes on after it, and SIGINT stops the node with exit code 0 and a readable log."""

import copy
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosbags.highlevel import AnyReader

from dcc_planner_ros.ros.node_topics import OUTPUT_TOPICS
from dcc_planner_ros.core.settings import CONFIG_DIR
from geometry_msgs.msg import PoseStamped
from msg_conversion.state import stamp_to_ns
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

GOAL_X = 1.0


def _stamp(ns: int):
    from builtin_interfaces.msg import Time
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def test_mock_robot_and_node_with_their_defaults_plan_and_walk_together(tmp_path, ros_domain):
    domain = ros_domain()
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "OMP_NUM_THREADS": "1"}
    log = tmp_path / "node.mcap"
    cli = [sys.executable, "-m", "dcc_planner_ros.apps.cli"]
    mock = subprocess.Popen([*cli, "mock-robot"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = subprocess.Popen([*cli, "node", "--ros-args", "--params-file", str(CONFIG_DIR / "icub.yaml"),
                             "-p", f"node.log:={log}"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    client = rclpy.create_node("outside_client", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(client)
    arrived, plans, odom, states, status = {}, [], [], [], []
    reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    for topic, cls in OUTPUT_TOPICS.items():
        client.create_subscription(cls, topic, lambda m, t=topic: arrived.setdefault(t, time.monotonic()), reliable)
    client.create_subscription(OUTPUT_TOPICS["dcc_planner/joint_trajectory"], "dcc_planner/joint_trajectory",
                               lambda m: plans.append(time.monotonic()), reliable)
    client.create_subscription(OUTPUT_TOPICS["dcc_planner/status"], "dcc_planner/status",
                               lambda m: status.append(m.status[0]), reliable)
    client.create_subscription(Odometry, "odom", lambda m: odom.append(m), qos_profile_sensor_data)
    client.create_subscription(JointState, "joint_states", lambda m: states.append(m), qos_profile_sensor_data)
    goal_pub = client.create_publisher(PoseStamped, "goal_pose", 10)
    joints_pub = client.create_publisher(JointState, "joint_states", qos_profile_sensor_data)
    odom_pub = client.create_publisher(Odometry, "odom", qos_profile_sensor_data)

    def spin(seconds, until=lambda: False):
        t = time.monotonic()
        while time.monotonic() - t < seconds and not until():
            executor.spin_once(timeout_sec=0.05)

    def goal(frame="world", qw=1.0, qz=0.0):
        g = PoseStamped()
        g.header.frame_id = frame
        g.header.stamp = client.get_clock().now().to_msg()
        g.pose.position.x, g.pose.orientation.w, g.pose.orientation.z = GOAL_X, qw, qz
        return g

    try:
        # the node is up once it reports; the mock robot once it publishes its state
        spin(120, lambda: status and states and odom)
        assert status and states, "neither the node's status nor the mock robot's state arrived"
        goal_pub.publish(goal())
        sent = time.monotonic()
        x0 = odom[-1].pose.pose.position.x
        spin(180, lambda: len(arrived) == len(OUTPUT_TOPICS) and odom[-1].pose.pose.position.x - x0 > 0.05)
        assert plans, f"no plan in 180 s; node said: {status[-1].message if status else None}"
        assert set(arrived) == set(OUTPUT_TOPICS), f"missing: {sorted(set(OUTPUT_TOPICS) - set(arrived))}"
        moved = odom[-1].pose.pose.position.x - x0
        assert moved > 0.05, f"the mock robot moved {moved:.3f} m"
        # the first plan is a warm solve from the shipped plan ahead, not a cold start (its time is
        # measured, in the status and by `dcc-planner bench`, not asserted)
        first = next({kv.key: kv.value for kv in st.values} for st in status
                     if any(kv.key == "mode" and kv.value == "planning" for kv in st.values))
        assert first["attempts"].startswith("library ahead: Solve_Succeeded"), first["attempts"]
        assert int(first["iterations"]) < 100, first["iterations"]
        values = {kv.key: kv.value for kv in status[-1].values}
        print(f"first plan {plans[0] - sent:.2f} s after the goal (status: {values['first_plan_after_goal_s']} s)")

        # the bad-input list, each after the mock robot's newest valid message
        now = client.get_clock().now().nanoseconds
        good = copy.deepcopy(states[-1])
        nan = copy.deepcopy(good)
        nan.position = [math.nan] + list(good.position[1:])
        unknown = copy.deepcopy(good)
        unknown.name, unknown.position = list(good.name) + ["no_such_joint"], list(good.position) + [0.0]
        missing = copy.deepcopy(good)
        knee = list(good.name).index("l_knee")
        missing.name = [n for i, n in enumerate(good.name) if i != knee]
        missing.position = [v for i, v in enumerate(good.position) if i != knee]
        missing.velocity = [v for i, v in enumerate(good.velocity) if i != knee]
        stale = copy.deepcopy(good)
        stale.header.stamp = _stamp(now - 10_000_000_000)
        skewed = copy.deepcopy(odom[-1])
        skewed.header.stamp = _stamp(now)
        o = skewed.pose.pose.orientation
        o.w, o.x, o.y, o.z = 0.5 * o.w, 0.5 * o.x, 0.5 * o.y, 0.5 * o.z

        def backwards():
            """Stamped 0.1 s before the mock robot's newest state: fresh, but older than the last valid one."""
            msg = copy.deepcopy(states[-1])
            msg.header.stamp = _stamp(stamp_to_ns(msg.header.stamp) - 100_000_000)
            return msg
        n_plans = len(plans)
        bad = [(joints_pub, nan, "non-finite value"),
               (joints_pub, unknown, "names unknown joint(s) no_such_joint"),
               (joints_pub, missing, "lacks the planned joint(s) l_knee"),
               (joints_pub, stale, "s old (node.max_state_age"),
               (joints_pub, backwards, "time went backwards"),
               (odom_pub, skewed, "odom.pose.orientation has norm 0.5000"),
               (goal_pub, lambda: goal(frame="map"), "goal_pose is in frame 'map'"),
               (goal_pub, lambda: goal(qw=0.5), "goal_pose.orientation has norm 0.5000")]
        named = set()
        for pub, msg, reason in bad:
            # sent again until the status names it: the state subscriptions keep only their newest few
            # messages (sensor-data QoS), so one sent among the mock robot's may be dropped unseen
            for _ in range(20):
                pub.publish(msg() if callable(msg) else msg)
                seen = len(status)
                spin(1.0, lambda: any(reason in st.message for st in status[seen:]))
                if any(reason in st.message for st in status[seen:]):
                    named.add(reason)
                    break
        assert named == {reason for _, _, reason in bad}, f"never named: {[r for _, _, r in bad if r not in named]}"
        # a cycle ends within its budget (30 s of CPU time), with a plan, the previous one or standing
        spin(240, lambda: len(plans) >= n_plans + 2)
        assert len(plans) >= n_plans + 2, "planning stopped after the bad input"
    finally:
        node.send_signal(signal.SIGINT)
        out, _ = node.communicate(timeout=60)
        mock.send_signal(signal.SIGINT)
        mock.communicate(timeout=30)
        executor.shutdown()
        client.destroy_node()
        rclpy.shutdown(context=ctx)
    assert node.returncode == 0, out
    with AnyReader([Path(log)]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["goal_pose"] >= 3 and counts["dcc_planner/joint_trajectory"] >= 3
