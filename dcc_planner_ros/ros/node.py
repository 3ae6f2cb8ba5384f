"""The planner node: a thin rclpy adapter around the ROS-free core (``planner_node``, ``dcc-planner node``).

Parameters are declared from the one settings schema (settings.py), each with
its description and admissible range, and validated once at start: a bad
params file stops the node with a message naming the key and a non-zero exit.
State arrives with sensor-data QoS, the goal and every output are reliable
(README, "The node"). The planning runs on its own thread (planning_core.py, the same
core as ``dcc-planner walk``); ``dcc_planner/status`` says what it waits for, how
each cycle went and which inputs were rejected, and why.
"""

from __future__ import annotations

import re
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup

from msg_conversion.plan import plan_messages
from msg_conversion.state import (BaseSample, InputError, JointSample, goal_from_pose, joint_state_to_joints,
                                  odometry_to_base, stamp_to_ns)

from ..core.planning.planning_core import PlanningCore, sole_placements
from ..core.planning.references import Goal
from ..core.settings import NODE_GROUPS, NODE_NAME, PARAMETERS, SettingsError, settings_from_flat
from .entry_point import shut_down
from .mcap_log import McapLog
from .node_topics import OUTPUT_TOPICS, declare_topics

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


_NUMBER = re.compile(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?")


class PlannerNode(Node):
    """The receding-horizon planner over ROS 2: newest state and goal in, references out.

    Subscriptions only validate and keep the newest message (under a lock), so they are
    taken during a solve; the planning thread plans from the newest state, publishes the
    references stamped with the state's time when the solve ends, and logs every input
    and output to MCAP (``node.log``) off its own thread.
    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        # the node declares what it reads; the rest of a params file (walk.*, toy.*) is the command line's
        node_parameters = [spec for spec in PARAMETERS.values() if spec.name.split(".")[0] in NODE_GROUPS]
        for spec in node_parameters:
            try:
                self.declare_parameter(spec.name, spec.default, _descriptor(spec))
            except (InvalidParameterValueException, InvalidParameterTypeException) as e:
                raise SettingsError(f"{_params_files()}: parameter '{spec.name}': {e}") from None
        known = set(PARAMETERS) | {"use_sim_time"}       # a name of the schema, read here or by the CLI
        unknown = sorted(k for k in self._parameter_overrides if k not in known)
        if unknown:
            raise SettingsError(f"{_params_files()}: unknown parameter '{unknown[0]}'")
        flat = {spec.name: self.get_parameter(spec.name).value for spec in node_parameters}
        self.settings = settings_from_flat(flat, source=_params_files())
        ns = self.settings.node
        self.log_path = _log_path(ns.log)
        self.log = McapLog(self.log_path) if self.log_path else None
        if self.log is not None:
            declare_topics(self.log)
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._stop = threading.Event()
        self.joints: JointSample | None = None
        self.base: BaseSample | None = None
        self.goal: Goal | None = None
        # kind of rejection (its text, numbers masked) -> (when last seen (monotonic), its latest text,
        # whether a status has shown it): a stream of stale states, each a different age, is one kind
        self.input_errors: dict[str, tuple[float, str, bool]] = {}
        self._errors_lock = threading.Lock()        # input_errors: written by the callbacks and the planning
                                                    # thread, read and marked by the status timer
        self.received: dict[str, int] = {}          # messages taken per input topic
        self.rejected = 0
        self.state = "building the problem"
        self.last_cycle: dict = {}
        self.cycles = 0
        self.solving = False                       # whether the planning thread is inside a cycle's solve
        self._goal_changed = False
        self._goal_received: float | None = None     # steady time of the newest goal without a plan yet
        self.first_plan_after_goal_s: float | None = None
        self._last_state_stamp: int | None = None
        self.known_joints: set[str] | None = None      # the URDF's joints, once the model is loaded
        inputs = MutuallyExclusiveCallbackGroup()
        self.create_subscription(JointState, "joint_states", self._on_joint_state, qos_profile_sensor_data,
                                 callback_group=inputs)
        self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data, callback_group=inputs)
        self.create_subscription(PoseStamped, "goal_pose", self._on_goal, RELIABLE, callback_group=inputs)
        self.pubs = {topic: self.create_publisher(cls, topic, RELIABLE) for topic, cls in OUTPUT_TOPICS.items()}
        # the status runs on the steady clock: with use_sim_time a lockstep simulator's clock stands
        # still while it waits for a plan, and the status must still say what the node is doing
        self.create_timer(ns.status_period, self._publish_status, callback_group=inputs,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"planner for {self.settings.robot.name}: {len(self.settings.robot.joints)} "
                               f"joints, {self.settings.contact.normal} complementarity"
                               + (f", logging to {self.log_path}" if self.log_path else ""))
        self._thread = threading.Thread(target=self._planning_loop, name="dcc-planning", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ inputs (executor thread)
    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _log_input(self, topic: str, msg) -> None:
        self.received[topic] = self.received.get(topic, 0) + 1
        if self.log is not None:
            self.log.write(topic, msg, self._now_ns(), stamp_to_ns(msg.header.stamp))

    def _reject(self, topic: str, err: Exception) -> None:
        self.rejected += 1
        self._note_input_error(f"{topic}: {err}")
        self.get_logger().warning(f"{topic} rejected: {err}", throttle_duration_sec=2.0)

    def _note_input_error(self, text: str) -> None:
        with self._errors_lock:
            self.input_errors[_NUMBER.sub("#", text)] = (time.monotonic(), text, False)

    def _check_time(self, topic: str, stamp_ns: int, previous: int | None) -> None:
        max_age = self.settings.node.max_state_age
        age = (self._now_ns() - stamp_ns) * 1e-9
        if max_age > 0 and age > max_age:
            raise InputError(f"{topic} is {age:.3f} s old (node.max_state_age {max_age} s)" + self._clock_hint(age))
        if previous is not None and stamp_ns < previous:
            raise InputError(f"{topic} stamp {stamp_ns * 1e-9:.3f} s is older than the last one "
                             f"({previous * 1e-9:.3f} s): time went backwards")

    def _clock_hint(self, age: float) -> str:
        """What to change when a state's age says its stamps and the node's clock are on different time
        bases (an hour or more apart): use_sim_time, or the publisher's stamps."""
        if abs(age) < 3600.0:
            return ""
        sim = bool(self.get_parameter("use_sim_time").value)
        if sim:
            return ("; the stamps are not on the node's simulated clock (use_sim_time is true): "
                    "run the node with use_sim_time:=false for a publisher on wall time, or publish /clock")
        return ("; the stamps are not on the node's wall clock (use_sim_time is false): a publisher on its "
                "own /clock (a simulator, mock-robot -p lockstep:=0.2) needs the node's use_sim_time:=true")

    def _on_joint_state(self, msg: JointState) -> None:
        self._take_state("joint_states", msg, "joints",
                         lambda m: joint_state_to_joints(m, self.settings.robot.joints, self.known_joints))

    def _on_odom(self, msg: Odometry) -> None:
        self._take_state("odom", msg, "base", lambda m: odometry_to_base(m, self.settings.node.world_frame))

    def _take_state(self, topic: str, msg, attr: str, convert) -> None:
        """Log a state message, validate it (its content, then its stamp's age and order) and keep it
        as the newest sample (``self.joints`` or ``self.base``), or reject it with its reason."""
        self._log_input(topic, msg)
        try:
            sample = convert(msg)
            last = getattr(self, attr)
            self._check_time(topic, sample.stamp_ns, last.stamp_ns if last else None)
        except InputError as e:
            return self._reject(topic, e)
        with self._wake:
            setattr(self, attr, sample)
            self._wake.notify()

    def _on_goal(self, msg: PoseStamped) -> None:
        self._log_input("goal_pose", msg)
        try:
            x, y, yaw = goal_from_pose(msg, self.settings.node.world_frame)
        except InputError as e:
            return self._reject("goal_pose", e)
        goal = Goal(x, y, yaw)
        with self._wake:
            if self.goal != goal:     # a new goal: the time to its first plan starts (steady clock)
                self._goal_received = time.monotonic()
            self.goal = goal
            self._goal_changed = True
            self._wake.notify()
        self.get_logger().info(f"goal ({x:.3f}, {y:.3f}, yaw {yaw:.3f}) in {msg.header.frame_id}")

    def waiting_for(self) -> list[str]:
        """The inputs not received yet."""
        return [name for name, v in (("joint_states", self.joints), ("odom", self.base), ("goal_pose", self.goal))
                if v is None]

    # ------------------------------------------------------------------ planning (its own thread)
    def _take_inputs(self):
        """The newest state and goal once both are there and the state is new; None when stopping."""
        with self._wake:
            while not self._stop.is_set():
                if not self.waiting_for():
                    stamp = min(self.joints.stamp_ns, self.base.stamp_ns)
                    if stamp != self._last_state_stamp or self._goal_changed:
                        self._goal_changed = False
                        return self.joints, self.base, self.goal
                self._wake.wait(timeout=0.2)
        return None

    def _planning_loop(self) -> None:
        try:
            self.core = PlanningCore(self.settings, abort=self._stop)
            full = self.core.problem.robot.full_model
            self.known_joints = {full.names[i] for i in range(1, full.njoints)}
        except Exception as e:   # a model that cannot be built: say so and stop planning
            self.state = f"cannot build the problem: {e}"
            self.get_logger().error(self.state)
            return
        self.state = "waiting"
        while not self._stop.is_set():
            taken = self._take_inputs()
            if taken is None:
                break
            joints, base, goal = taken
            stamp = min(joints.stamp_ns, base.stamp_ns)
            age = (self._now_ns() - stamp) * 1e-9
            max_age = self.settings.node.max_state_age
            if max_age > 0 and age > max_age:
                reason = f"state is {age:.3f} s old (node.max_state_age {max_age} s): not planned from"
                self._note_input_error(reason)
                self.get_logger().warning(reason, throttle_duration_sec=2.0)
                self._last_state_stamp = stamp
                continue
            self._last_state_stamp = stamp
            self.state = "planning"
            try:
                self.solving = True
                try:
                    result = self.core.cycle(joints, base, goal, stamp)
                finally:
                    self.solving = False
                if self._stop.is_set():
                    break
                self.cycles += 1
                self.last_cycle = result.info
                self.state = result.info["mode"]
                if self._goal_received is not None and self.state == "planning":
                    # from the goal's arrival to its first converged plan, published now
                    self.first_plan_after_goal_s = round(time.monotonic() - self._goal_received, 3)
                    self._goal_received = None
                self._publish_plan(result.plan)
            except Exception as e:   # never let one cycle stop the planning thread
                self.state = f"cycle error: {type(e).__name__}: {e}"
                self.get_logger().error(self.state, throttle_duration_sec=2.0)

    def _publish_plan(self, plan) -> None:
        now = self._now_ns()
        for topic, msg in plan_messages(plan, sole_placements(self.core.problem, plan)).items():
            self.pubs[topic].publish(msg)
            if self.log is not None:
                self.log.write(topic, msg, now, plan.stamp_ns)
        self._publish_status()

    # ------------------------------------------------------------------ status
    def _publish_status(self) -> None:
        missing = self.waiting_for()
        st = DiagnosticStatus(name=f"{self.get_name()}: planner", hardware_id=self.settings.robot.name)
        info = dict(self.last_cycle)
        if missing and not self.cycles:
            st.level, st.message = DiagnosticStatus.WARN, "waiting for " + ", ".join(missing)
        elif info.get("mode") == "planning" and info.get("success"):
            st.level, st.message = DiagnosticStatus.OK, f"planned: {info.get('status', '')}"
        elif info:
            st.level, st.message = DiagnosticStatus.WARN, f"{info.get('mode')}: {info.get('status', '')}"
        else:
            st.level, st.message = DiagnosticStatus.WARN, self.state
        # the rejections of the last few seconds, each once, newest first
        window = max(2.0, 2 * self.settings.node.status_period)
        now = time.monotonic()
        # (one not shown yet is kept however long the executor or this thread was held up)
        with self._errors_lock:
            errors = list(self.input_errors.items())
            recent = sorted((t, k, text) for k, (t, text, shown) in errors if now - t <= window or not shown)
            for k, (t, _, shown) in errors:
                if now - t > window and shown:
                    self.input_errors.pop(k, None)
            for t, k, text in recent[-16:]:
                if self.input_errors.get(k, (None,))[0] == t:
                    self.input_errors[k] = (t, text, True)
        if recent:
            st.level = max(st.level, DiagnosticStatus.WARN)
            st.message += "; rejected input: " + "; ".join(text for _, _, text in list(reversed(recent))[:16])
        values = {"robot": self.settings.robot.name, "complementarity": self.settings.contact.normal,
                  "state": self.state, "cycles": self.cycles, "rejected_inputs": self.rejected,
                  "first_plan_after_goal_s": self.first_plan_after_goal_s, **info}
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pubs["dcc_planner/status"].publish(msg)
        if self.log is not None:
            self.log.write("dcc_planner/status", msg, self._now_ns())

    # ------------------------------------------------------------------ shutdown
    def close(self, timeout: float = 30.0) -> None:
        """Stop the planning thread (an ongoing solve is asked to stop), join it, finish the log."""
        self._stop.set()
        with self._wake:
            self._wake.notify_all()
        self._thread.join(timeout)
        if self.log is not None:
            self.log.close()
            for err in self.log.errors[:5]:
                self.get_logger().error(f"log: {err}")


def _log_path(setting: str) -> str:
    """node.log: '' none, 'auto' a new dated file in the ROS log folder, else the path itself."""
    if setting != "auto":
        return setting
    import os
    folder = os.environ.get("ROS_LOG_DIR") or os.path.join(os.environ.get("ROS_HOME", os.path.expanduser("~/.ros")),
                                                             "log")
    return os.path.join(folder, time.strftime("dcc_planner_%Y%m%d-%H%M%S.mcap"))


def _params_files() -> str:
    files = [sys.argv[i + 1] for i, a in enumerate(sys.argv[:-1]) if a == "--params-file"]
    return ", ".join(files) if files else "<parameters>"


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``planner_node``: clean shutdown on Ctrl-C, non-zero exit on a bad params file."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    node = None
    try:
        node = PlannerNode()
        executor = MultiThreadedExecutor(num_threads=2)
        executor.add_node(node)
        executor.spin()
    except SettingsError as e:
        print(f"planner_node: {e}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # Ctrl-C shut the context down while the executor was waiting ("context is not valid"): a
        # shutdown like the others
    finally:
        shut_down(node, PlannerNode.close)
    return 0


if __name__ == "__main__":
    sys.exit(main())
