"""The planner node: a thin rclpy adapter around the ROS-free core (``planner_node``, ``dcc-planner node``).

Parameters are declared from the one settings schema (settings.py), each with
its description and admissible range, and validated once at start: a bad
params file stops the node with a message naming the key and a non-zero exit.
State arrives with sensor-data QoS, the goal and every output are reliable
(interfaces.md). The receding-horizon loop is attached in the node issue; until
then the node validates its inputs and reports in ``dcc_planner/status`` what it
waits for.
"""

from __future__ import annotations

import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState

from .settings import NODE_NAME, PARAMETERS, SettingsError, settings_from_flat

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def _descriptor(spec) -> ParameterDescriptor:
    text = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    if spec.choices:
        text += f" (one of: {', '.join(spec.choices)})"
    d = ParameterDescriptor(description=text, read_only=True)
    if spec.type is float and spec.lo is not None and spec.hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi), step=0.0)]
    elif spec.type is int and spec.lo is not None and spec.hi is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=0)]
    return d


class PlannerNode(Node):
    """Declares and validates the parameters, takes state and goal, reports its status."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        for spec in PARAMETERS.values():
            try:
                self.declare_parameter(spec.name, spec.default, _descriptor(spec))
            except (InvalidParameterValueException, InvalidParameterTypeException) as e:
                raise SettingsError(f"{_params_files()}: parameter '{spec.name}': {e}") from None
        declared = set(PARAMETERS) | {"use_sim_time"}
        unknown = sorted(k for k in self._parameter_overrides if k not in declared)
        if unknown:
            raise SettingsError(f"{_params_files()}: unknown parameter '{unknown[0]}'")
        flat = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.settings = settings_from_flat(flat, source=_params_files())
        self.joint_state: JointState | None = None
        self.odom: Odometry | None = None
        self.goal: PoseStamped | None = None
        self.create_subscription(JointState, "joint_states", self._on_joint_state, qos_profile_sensor_data)
        self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data)
        self.create_subscription(PoseStamped, "goal_pose", self._on_goal, RELIABLE)
        self.status_pub = self.create_publisher(DiagnosticArray, "dcc_planner/status", RELIABLE)
        self.create_timer(1.0, self._publish_status)
        self.get_logger().info(f"planner for {self.settings.robot.name}: {len(self.settings.robot.joints)} "
                               f"joints, {self.settings.contact.normal} complementarity")

    def _on_joint_state(self, msg: JointState) -> None:
        self.joint_state = msg

    def _on_odom(self, msg: Odometry) -> None:
        self.odom = msg

    def _on_goal(self, msg: PoseStamped) -> None:
        self.goal = msg

    def waiting_for(self) -> list[str]:
        """The inputs not received yet."""
        missing = [name for name, v in (("joint_states", self.joint_state), ("odom", self.odom),
                                        ("goal_pose", self.goal)) if v is None]
        return missing

    def _publish_status(self) -> None:
        missing = self.waiting_for()
        st = DiagnosticStatus(name=f"{self.get_name()}: planner", hardware_id=self.settings.robot.name)
        if missing:
            st.level = DiagnosticStatus.WARN
            st.message = "waiting for " + ", ".join(missing)
        else:
            st.level = DiagnosticStatus.WARN
            st.message = "inputs received; the receding-horizon loop is not attached to the node yet"
        st.values = [KeyValue(key="robot", value=self.settings.robot.name),
                     KeyValue(key="complementarity", value=self.settings.contact.normal)]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)


def _params_files() -> str:
    files = [sys.argv[i + 1] for i, a in enumerate(sys.argv[:-1]) if a == "--params-file"]
    return ", ".join(files) if files else "<parameters>"


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``planner_node``: clean shutdown on Ctrl-C, non-zero exit on a bad params file."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    node = None
    try:
        node = PlannerNode()
        rclpy.spin(node)
    except SettingsError as e:
        print(f"planner_node: {e}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
