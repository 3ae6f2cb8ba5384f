"""Estimated robot state from ``sensor_msgs/JointState`` and ``nav_msgs/Odometry``, validated.

Pure functions: no node, no rclpy. Each returns planner data or raises
:class:`InputError` whose message names what is wrong (a joint, a field), so the
node can report it in ``dcc_planner/status`` and keep the last valid state.

Conventions: joint positions and velocities come back in the order of the
planner's ``joints`` parameter (the message may list them in any order, and
extra joints are ignored); the base quaternion comes back as (w, x, y, z), the
planner's order, from the message's (x, y, z, w) fields; the odometry twist is
expressed in ``child_frame_id`` (the base), as nav_msgs documents, which is the
planner's base-frame velocity convention.
"""

from __future__ import annotations

import math

import numpy as np

from dcc_planner_ros.core.planning.plan_data import BaseSample, JointSample  # noqa: F401  (the core's samples, filled here)

QUATERNION_NORM_TOLERANCE = 0.01
"""A quaternion whose norm is within this of 1 is normalised; farther, it is rejected."""


class InputError(ValueError):
    """A message that cannot become planner data; the message says why."""


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time to integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _finite(values, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise InputError(f"{what} has a non-finite value at index {int(bad[0])} ({arr[bad[0]]})")
    return arr


def joint_state_to_joints(msg, joints: list[str], known: set[str] | None = None) -> JointSample:
    """Positions and velocities of `joints`, by name, from a JointState (any order).

    Extra joints of the robot (in `known`, the URDF's joints, but not planned) are ignored;
    a name the robot does not have is rejected, as is a duplicated or missing name, a
    length mismatch or a non-finite value.
    """
    names = list(msg.name)
    if known is not None:
        unknown = [n for n in names if n not in known and n not in joints]
        if unknown:
            raise InputError(f"joint_states names unknown joint(s) {', '.join(unknown[:5])}")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise InputError(f"joint_states names {', '.join(dup)} more than once")
    if len(msg.position) != len(names):
        raise InputError(f"joint_states has {len(names)} names but {len(msg.position)} positions")
    if len(msg.velocity) not in (0, len(names)):
        raise InputError(f"joint_states has {len(names)} names but {len(msg.velocity)} velocities")
    missing = [j for j in joints if j not in names]
    if missing:
        raise InputError(f"joint_states lacks the planned joint(s) {', '.join(missing)}")
    index = [names.index(j) for j in joints]
    pos = _finite(msg.position, "joint_states.position")[index]
    vel = _finite(msg.velocity, "joint_states.velocity")[index] if len(msg.velocity) else np.zeros(len(joints))
    return JointSample(pos, vel, stamp_to_ns(msg.header.stamp))


def odometry_to_base(msg, world_frame: str | None = None) -> BaseSample:
    """Base pose and twist from an Odometry; the quaternion normalised when close to unit length."""
    if world_frame is not None and msg.header.frame_id != world_frame:
        raise InputError(f"odom is in frame '{msg.header.frame_id}', expected '{world_frame}'")
    p = msg.pose.pose.position
    o = msg.pose.pose.orientation
    position = _finite([p.x, p.y, p.z], "odom.pose.position")
    quat = _finite([o.w, o.x, o.y, o.z], "odom.pose.orientation")
    norm = math.hypot(*quat)
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise InputError(f"odom.pose.orientation has norm {norm:.4f}, not a unit quaternion")
    quat = quat / norm
    t = msg.twist.twist
    lin = _finite([t.linear.x, t.linear.y, t.linear.z], "odom.twist.linear")
    ang = _finite([t.angular.x, t.angular.y, t.angular.z], "odom.twist.angular")
    return BaseSample(position, quat, lin, ang, msg.header.frame_id, msg.child_frame_id, stamp_to_ns(msg.header.stamp))


def fill_joint_state(msg, names: list[str], positions, velocities, stamp_ns: int) -> None:
    """Write joint positions and velocities into a JointState (the inverse of joint_state_to_joints)."""
    msg.name = list(names)
    msg.position = [float(v) for v in positions]
    msg.velocity = [float(v) for v in velocities]
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)


def fill_odometry(msg, base: BaseSample) -> None:
    """Write a base sample into an Odometry (the inverse of odometry_to_base)."""
    msg.header.frame_id = base.frame_id
    msg.child_frame_id = base.child_frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(base.stamp_ns), 1_000_000_000)
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = (float(v) for v in base.position)
    o.w, o.x, o.y, o.z = (float(v) for v in base.quaternion)
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = (float(v) for v in base.linear_velocity)
    t.angular.x, t.angular.y, t.angular.z = (float(v) for v in base.angular_velocity)


def goal_from_pose(msg, world_frame: str) -> tuple[float, float, float]:
    """(x, y, yaw) of a PoseStamped goal, as RViz's goal tool sends it, in the world frame."""
    if msg.header.frame_id != world_frame:
        raise InputError(f"goal_pose is in frame '{msg.header.frame_id}', expected '{world_frame}'")
    p, o = msg.pose.position, msg.pose.orientation
    x, y, _ = _finite([p.x, p.y, p.z], "goal_pose.position")
    w, qx, qy, qz = _finite([o.w, o.x, o.y, o.z], "goal_pose.orientation")
    norm = math.hypot(w, qx, qy, qz)
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise InputError(f"goal_pose.orientation has norm {norm:.4f}, not a unit quaternion")
    yaw = math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    return float(x), float(y), yaw


def fill_wrench(msg, force, torque, frame_id: str, stamp_ns: int) -> None:
    """Write a force and torque [N, N m] in `frame_id` into a WrenchStamped."""
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z = (float(v) for v in force)
    t.x, t.y, t.z = (float(v) for v in torque)
