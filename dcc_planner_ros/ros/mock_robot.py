"""``dcc-planner mock-robot``: a state publisher that follows the planner's references kinematically.

It starts standing (the same computed standing configuration as the planner),
integrates the joint velocities of ``dcc_planner/joint_trajectory`` and the base
twist of ``dcc_planner/base_trajectory`` (piecewise constant over each plan
interval) with walk's kinematic robot (core.kinematic_robot, the plan's forward
Euler, eqs. 41-43), and publishes JointState and Odometry at ``rate`` Hz.

With ``lockstep`` > 0 it is its own clock (``/clock``; run the planner with
``use_sim_time``): it advances simulated time by ``lockstep`` seconds each time a
plan for its current state arrives, then publishes that state and waits, the way
a simulator runs in lockstep with a slow controller. With ``lockstep`` = 0 it runs
in real time and holds still once the newest plan's horizon is used up.

With ``physics`` (lockstep only) the robot is instead the MuJoCo robot of ``dcc-planner sim``
(sim/closed_loop.SimulatedRobot): the whole-body QP controller tracks the plan read back from
the node's messages (joint, base and CoM trajectories, contact points, forces and centroidal
momentum; msg_conversion.plan_from_messages) at 1 kHz, and the state published is the simulated
one. At shutdown it writes the physics figures (sim/physics_figures) to ``physics_summary``.
"""

from __future__ import annotations

import sys
import threading

import numpy as np
import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from msg_conversion.plan import base_trajectory_to_arrays, joint_trajectory_to_arrays, plan_from_messages
from msg_conversion.state import BaseSample, fill_joint_state, fill_odometry, stamp_to_ns

from ..core.model.kinematic_robot import KinematicRobot
from ..core.model.robot_model import RobotModel
from ..core.settings import Settings
from .entry_point import shut_down

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class KinematicState(KinematicRobot):
    """The kinematic robot (core.kinematic_robot, as walk's) standing, and the velocities applied."""

    def __init__(self, robot: RobotModel):
        super().__init__(*robot.planner_state(robot.standing_configuration()))
        self.v_B, self.omega, self.s_dot = np.zeros(3), np.zeros(3), np.zeros(robot.n_joints)

    def advance(self, h: float) -> None:
        """h seconds under the velocities applied (the base twist in the base frame)."""
        self.step_twist(h, self.v_B, self.omega, self.s_dot)


class Plan:
    """The newest references: joint and base velocities per interval, from the plan's stamp."""

    def __init__(self):
        self.joints = None      # (names, t, positions, velocities, stamp)
        self.base = None        # (t, positions, quaternions, linear, angular, stamp)

    def velocities_at(self, t_ns: int, joint_order: list[str]):
        """(s_dot, v_B, omega) at a time, or None outside the horizon or before both parts arrived."""
        if self.joints is None or self.base is None or self.joints[4] != self.base[5]:
            return None
        names, t, _, vel, stamp = self.joints
        dt = (t_ns - stamp) * 1e-9
        if dt < -1e-9 or dt >= t[-1] or len(t) < 2:
            return None
        k = min(int(np.floor(dt / (t[1] - t[0]) + 1e-9)), len(t) - 2)
        index = [names.index(j) for j in joint_order]
        _, _, _, lin, ang, _ = self.base
        return vel[k][index], lin[k], ang[k]


