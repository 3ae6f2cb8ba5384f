"""A plan to the node's output messages, and back (pure functions, no node).

The planner fills a :class:`PlanData` (numpy arrays over the horizon's knots);
these functions write it into standard messages and read it back, so the
conversion is testable round trip without ROS running.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Transform, Twist, Vector3, WrenchStamped
from nav_msgs.msg import Path
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import (JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory,
                                 MultiDOFJointTrajectoryPoint)
from visualization_msgs.msg import Marker, MarkerArray

from dcc_planner_ros.core.planning.plan_data import PlanData  # noqa: F401  (the core's plan, converted here)
from dcc_planner_ros.core.model.robot_model import quat_from_yaw

from .state import stamp_to_ns


def yaw_quaternion(yaw: float) -> Quaternion:
    """The Quaternion message of a rotation by yaw about z (robot_model.quat_from_yaw)."""
    w, x, y, z = (float(v) for v in quat_from_yaw(yaw))
    return Quaternion(w=w, x=x, y=y, z=z)


def _time(stamp_ns: int):
    from builtin_interfaces.msg import Time
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def _duration(t: float):
    from builtin_interfaces.msg import Duration
    ns = int(round(t * 1e9))
    sec, nsec = divmod(ns, 1_000_000_000)
    return Duration(sec=sec, nanosec=nsec)


def _seconds(d) -> float:
    return d.sec + d.nanosec * 1e-9


def _stamp_header(msg, plan: PlanData):
    """The message's header: the plan's state time, the world frame."""
    msg.header.stamp = _time(plan.stamp_ns)
    msg.header.frame_id = plan.frame_id
    return msg


def joint_trajectory(plan: PlanData) -> JointTrajectory:
    """Joint positions and velocities over the horizon; point 0 is now."""
    msg = _stamp_header(JointTrajectory(), plan)
    msg.joint_names = list(plan.joint_names)
    for k, t in enumerate(plan.t):
        msg.points.append(JointTrajectoryPoint(positions=plan.joint_positions[k].tolist(),
                                               velocities=plan.joint_velocities[k].tolist(),
                                               time_from_start=_duration(t)))
    return msg


def joint_velocity_command(plan: PlanData) -> Float64MultiArray:
    """Now's joint velocities in the order of the `joints` parameter (ros2_control forward command)."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="joints", size=len(plan.joint_names), stride=len(plan.joint_names))]
    msg.data = plan.joint_velocities[0].tolist()
    return msg


def contact_points(plan: PlanData) -> MultiDOFJointTrajectory:
    """Contact points' positions and velocities over the horizon; names are contact point names."""
    msg = _stamp_header(MultiDOFJointTrajectory(), plan)
    msg.joint_names = list(plan.contact_names)
    for k, t in enumerate(plan.t):
        pt = MultiDOFJointTrajectoryPoint(time_from_start=_duration(t))
        for i in range(len(plan.contact_names)):
            x, y, z = (float(v) for v in plan.contact_positions[k, i])
            pt.transforms.append(Transform(translation=Vector3(x=x, y=y, z=z), rotation=Quaternion(w=1.0)))
            vx, vy, vz = (float(v) for v in plan.contact_velocities[k, i])
            pt.velocities.append(Twist(linear=Vector3(x=vx, y=vy, z=vz)))
        msg.points.append(pt)
    return msg


def contact_forces(plan: PlanData) -> Float64MultiArray:
    """All forces over the horizon, layout dims knot, contact, axis (row-major)."""
    K, nc, _ = plan.contact_forces.shape
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="knot", size=K, stride=K * nc * 3),
                      MultiArrayDimension(label="contact", size=nc, stride=nc * 3),
                      MultiArrayDimension(label="axis", size=3, stride=3)]
    msg.data = plan.contact_forces.reshape(-1).tolist()
    return msg


def centroidal_momentum(plan: PlanData) -> Float64MultiArray:
    """The centroidal momentum h over the horizon (linear, then angular about the CoM; world),
    layout dims knot, axis (row-major)."""
    K = plan.momentum.shape[0]
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="knot", size=K, stride=K * 6),
                      MultiArrayDimension(label="axis", size=6, stride=6)]
    msg.data = plan.momentum.reshape(-1).tolist()
    return msg


def base_trajectory(plan: PlanData, name: str = "base") -> MultiDOFJointTrajectory:
    """The floating base's pose (world) and twist (base frame, as Odometry's) over the horizon."""
    msg = _stamp_header(MultiDOFJointTrajectory(), plan)
    msg.joint_names = [name]
    for k, t in enumerate(plan.t):
        x, y, z = (float(v) for v in plan.base_positions[k])
        qw, qx, qy, qz = (float(v) for v in plan.base_quaternions[k])
        vx, vy, vz = (float(v) for v in plan.base_linear_velocities[k])
        wx, wy, wz = (float(v) for v in plan.base_angular_velocities[k])
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[Transform(translation=Vector3(x=x, y=y, z=z), rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))],
            velocities=[Twist(linear=Vector3(x=vx, y=vy, z=vz), angular=Vector3(x=wx, y=wy, z=wz))],
            time_from_start=_duration(t)))
    return msg


