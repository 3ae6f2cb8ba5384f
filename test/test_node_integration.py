"""Launch-free integration: planner node, mock robot and a probe in one process over real DDS.

One session per module (an isolated DDS domain): a goal is sent as RViz's goal
tool sends it, the mock robot follows the plans in lockstep, and the probe
records every output topic. The tests then check the walk (the robot moves
towards the goal, a foot steps), each topic's type and content, and the MCAP
log read back by rosbags and by the mcap reader.
"""

import math
import os
import threading
import time

import numpy as np
import pytest

import rclpy  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402

from dcc_planner_ros.ros.mock_robot import MockRobot  # noqa: E402
from dcc_planner_ros.ros.node import PlannerNode
from dcc_planner_ros.ros.node_topics import OUTPUT_TOPICS  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from msg_conversion.plan import contact_points_to_arrays, forces_from_message  # noqa: E402
from msg_conversion.state import stamp_to_ns  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

GOAL = (1.0, 0.0, 0.0)
CYCLES = 12


@pytest.fixture(scope="module")
def session(tmp_path_factory, ros_domain):
    os.environ["OMP_NUM_THREADS"] = "1"
    log = tmp_path_factory.mktemp("node") / "node.mcap"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain())
    planner = PlannerNode(context=ctx, parameter_overrides=[Parameter("use_sim_time", value=True),
                                                            Parameter("node.log", value=str(log))])
    mock = MockRobot(context=ctx, parameter_overrides=[Parameter("lockstep", value=0.2)])
    probe = rclpy.create_node("probe", context=ctx)
    received = {topic: [] for topic in OUTPUT_TOPICS}
    states = {"joint_states": [], "odom": []}
    reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    for topic, cls in OUTPUT_TOPICS.items():
        probe.create_subscription(cls, topic, lambda m, t=topic: received[t].append(m), reliable)
    probe.create_subscription(JointState, "joint_states", lambda m: states["joint_states"].append(m),
                              qos_profile_sensor_data)
    probe.create_subscription(Odometry, "odom", lambda m: states["odom"].append(m), qos_profile_sensor_data)
    goal_pub = probe.create_publisher(PoseStamped, "goal_pose", 10)
    executor = MultiThreadedExecutor(num_threads=3, context=ctx)
    for n in (planner, mock, probe):
        executor.add_node(n)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    t0 = time.monotonic()
    x, y, yaw = GOAL
    while planner.cycles < CYCLES and time.monotonic() - t0 < 400:
        if planner.goal is None:      # RViz's goal tool: a PoseStamped in the fixed frame
            g = PoseStamped()
            g.header.frame_id = "world"
            g.header.stamp = probe.get_clock().now().to_msg()
            g.pose.position.x, g.pose.position.y = x, y
            g.pose.orientation.z, g.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            goal_pub.publish(g)
        time.sleep(0.5)
    time.sleep(1.0)                    # the last plan's messages reach the probe
    planner.close()
    data = {"received": received, "states": states, "planner": planner, "mock": mock, "log": log,
            "wall_s": time.monotonic() - t0}
    executor.shutdown()
    for n in (planner, mock, probe):
        n.destroy_node()
    rclpy.shutdown(context=ctx)
    return data


def test_the_planner_plans_every_cycle_and_the_mock_robot_walks_towards_the_goal(session):
    planner, mock = session["planner"], session["mock"]
    assert planner.cycles >= CYCLES, f"{planner.cycles} cycles in {session['wall_s']:.0f} s: {planner.state}"
    status = [m.status[0] for m in session["received"]["dcc_planner/status"]]
    values = [{kv.key: kv.value for kv in s.values} for s in status]
    planned = [v for v in values if v.get("mode") == "planning"]
    assert planned and all(v["success"] == "True" for v in planned[-3:])
    odom = session["states"]["odom"]
    x0, x1 = odom[0].pose.pose.position.x, odom[-1].pose.pose.position.x
    d0 = float(values[0].get("distance_to_goal_m", planned[0]["distance_to_goal_m"]))
    d1 = float(planned[-1]["distance_to_goal_m"])
    assert x1 - x0 > 0.02, f"the base moved {x1 - x0:.3f} m towards the goal"
    assert d0 - d1 > 0.08, f"distance to goal {d0:.3f} -> {d1:.3f} m"
    # the simulated clock advanced in lockstep with the plans
    assert mock.t_ns * 1e-9 >= 1.0 + 0.2 * (CYCLES - 1) - 1e-9


def test_a_foot_steps_forward_in_the_executed_references(session):
    """Knot 0 of each plan is the state now: a foot goes up unloaded and comes down ahead, loaded."""
    msgs = session["received"]["dcc_planner/contact_points"]
    forces = [forces_from_message(m)[0] for m in session["received"]["dcc_planner/contact_forces"]]
    names, _, _ = contact_points_to_arrays(msgs[0])
    now = np.array([contact_points_to_arrays(m)[1][0] for m in msgs])           # (cycles, nc, 3)
    n = min(len(now), len(forces))
    stepped = False
    for foot in ("left", "right"):
        idx = [i for i, nm in enumerate(names) if nm.startswith(foot)]
        z = now[:n, idx, 2].max(axis=1)
        load = np.array([forces[k][idx, 2].sum() for k in range(n)])
        lifted = np.flatnonzero((z > 0.005) & (load < 1.0))
        if lifted.size:
            after = [k for k in range(lifted[0], n) if z[k] < 1e-3 and load[k] > 10.0]
            if after:
                dx = now[after[0], idx, 0].mean() - now[0, idx, 0].mean()
                stepped = stepped or dx > 0.05
    assert stepped, "no foot lifted, moved forward and landed"