class MockRobot(Node):
    """Publishes the state of a kinematic robot that follows the planner's references."""

    def __init__(self, **kwargs):
        super().__init__("mock_robot", allow_undeclared_parameters=True,
                         automatically_declare_parameters_from_overrides=False, **kwargs)
        self.declare_parameter("rate", 100.0, ParameterDescriptor(description="state publishing rate [Hz]"))
        self.declare_parameter("lockstep", 0.0, ParameterDescriptor(
            description="simulated seconds advanced per plan received, publishing /clock (run the node with "
                        "use_sim_time:=true); 0: real time, stamped with the wall clock, as the node's default [s]"))
        self.declare_parameter("robot_params", "", ParameterDescriptor(
            description="params file of the planner (its robot.* parameters); empty: the iCub defaults"))
        self.declare_parameter("physics", False, ParameterDescriptor(
            description="track the references with the whole-body QP controller in MuJoCo (as dcc-planner sim) "
                        "instead of integrating them kinematically; needs lockstep > 0"))
        self.declare_parameter("physics_summary", "", ParameterDescriptor(
            description="with physics: a JSON file written at shutdown with the physics figures (fell, "
                        "lowest base height, stance slip, tracking errors); empty: none"))
        path = self.get_parameter("robot_params").value
        self.settings = _settings_from_file(path) if path else Settings()
        self.robot = RobotModel(self.settings.robot)
        self.state = KinematicState(self.robot)
        self.plan = Plan()
        self.rate = float(self.get_parameter("rate").value)
        self.lockstep = float(self.get_parameter("lockstep").value)
        self.t_ns = 0 if self.lockstep > 0 else self.get_clock().now().nanoseconds
        self.physics = None
        if bool(self.get_parameter("physics").value):
            if self.lockstep <= 0:
                raise ValueError("mock robot: physics needs lockstep > 0 (the simulation waits for each plan)")
            from ..sim.closed_loop import SimulatedRobot
            self.physics = SimulatedRobot(self.robot, self.settings.horizon.dt)
            self.messages: dict = {}        # the newest message of each plan topic since the last window
            self._fell_said = False
        self._lock = threading.Lock()
        self.js_pub = self.create_publisher(JointState, "joint_states", qos_profile_sensor_data)
        self.odom_pub = self.create_publisher(Odometry, "odom", qos_profile_sensor_data)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if self.lockstep > 0 else None
        for part, cls, convert in (("joints", JointTrajectory, joint_trajectory_to_arrays),
                                   ("base", MultiDOFJointTrajectory, base_trajectory_to_arrays)):
            topic = "joint_trajectory" if part == "joints" else "base_trajectory"
            self.create_subscription(cls, f"dcc_planner/{topic}",
                                     lambda msg, p=part, t=topic, c=convert: self._on_trajectory(p, t, c, msg),
                                     RELIABLE)
        if self.physics is not None:
            for topic, cls in (("contact_points", MultiDOFJointTrajectory), ("contact_forces", Float64MultiArray),
                               ("com_trajectory", Path), ("centroidal_momentum", Float64MultiArray)):
                self.create_subscription(cls, f"dcc_planner/{topic}",
                                         lambda msg, topic=topic: self._on_plan_part(topic, msg), RELIABLE)
        if self.lockstep > 0:
            self.t_ns = 1_000_000_000          # simulated time starts at 1 s
            self.create_timer(0.1, self._publish)  # the held state again (sensor QoS may drop one)
        else:
            self.create_timer(1.0 / self.rate, self._tick)
        self.get_logger().info(f"mock {self.settings.robot.name} standing; "
                               + (f"lockstep {self.lockstep} s per plan" if self.lockstep > 0 else "real time")
                               + ("; physics: MuJoCo and the whole-body QP" if self.physics is not None else ""))

    # ------------------------------------------------------------------ references
    def _on_trajectory(self, part: str, topic: str, convert, msg) -> None:
        """The plan's joint or base trajectory (`part` of the plan): with physics, one part of the
        plan to gather; else followed as it is, converted by `convert`."""
        if self.physics is not None:
            return self._on_plan_part(topic, msg)
        with self._lock:
            setattr(self.plan, part, convert(msg))
        self._maybe_advance()

    def _on_plan_part(self, topic: str, msg) -> None:
        """Physics: keep the newest message of each plan topic and simulate once a cycle's are in."""
        with self._lock:
            self.messages[topic] = msg
        self._maybe_simulate()

    def _maybe_simulate(self) -> None:
        """Physics: one cycle's six plan messages for the current state advance MuJoCo by a window."""
        with self._lock:
            m = self.messages
            if len(m) < 6 or any(stamp_to_ns(m[t].header.stamp) != self.t_ns
                                 for t in ("joint_trajectory", "base_trajectory", "contact_points", "com_trajectory")):
                return
            try:
                plan = plan_from_messages(m["joint_trajectory"], m["base_trajectory"], m["contact_points"],
                                          m["contact_forces"], m["com_trajectory"], m["centroidal_momentum"])
            except ValueError as e:       # a forces message of another cycle: wait for this cycle's
                self.get_logger().warning(f"mock robot: {e}")
                return
            self.messages = {}
            self.physics.track(plan, self.lockstep)
            self.t_ns += int(round(self.lockstep * 1e9))
            if self.physics.result.fell_at is not None and not self._fell_said:
                self._fell_said = True
                self.get_logger().error(f"mock robot: fell at {self.physics.result.fell_at:.2f} s of simulated time")
        self._publish()

    def write_physics_summary(self) -> None:
        path = self.get_parameter("physics_summary").value
        if self.physics is None or not path:
            return
        import json
        from ..sim.physics_figures import physics_figures
        with self._lock:
            figures = physics_figures(self.physics.result, self.robot)
        figures["sim_time_s"] = self.physics.t
        with open(path, "w") as f:
            json.dump(figures, f, indent=2)

    def _apply(self, t_ns: int) -> None:
        v = self.plan.velocities_at(t_ns, self.robot.joint_names)
        st = self.state
        if v is None:
            st.s_dot, st.v_B, st.omega = np.zeros_like(st.s), np.zeros(3), np.zeros(3)
        else:
            st.s_dot, st.v_B, st.omega = v

    def _maybe_advance(self) -> None:
        """Lockstep: a complete plan for the current state advances the simulation by one window."""
        if self.lockstep <= 0:
            return
        with self._lock:
            p = self.plan
            if p.joints is None or p.base is None or p.joints[4] != p.base[5] or p.joints[4] != self.t_ns:
                return
            h_ns = int(round(1e9 / self.rate))
            end = self.t_ns + int(round(self.lockstep * 1e9))
            while self.t_ns < end:
                self._apply(self.t_ns)
                self.state.advance(h_ns * 1e-9)
                self.t_ns += h_ns
            self._apply(self.t_ns)
        self._publish()

    def _tick(self) -> None:
        with self._lock:
            now = self.get_clock().now().nanoseconds
            h = (now - self.t_ns) * 1e-9
            self._apply(self.t_ns)
            if 0 < h < 1.0:
                self.state.advance(h)
            self.t_ns = now
        self._publish()

    # ------------------------------------------------------------------ state out
    def _publish(self) -> None:
        with self._lock:
            t_ns = self.t_ns
            if self.clock_pub is not None:
                c = Clock()
                c.clock.sec, c.clock.nanosec = divmod(t_ns, 1_000_000_000)
                self.clock_pub.publish(c)
            if self.physics is not None:
                p_B, rho, s, v_B, omega, s_dot = self.physics.estimate()
            else:
                st = self.state
                p_B, rho, s, v_B, omega, s_dot = st.p_B, st.rho, st.s, st.v_B, st.omega, st.s_dot
            js = JointState()
            fill_joint_state(js, self.robot.joint_names, s, s_dot, t_ns)
            odom = Odometry()
            fill_odometry(odom, BaseSample(p_B, rho, v_B, omega, self.settings.node.world_frame,
                                           self.settings.node.base_frame, t_ns))
        self.js_pub.publish(js)
        self.odom_pub.publish(odom)


def _settings_from_file(path: str) -> Settings:
    from ..core.settings import load_settings
    return load_settings(path)


def main(argv: list[str] | None = None) -> int:
    rclpy.init(args=argv if argv is not None else sys.argv)
    node = None
    try:
        node = MockRobot()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as e:            # a parameter that cannot work: one line, not a traceback
        print(e, file=sys.stderr)
        return 2
    finally:
        shut_down(node, MockRobot.write_physics_summary)
    return 0