def base_trajectory_to_arrays(msg: MultiDOFJointTrajectory):
    """(t, positions (K, 3), quaternions (K, 4) w-first, linear (K, 3), angular (K, 3), stamp_ns) back."""
    t = np.array([_seconds(p.time_from_start) for p in msg.points])
    tr = [p.transforms[0] for p in msg.points]
    tw = [p.velocities[0] for p in msg.points]
    pos = np.array([[a.translation.x, a.translation.y, a.translation.z] for a in tr])
    quat = np.array([[a.rotation.w, a.rotation.x, a.rotation.y, a.rotation.z] for a in tr])
    lin = np.array([[a.linear.x, a.linear.y, a.linear.z] for a in tw])
    ang = np.array([[a.angular.x, a.angular.y, a.angular.z] for a in tw])
    return t, pos, quat, lin, ang, stamp_to_ns(msg.header.stamp)


def forces_from_message(msg: Float64MultiArray) -> np.ndarray:
    """The (knot, contact, axis) array back from contact_forces."""
    dims = [d.size for d in msg.layout.dim]
    return np.asarray(msg.data, dtype=float).reshape(dims)


def foot_wrench(plan: PlanData, foot: str, sole_position: np.ndarray, sole_rotation: np.ndarray,
                sole_frame: str) -> WrenchStamped:
    """Now's total force and torque of a foot's contact points about its sole frame, in that frame."""
    idx = [i for i, n in enumerate(plan.contact_names) if n.startswith(foot)]
    f = plan.contact_forces[0, idx]
    r = plan.contact_positions[0, idx] - sole_position
    force_w = f.sum(axis=0)
    torque_w = np.cross(r, f).sum(axis=0)
    force, torque = sole_rotation.T @ force_w, sole_rotation.T @ torque_w
    msg = WrenchStamped()
    msg.header.stamp = _time(plan.stamp_ns)
    msg.header.frame_id = sole_frame
    msg.wrench.force = Vector3(x=float(force[0]), y=float(force[1]), z=float(force[2]))
    msg.wrench.torque = Vector3(x=float(torque[0]), y=float(torque[1]), z=float(torque[2]))
    return msg


def footsteps(plan: PlanData):
    """Planned touchdowns as a PoseArray (position on the ground, yaw as orientation)."""
    from geometry_msgs.msg import PoseArray
    msg = _stamp_header(PoseArray(), plan)
    for _, x, y, yaw in plan.footsteps:
        msg.poses.append(Pose(position=Point(x=float(x), y=float(y), z=0.0),
                              orientation=yaw_quaternion(yaw)))
    return msg


def com_path(plan: PlanData) -> Path:
    """The CoM over the horizon as a Path, each pose stamped at its knot's time."""
    msg = _stamp_header(Path(), plan)
    for k, t in enumerate(plan.t):
        ps = PoseStamped()
        ps.header.frame_id = plan.frame_id
        ps.header.stamp = _time(plan.stamp_ns + int(round(t * 1e9)))
        x, y, z = (float(v) for v in plan.com[k])
        ps.pose = Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(w=1.0))
        msg.poses.append(ps)
    return msg


def markers(plan: PlanData, force_scale: float = 0.002) -> MarkerArray:
    """Contact points now (spheres), contact forces as arrows, footsteps (cubes)."""
    out = MarkerArray()
    stamp = _time(plan.stamp_ns)
    points = Marker(type=Marker.SPHERE_LIST, action=Marker.ADD, ns="contact_points", id=0)
    points.header.frame_id, points.header.stamp = plan.frame_id, stamp
    points.scale = Vector3(x=0.02, y=0.02, z=0.02)
    points.color.r, points.color.a = 1.0, 1.0
    points.pose.orientation.w = 1.0
    for p in plan.contact_positions[0]:
        points.points.append(Point(x=float(p[0]), y=float(p[1]), z=float(p[2])))
    out.markers.append(points)
    for i, (p, f) in enumerate(zip(plan.contact_positions[0], plan.contact_forces[0])):
        arrow = Marker(type=Marker.ARROW, action=Marker.ADD, ns="contact_forces", id=i)
        arrow.header.frame_id, arrow.header.stamp = plan.frame_id, stamp
        arrow.scale = Vector3(x=0.005, y=0.01, z=0.01)
        arrow.color.g, arrow.color.a = 1.0, 1.0
        arrow.pose.orientation.w = 1.0
        tip = p + force_scale * f
        arrow.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                        Point(x=float(tip[0]), y=float(tip[1]), z=float(tip[2]))]
        out.markers.append(arrow)
    for j, (_, x, y, yaw) in enumerate(plan.footsteps):
        cube = Marker(type=Marker.CUBE, action=Marker.ADD, ns="footsteps", id=j)
        cube.header.frame_id, cube.header.stamp = plan.frame_id, stamp
        cube.pose = Pose(position=Point(x=float(x), y=float(y), z=0.005),
                         orientation=yaw_quaternion(yaw))
        cube.scale = Vector3(x=0.19, y=0.09, z=0.01)
        cube.color.b, cube.color.a = 1.0, 0.5
        out.markers.append(cube)
    return out


