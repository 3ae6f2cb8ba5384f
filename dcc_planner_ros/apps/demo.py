"""``dcc-planner demo`` (``make run``): the planner node and the mock robot as two processes over DDS.

The demo starts ``dcc-planner node`` (simulated time, logging to
``DIR/demo.mcap``) and ``dcc-planner mock-robot`` (lockstep: it advances the
simulation by one cycle per plan), sends the goal as RViz's goal tool sends it
(a PoseStamped in the world frame), prints each cycle (cycle, simulated time,
solve time, distance to goal), and stops when the goal is reached or at the
limits. It then stops both processes with SIGINT (the node finishes its log) and
writes ``summary.json`` (the walk's fields) and ``demo.png``. With ``--physics`` the mock
robot is the MuJoCo robot tracking the node's references with the whole-body QP (as ``sim``),
and summary.json's ``physics`` holds its figures (sim/physics_figures).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ..core.model.contact_state import feet_down, load_threshold, touchdowns
from ..core.planning.goal_monitor import GoalMonitor
from ..core.model.robot_model import STANDARD_GRAVITY

CHECKS = ("max_complementarity_residual", "max_com_consistency_error", "max_loaded_slip_speed_m_s",
          "max_contact_product_N_m")
from ..core.settings import load_settings


def private_domain() -> int:
    """A ROS domain for the demo's own processes, apart from a robot's usual domain 0 (100-179)."""
    return 100 + os.getpid() % 80


def _spawn(args: list[str], log: Path, domain: int) -> subprocess.Popen:
    # the demo's DDS traffic is in its own domain: the mock robot's state never reaches a real robot's
    # planner, nor a real robot's state this one
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1", "ROS_DOMAIN_ID": str(domain)}
    return subprocess.Popen([sys.executable, "-m", "dcc_planner_ros.apps.cli", *args], stdout=open(log, "w"),
                            stderr=subprocess.STDOUT, env=env)


def _stop(proc: subprocess.Popen, timeout: float = 60.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            return proc.wait()
    return proc.returncode


def run_demo(goal: tuple[float, float, float], out: Path, params: Path, time_limit_s: float = 900.0,
             max_cycles: int = 100, progress=print, physics: bool = False, real_time: bool = False,
             domain_id: int | None = None) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from msg_conversion.plan import yaw_quaternion
    from msg_conversion.state import stamp_to_ns

    domain = private_domain() if domain_id is None else domain_id
    settings = load_settings(params)
    feet, mass = _feet_and_mass(settings)     # before the processes start: nothing to stop if it fails
    threshold = load_threshold(mass)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "demo.mcap"
    if real_time and physics:
        raise ValueError("demo: the mock robot with physics runs in lockstep; --real-time is the kinematic one's")
    node = _spawn(["node", "--ros-args", "--params-file", str(params), "-p", f"use_sim_time:={str(not real_time).lower()}",
                   "-p", f"node.log:={log}"], out / "node.txt", domain)
    physics_file = out / "physics.json"
    physics_file.unlink(missing_ok=True)
    mock = _spawn(["mock-robot", "--ros-args", "-p", f"robot_params:={params}", "-p",
                   "lockstep:=0.0" if real_time else "lockstep:=0.2",
                   *(["-p", "physics:=true", "-p", f"physics_summary:={physics_file}"] if physics else [])],
                  out / "mock.txt", domain)
    rclpy.init(domain_id=domain)
    demo = rclpy.create_node("dcc_planner_demo")
    reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    from nav_msgs.msg import Path as PathMsg
    status, points, forces, coms, received = [], {}, {}, {}, {}

    def on_points(m):
        points[stamp_to_ns(m.header.stamp)] = m
        received[stamp_to_ns(m.header.stamp)] = time.time_ns()    # the robot's clock: the wall clock
    demo.create_subscription(DiagnosticArray, "dcc_planner/status", status.append, reliable)
    demo.create_subscription(MultiDOFJointTrajectory, "dcc_planner/contact_points", on_points, reliable)
    demo.create_subscription(Float64MultiArray, "dcc_planner/contact_forces",
                             lambda m: forces.__setitem__(len(forces), m), reliable)
    demo.create_subscription(PathMsg, "dcc_planner/com_trajectory",
                             lambda m: coms.__setitem__(stamp_to_ns(m.header.stamp), m), reliable)
    goal_pub = demo.create_publisher(PoseStamped, "goal_pose", 10)
    x, y, yaw = goal
    rows, seen = [], 0
    monitor = GoalMonitor(settings.walk)
    t0 = time.monotonic()
    last_goal, goal_sent = -1.0, None
    progress(f"demo: planner and mock {settings.robot.name} over DDS on this machine, in ROS domain {domain} "
             f"(--domain-id), goal ({x}, {y}, yaw {yaw}); the first plan from a "
             "shipped plan, or else a cold start")
    try:
        while time.monotonic() - t0 < time_limit_s and len(rows) < max_cycles:
            rclpy.spin_once(demo, timeout_sec=0.2)
            if node.poll() is not None or mock.poll() is not None:
                progress(f"demo: a process ended early (node {node.poll()}, mock {mock.poll()}); see {out}")
                break
            values = {kv.key: kv.value for kv in status[-1].status[0].values} if status else {}
            if "goal_pose" in (status[-1].status[0].message if status else "goal_pose") and \
                    time.monotonic() - last_goal > 1.0:
                g = PoseStamped()           # as RViz's 2D goal tool: a pose in the fixed frame
                g.header.frame_id = settings.node.world_frame
                g.header.stamp = demo.get_clock().now().to_msg()
                g.pose.position.x, g.pose.position.y = float(x), float(y)
                g.pose.orientation = yaw_quaternion(yaw)
                goal_pub.publish(g)
                last_goal = time.monotonic()
                goal_sent = goal_sent or time.monotonic()
            cycles = int(values.get("cycles", 0))
            if cycles > seen and "solve_time_s" in values:
                seen = cycles
                row = {k: values.get(k) for k in ("mode", "status", "solve_time_s", "iterations",
                                                    "distance_to_goal_m", "yaw_error_rad", *CHECKS)}
                rows.append(row)
                d, e = float(row["distance_to_goal_m"]), float(row["yaw_error_rad"])
                clock_s = time.monotonic() - (goal_sent or t0) if real_time else 0.2 * cycles
                progress(f"cycle {cycles:3d}  t {clock_s:5.1f} s  solve {float(row['solve_time_s']):6.2f} s  "
                         f"it {row['iterations']:>4}  {row['mode']:13s} distance to goal {d:.3f} m  "
                         f"yaw error {e:.3f} rad")
                if monitor.update(d, e, _both_feet_down(points, forces, feet, threshold)):
                    break
        wall_to_goal = time.monotonic() - goal_sent if monitor.reached and goal_sent else None
    finally:
        demo.destroy_node()
        rclpy.shutdown()
        node_rc, mock_rc = _stop(node), _stop(mock)
    summary = _summary(settings, goal, out, rows, points, forces, coms, monitor.reached, node_rc, mock_rc, feet,
                       mass, received if real_time else None, wall_to_goal if real_time else None)
    if physics:
        # the mock robot's figures in MuJoCo (sim/physics_figures), written as it stopped
        summary["physics"] = json.loads(physics_file.read_text()) if physics_file.exists() else None
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _feet_and_mass(settings) -> tuple[dict, float]:
    """The contact-point indices of each foot, and the robot's mass [kg]."""
    from ..core.model.robot_model import RobotModel
    robot = RobotModel(settings.robot)
    feet = {foot: [i for i, cp in enumerate(robot.contact_points) if cp.foot == foot] for foot in ("left", "right")}
    return feet, robot.mass


