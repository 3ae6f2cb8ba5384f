"""Bad input and overload over real DDS: each bad message named in dcc_planner/status and dropped, the
last valid state kept, the node planning on; state at 1 kHz during a solve with bounded memory and
queues; every published number finite; every message the node took in its log."""

import math
import resource
import threading
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState

from dcc_planner_ros.ros.node import PlannerNode
from dcc_planner_ros.ros.node_topics import OUTPUT_TOPICS
from dcc_planner_ros.core.model.robot_model import RobotModel
from dcc_planner_ros.core.settings import Settings
from msg_conversion.state import BaseSample, fill_joint_state, fill_odometry, stamp_to_ns


def _numbers(msg):
    """Every float of a message, recursively."""
    out = []
    for name in msg.get_fields_and_field_types():
        v = getattr(msg, name)
        if hasattr(v, "get_fields_and_field_types"):
            out += _numbers(v)
        elif isinstance(v, float):
            out.append(v)
        elif isinstance(v, (list, tuple)) and v and hasattr(v[0], "get_fields_and_field_types"):
            for x in v:
                out += _numbers(x)
        elif hasattr(v, "__len__") and not isinstance(v, (str, bytes)) and len(v) and isinstance(v[0], float):
            out += list(v)
    return out


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


@pytest.mark.alone      # how much of a 1 kHz state stream the node takes in: not beside another test
def test_bad_input_is_named_and_dropped_and_overload_stays_bounded(tmp_path, ros_domain):
    log = tmp_path / "faults.mcap"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain())
    planner = PlannerNode(context=ctx, parameter_overrides=[Parameter("node.log", value=str(log)),
                                                            Parameter("node.status_period", value=0.2),
                                                            Parameter("solver.warm_max_cpu_time", value=3.0)])
    probe = rclpy.create_node("probe", context=ctx)
    statuses, outputs = [], {t: [] for t in OUTPUT_TOPICS}
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    for topic, cls in OUTPUT_TOPICS.items():
        probe.create_subscription(cls, topic, lambda m, t=topic: outputs[t].append(m), reliable)
    js_pub = probe.create_publisher(JointState, "joint_states", qos_profile_sensor_data)
    odom_pub = probe.create_publisher(Odometry, "odom", qos_profile_sensor_data)
    goal_pub = probe.create_publisher(PoseStamped, "goal_pose", 10)
    executor = MultiThreadedExecutor(num_threads=3, context=ctx)
    executor.add_node(planner)
    executor.add_node(probe)
    threading.Thread(target=executor.spin, daemon=True).start()

    robot = RobotModel(Settings().robot)
    p_B, rho, s = robot.planner_state(robot.standing_configuration())
    names = robot.joint_names
    rate = {"hz": 1000.0, "paused": False, "spin": 0.0}
    published = {"joint_states": 0, "odom": 0}
    last_stamp = {"ns": 0}
    stop = threading.Event()

    def state_now(stamp, spin=0.0):
        js, od = JointState(), Odometry()
        fill_joint_state(js, names, s, np.zeros(len(names)), stamp)
        fill_odometry(od, BaseSample(np.array(p_B), np.array(rho), np.zeros(3), np.array([0.0, 0.0, spin]), "world",
                                     "root_link", stamp))
        return js, od

    def publish_states():
        while not stop.is_set():
            if rate["paused"]:
                time.sleep(0.01)
                continue
            stamp = probe.get_clock().now().nanoseconds
            js, od = state_now(stamp, spin=rate["spin"])
            js_pub.publish(js)
            odom_pub.publish(od)
            published["joint_states"] += 1
            published["odom"] += 1
            last_stamp["ns"] = stamp
            time.sleep(1.0 / rate["hz"])

    def goal(frame="world", qw=1.0):
        g = PoseStamped()
        g.header.frame_id = frame
        g.pose.position.x, g.pose.orientation.w = 1.0, qw
        return g

    threading.Thread(target=publish_states, daemon=True).start()
    t0 = time.monotonic()
    while planner.goal is None and time.monotonic() - t0 < 30:
        goal_pub.publish(goal())
        time.sleep(0.2)
    while planner.state != "planning" and time.monotonic() - t0 < 60:   # the first solve has begun
        time.sleep(0.05)
    valid_goal = planner.goal
    rss0, max_pending = _rss_mb(), 0
    # bad messages, one kind each, while the 1 kHz state goes on and the solve runs
    def clock():
        return probe.get_clock().now().nanoseconds

    def nan_position():
        js, _ = state_now(clock())
        js.position[3] = math.nan
        return js

    def unknown_joint():
        js, _ = state_now(clock())
        js.name[0] = "tail_joint"
        return js

    def duplicated():
        js, _ = state_now(clock())
        js.name[1] = js.name[0]
        return js

    def short_arrays():
        js, _ = state_now(clock())
        js.position = js.position[:-2]
        return js

    def stale():
        return state_now(clock() - 5 * 10**9)[0]

    def backwards():               # fresh enough, but before the last valid one
        return state_now(clock() - 300_000_000)[0]

    def missing():
        js, _ = state_now(clock())
        js.name, js.position, js.velocity = js.name[1:], js.position[1:], js.velocity[1:]
        return js

    def bad_quaternion():
        _, od = state_now(clock())
        od.pose.pose.orientation.w = 1.5
        return od

    bad_js = [(nan_position, "non-finite"), (unknown_joint, "unknown joint"), (duplicated, "more than once"),
              (short_arrays, "positions"), (stale, "s old"), (backwards, "time went backwards"),
              (missing, "lacks the planned joint")]
    bad_odom = [(bad_quaternion, "not a unit quaternion")]
    # sensor-data QoS is best effort (depth 5) and the 1 kHz state goes on: a single bad message may be
    # overwritten before the executor takes it, so each kind is sent until the status names it (10 s at most)
    def named(words):
        return any(words in m.status[0].message for m in list(outputs["dcc_planner/status"]))

    solving = []                   # whether a solve was under way, sampled through the load
    for pub, kinds in ((js_pub, bad_js), (odom_pub, bad_odom)):
        for make, words in kinds:
            t_kind = time.monotonic()
            while not named(words) and time.monotonic() - t_kind < 10.0:
                pub.publish(make())
                solving.append(planner.solving)
                time.sleep(0.1)
    goal_pub.publish(goal(frame="map"))
    time.sleep(0.3)
    t_load = time.monotonic()
    while time.monotonic() - t_load < 6.0:
        max_pending = max(max_pending, planner.log.pending())
        solving.append(planner.solving)
        time.sleep(0.01)
    rss1 = _rss_mb()
    rate["paused"] = True          # the load stops: from then on the kept state is the newest one sent, not
    time.sleep(0.05)               # one queued behind it. The burst's last message itself may be lost (best
    t_pause = time.monotonic()     # effort) or be rightly rejected as stale (the executor waited on a warm
    while planner.joints.stamp_ns != last_stamp["ns"] and time.monotonic() - t_pause < 5.0:
        stamp = probe.get_clock().now().nanoseconds   # cycle's Python work past node.max_state_age), so
        js, od = state_now(stamp)                     # one fresh state goes every 0.25 s
        js_pub.publish(js)
        odom_pub.publish(od)
        last_stamp["ns"] = stamp
        for _ in range(5):
            if planner.joints.stamp_ns == stamp:
                break
            time.sleep(0.05)
    newest_kept = planner.joints.stamp_ns == last_stamp["ns"]
    rate["paused"] = False
    # the first plan comes from a shipped plan within a second; the warm cycles after it take seconds each
    during_solve = sum(solving) >= 0.5 * len(solving)
    rate["hz"] = 100.0
    # each phase has its own deadline: the cold solve took 185 s (1119 iterations) on a loaded machine
    # sharing its 2 cores with three walks, where 60-130 s is usual
    while planner.cycles < 1 and time.monotonic() - t0 < 480:
        time.sleep(0.1)
    # a failed solve: a base spinning at 20 rad/s (valid, finite, but beyond eq. 56's bound)
    rate["spin"] = 20.0            # fresh states of the spinning base until a cycle has planned from one
    t_phase = time.monotonic()
    while planner.last_cycle.get("success", True) and time.monotonic() - t_phase < 180:
        time.sleep(0.1)
    failed_cycle = dict(planner.last_cycle)
    rate["spin"] = 0.0
    target = planner.cycles + 2
    t_phase = time.monotonic()
    while planner.cycles < target and time.monotonic() - t_phase < 180:
        time.sleep(0.1)
    stop.set()
    time.sleep(1.0)
    cycles, received = planner.cycles, dict(planner.received)
    planner.close()
    executor.shutdown()
    planner.destroy_node()
    probe.destroy_node()
    rclpy.shutdown(context=ctx)

    texts = " | ".join(m.status[0].message for m in outputs["dcc_planner/status"])
    rejected = sorted({kind for m in outputs["dcc_planner/status"] if "rejected input: " in m.status[0].message
                       for kind in m.status[0].message.split("rejected input: ")[-1].split("; ")})
    for _, words in bad_js + bad_odom:
        assert words in texts, f"'{words}' not reported in status, which named: {rejected}"
    assert "goal_pose is in frame 'map'" in texts
    assert planner.goal == valid_goal, "the bad goal was dropped, the valid one kept"
    # the previous plan shifted by the time elapsed while it lasts; here the clock is the wall's and a
    # cycle takes longer than the 2 s horizon, so the plan may be used up: then the standing reference
    assert failed_cycle.get("success") is False, failed_cycle
    # the expected mode from what was published: each cycle's references are stamped with the state it
    # planned from, and its status says whether its solve converged
    converged = {}
    for m in outputs["dcc_planner/status"]:
        values = {kv.key: kv.value for kv in m.status[0].values}
        if "state_stamp_ns" in values:
            converged[int(values["state_stamp_ns"])] = values["success"] == "True"
    plans = {stamp_to_ns(m.header.stamp): m for m in outputs["dcc_planner/joint_trajectory"]}
    failed = failed_cycle["state_stamp_ns"]
    last_ok = max(t for t, ok in converged.items() if ok and t < failed)
    knots = round((failed - last_ok) * 1e-9 / planner.settings.horizon.dt)
    expected = "previous-plan" if knots < planner.settings.horizon.knots else "standing"
    assert failed_cycle.get("mode") == expected, (failed_cycle, knots)
    assert f"{expected}: " in texts, "the failed solve is flagged in the status"
    published_plan = plans[failed].points
    if expected == "previous-plan":   # the last converged plan, from the knot the robot has reached
        assert np.allclose(published_plan[0].positions, plans[last_ok].points[knots].positions)
    else:                             # the standing reference: at rest
        assert max(abs(v) for pt in published_plan for v in pt.velocities) == 0.0
    assert cycles >= 4, f"the node kept planning ({cycles} cycles)"
    # overload: the state at 1 kHz during the solve, only the newest kept, memory and queues bounded
    assert during_solve, f"the load ran while no solve was under way ({sum(solving)} of {len(solving)} samples)"
    assert newest_kept, "the kept state is the newest one sent"
    assert received["joint_states"] > 0.5 * published["joint_states"]
    assert rss1 - rss0 < 50.0, f"memory grew {rss1 - rss0:.1f} MB"
    assert max_pending < 5000, f"log queue reached {max_pending}"
    # no NaN ever published
    for topic, msgs in outputs.items():
        for m in msgs:
            assert all(math.isfinite(x) for x in _numbers(m)), topic
    # every message the node took is in its log
    with AnyReader([log]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["joint_states"] == received["joint_states"] and counts["odom"] == received["odom"]
    assert counts["goal_pose"] == received["goal_pose"]