def joint_trajectory_to_arrays(msg: JointTrajectory) -> tuple[list, np.ndarray, np.ndarray, np.ndarray, int]:
    """(names, t, positions, velocities, stamp_ns) back from a JointTrajectory."""
    t = np.array([_seconds(p.time_from_start) for p in msg.points])
    pos = np.array([list(p.positions) for p in msg.points])
    vel = np.array([list(p.velocities) for p in msg.points])
    return list(msg.joint_names), t, pos, vel, stamp_to_ns(msg.header.stamp)


def contact_points_to_arrays(msg: MultiDOFJointTrajectory) -> tuple[list, np.ndarray, np.ndarray]:
    """(names, positions (K, nc, 3), velocities (K, nc, 3)) back from contact_points."""
    pos = np.array([[[tr.translation.x, tr.translation.y, tr.translation.z] for tr in p.transforms]
                    for p in msg.points])
    vel = np.array([[[tw.linear.x, tw.linear.y, tw.linear.z] for tw in p.velocities] for p in msg.points])
    return list(msg.joint_names), pos, vel


def plan_from_messages(joints: JointTrajectory, base: MultiDOFJointTrajectory, points: MultiDOFJointTrajectory,
                       forces: Float64MultiArray, com: Path, momentum: Float64MultiArray | None = None) -> PlanData:
    """The PlanData of one cycle's messages (what an inner controller tracks; no footsteps)."""
    names, t, positions, velocities, stamp = joint_trajectory_to_arrays(joints)
    _, base_pos, base_quat, base_lin, base_ang, base_stamp = base_trajectory_to_arrays(base)
    point_names, point_pos, point_vel = contact_points_to_arrays(points)
    f = forces_from_message(forces)
    K = len(t)
    stamps = {"joint_trajectory": stamp, "base_trajectory": base_stamp,
              "contact_points": stamp_to_ns(points.header.stamp), "com_trajectory": stamp_to_ns(com.header.stamp)}
    if len(set(stamps.values())) != 1:
        raise ValueError(f"the messages are of different plans: stamps {stamps}")
    sizes = {"base_trajectory": len(base_pos), "contact_points": len(point_pos), "contact_forces": f.shape[0],
             "com_trajectory": len(com.poses)}
    if momentum is not None:
        sizes["centroidal_momentum"] = momentum.layout.dim[0].size
    if any(n != K for n in sizes.values()):
        raise ValueError(f"the messages' knots differ: joint_trajectory {K}, {sizes}")
    return PlanData(
        stamp_ns=stamp, frame_id=joints.header.frame_id, t=t, joint_names=names, joint_positions=positions,
        joint_velocities=velocities, contact_names=point_names, contact_positions=point_pos,
        contact_velocities=point_vel, contact_forces=f,
        com=np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in com.poses]),
        base_positions=base_pos, base_quaternions=base_quat, base_linear_velocities=base_lin,
        base_angular_velocities=base_ang,
        momentum=None if momentum is None else np.asarray(momentum.data, dtype=float).reshape(K, 6))


def plan_messages(plan: PlanData, soles: dict) -> dict:
    """Every plan output of the node by topic; `soles` maps 'left'/'right' to (position, rotation, frame)."""
    out = {"dcc_planner/joint_trajectory": joint_trajectory(plan),
           "dcc_planner/joint_velocity_command": joint_velocity_command(plan),
           "dcc_planner/contact_points": contact_points(plan),
           "dcc_planner/contact_forces": contact_forces(plan)}
    for foot in ("left", "right"):
        position, rotation, frame = soles[foot]
        out[f"dcc_planner/{foot}_foot_wrench"] = foot_wrench(plan, foot, position, rotation, frame)
    out["dcc_planner/footsteps"] = footsteps(plan)
    out["dcc_planner/com_trajectory"] = com_path(plan)
    out["dcc_planner/markers"] = markers(plan)
    if plan.base_positions is not None:
        out["dcc_planner/base_trajectory"] = base_trajectory(plan)
    if plan.momentum is not None:
        out["dcc_planner/centroidal_momentum"] = centroidal_momentum(plan)
    return out