def _both_feet_down(points, forces, feet, threshold) -> bool:
    """In the newest plan received, at its first knot, each foot bears load with its points down (walk's
    both_feet_down). The first knot is the state the node planned from, a cycle behind the walk's check,
    and the forces message carries no stamp, so it is the newest received."""
    from msg_conversion.plan import contact_points_to_arrays, forces_from_message
    if not points or not forces:
        return False
    P = contact_points_to_arrays(points[max(points)])[1][0].T           # (3, nc)
    F = forces_from_message(forces[len(forces) - 1])[0].T
    return feet_down(P, F, feet, threshold)


def _summary(settings, goal, out, rows, points, forces, coms, reached, node_rc, mock_rc, feet, mass,
             received: dict | None = None, wall_to_goal: float | None = None) -> dict:
    """summary.json and demo.png from the messages the demo received; `feet` and `mass` from
    _feet_and_mass. In real time, `received` holds when each plan (by its stamp) arrived: its age
    then, the intervals between plans and the time past each plan's horizon before the next arrived
    (core.real_time's figures, as the mock robot saw them over DDS)."""
    from msg_conversion.plan import contact_points_to_arrays, forces_from_message

    from .walk import plot_run
    threshold = load_threshold(mass)
    stamps = sorted(points)
    n = min(len(stamps), len(forces))
    t = np.array([(s - stamps[0]) * 1e-9 for s in stamps[:n]])
    P = np.array([contact_points_to_arrays(points[s])[1][0].T for s in stamps[:n]])           # (T, 3, nc)
    F = np.array([forces_from_message(forces[k])[0].T for k in range(n)])
    solve = np.array([float(r["solve_time_s"]) for r in rows]) if rows else np.array([np.nan])
    advance = settings.walk.advance_knots * settings.horizon.dt
    summary = {
        "robot": settings.robot.name, "complementarity": settings.contact.normal, "planar": settings.contact.planar,
        "goal": {"x": goal[0], "y": goal[1], "yaw": goal[2]}, "reached": reached,
        "final_goal_error_m": float(rows[-1]["distance_to_goal_m"]) if rows else None,
        "final_yaw_error_rad": float(rows[-1]["yaw_error_rad"]) if rows else None,
        "sim_time_s": len(rows) * advance, "cycles": len(rows), "advance_s": advance,
        "solve_time_s": {"median": float(np.median(solve)), "p95": float(np.percentile(solve, 95)),
                         "max": float(np.max(solve))},
        "real_time_factor": float(np.median(solve)) / advance,
        "iterations_median": float(np.median([int(r["iterations"]) for r in rows])) if rows else None,
        "failed_solves": sum(r["mode"] != "planning" for r in rows),
        "touchdowns": touchdowns(t, P, F, feet, threshold) if n else [],
        # the node's checks of its converged plans, at every knot (planning_core.check_values)
        **{k: max((float(r[k]) for r in rows if r["mode"] == "planning" and r.get(k) is not None),
                  default=None) for k in CHECKS},
        "log": str(out / "demo.mcap"), "node_exit_code": node_rc, "mock_robot_exit_code": mock_rc,
    }
    if received is not None:
        from ..core.planning.real_time import RealTimeRecord
        timing = RealTimeRecord(wall_time_to_goal_s=wall_to_goal)
        horizon = settings.horizon.knots * settings.horizon.dt
        order = sorted(received)
        for i, stamp in enumerate(order):
            timing.add(float("nan"), (received[stamp] - stamp) * 1e-9, (received[stamp] - order[0]) * 1e-9)
            if i + 1 < len(order):
                ends, arrives = (stamp + horizon * 1e9), received[order[i + 1]]
                timing.without_plan_s += max(0.0, (arrives - max(ends, received[stamp])) * 1e-9)
        summary.update(timing.summary())
        summary.pop("cycle_wall_time_s")
        summary["sim_time_s"] = (max(received.values()) - order[0]) * 1e-9 if order else 0.0
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    if n:
        com = np.array([[coms[s].poses[0].pose.position.x, coms[s].poses[0].pose.position.y,
                         coms[s].poses[0].pose.position.z] if s in coms else [np.nan] * 3 for s in stamps[:n]])
        plot_run(t, P, F, com, feet, mass * STANDARD_GRAVITY, summary, out / "demo.png",
                 settings.targets.com_speed)
    return summary