def test_every_output_topic_has_its_type_and_consistent_content(session):
    received, planner = session["received"], session["planner"]
    cfg = planner.settings
    N = cfg.horizon.knots
    state_stamps = {stamp_to_ns(m.header.stamp) for m in session["states"]["joint_states"]}
    for topic, cls in OUTPUT_TOPICS.items():
        assert received[topic], f"nothing on {topic}"
        assert all(isinstance(m, cls) for m in received[topic])
    for m in received["dcc_planner/joint_trajectory"]:
        assert list(m.joint_names) == list(cfg.robot.joints) and len(m.points) == N + 1
        assert m.header.frame_id == "world" and stamp_to_ns(m.header.stamp) in state_stamps
        assert all(np.isfinite(p.positions).all() and np.isfinite(p.velocities).all() for p in m.points)
        assert m.points[0].time_from_start.sec == 0 and m.points[0].time_from_start.nanosec == 0
    for m in received["dcc_planner/joint_velocity_command"]:
        assert len(m.data) == len(cfg.robot.joints) and np.isfinite(m.data).all()
    for m in received["dcc_planner/contact_points"]:
        assert len(m.joint_names) == 8 and len(m.points) == N + 1 and m.header.frame_id == "world"
    for m in received["dcc_planner/contact_forces"]:
        assert [d.label for d in m.layout.dim] == ["knot", "contact", "axis"]
        assert [d.size for d in m.layout.dim] == [N + 1, 8, 3] and np.isfinite(m.data).all()
    for foot in ("left", "right"):
        for m in received[f"dcc_planner/{foot}_foot_wrench"]:
            assert m.header.frame_id == getattr(cfg.robot, f"{foot}_foot_frame")
            assert np.isfinite([m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]).all()
    for m in received["dcc_planner/com_trajectory"]:
        assert len(m.poses) == N + 1 and m.header.frame_id == "world"
        assert stamp_to_ns(m.poses[-1].header.stamp) - stamp_to_ns(m.header.stamp) == round(N * cfg.horizon.dt * 1e9)
    for m in received["dcc_planner/footsteps"]:
        assert m.header.frame_id == "world"
    assert any(len(m.poses) for m in received["dcc_planner/footsteps"]), "a touchdown was planned"
    for m in received["dcc_planner/markers"]:
        namespaces = {mk.ns for mk in m.markers}
        assert {"contact_points", "contact_forces"} <= namespaces
    for m in received["dcc_planner/base_trajectory"]:
        assert list(m.joint_names) == ["base"] and len(m.points) == N + 1


def test_the_first_plan_balances_gravity_and_the_com_matches_the_joints(session):
    """At the standing start the forces hold the weight; the CoM path starts at the joints' CoM."""
    planner = session["planner"]
    core = planner.core
    m_g = core.problem.robot.mass * 9.81
    f0 = forces_from_message(session["received"]["dcc_planner/contact_forces"][0])[0]
    assert f0[:, 2].sum() == pytest.approx(m_g, rel=1e-3)
    assert np.abs(f0[:, :2].sum(axis=0)).max() < 1e-3 * m_g
    js = session["received"]["dcc_planner/joint_trajectory"][0]
    com = session["received"]["dcc_planner/com_trajectory"][0].poses[0].pose.position
    base = session["received"]["dcc_planner/base_trajectory"][0].points[0].transforms[0]
    robot = core.problem.robot
    q = robot.pin_configuration([base.translation.x, base.translation.y, base.translation.z],
                                [base.rotation.w, base.rotation.x, base.rotation.y, base.rotation.z],
                                np.array(js.points[0].positions))
    assert np.abs(robot.com(q) - [com.x, com.y, com.z]).max() < 1e-4


def test_the_node_log_reads_back_in_rosbags_and_in_the_indexed_mcap_reader(session):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path, received, planner = session["log"], session["received"], session["planner"]
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if c.topic == "dcc_planner/joint_trajectory"]
        last = None
        for c, _, raw in reader.messages(connections=conns):
            last = reader.deserialize(raw, c.msgtype)
    plans = len(received["dcc_planner/joint_trajectory"])
    assert counts["dcc_planner/joint_trajectory"] == plans == planner.cycles
    assert list(last.joint_names) == list(planner.settings.robot.joints)
    assert counts["joint_states"] >= 1 and counts["goal_pose"] >= 1
    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        assert summary.chunk_indexes and summary.statistics.message_count == sum(counts.values())
        by_topic = {}
        for _, channel, _ in r.iter_messages(topics=["dcc_planner/contact_forces"]):
            by_topic[channel.topic] = by_topic.get(channel.topic, 0) + 1
        meta = {m.name: m.metadata for m in r.iter_metadata()}
        assert "rosbag2" in meta and "serialized_metadata" in meta["rosbag2"]
        channels = {c.topic: c for c in summary.channels.values()}
    assert by_topic["dcc_planner/contact_forces"] == plans
    assert channels["joint_states"].metadata["topic_type_hash"].startswith("RIHS01_")
    assert "best_effort" in channels["joint_states"].metadata["offered_qos_profiles"]
    assert "reliable" in channels["dcc_planner/joint_trajectory"].metadata["offered_qos_profiles"]
