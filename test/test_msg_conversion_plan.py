"""Plan to output messages and back: names, lengths, frames, stamps, values."""

import numpy as np
import pytest

from msg_conversion.plan import (PlanData, com_path, contact_forces, contact_points, contact_points_to_arrays,
                                 foot_wrench, footsteps, forces_from_message, joint_trajectory,
                                 joint_trajectory_to_arrays, joint_velocity_command, markers, plan_from_messages,
                                 plan_messages)
from msg_conversion.state import stamp_to_ns


@pytest.fixture
def plan():
    rng = np.random.default_rng(0)
    K, n, nc = 21, 5, 8
    names = [f"{foot}_{c}" for foot in ("left", "right") for c in ("fl", "fr", "bl", "br")]
    return PlanData(stamp_ns=12_345_678_901, frame_id="odom", t=np.arange(K) * 0.1,
                    joint_names=[f"j{i}" for i in range(n)], joint_positions=rng.normal(size=(K, n)),
                    joint_velocities=rng.normal(size=(K, n)), contact_names=names,
                    contact_positions=rng.normal(size=(K, nc, 3)), contact_velocities=rng.normal(size=(K, nc, 3)),
                    contact_forces=rng.normal(size=(K, nc, 3)), com=rng.normal(size=(K, 3)),
                    footsteps=[("left", 0.2, 0.07, 0.0), ("right", 0.4, -0.07, 0.1)],
                    base_positions=rng.normal(size=(K, 3)),
                    base_quaternions=(lambda q: q / np.linalg.norm(q, axis=1, keepdims=True))(rng.normal(size=(K, 4))),
                    base_linear_velocities=rng.normal(size=(K, 3)), base_angular_velocities=rng.normal(size=(K, 3)),
                    momentum=rng.normal(size=(K, 6)))


def test_a_controller_reads_the_plan_back_from_one_cycles_messages(plan):
    """What the mock robot with physics tracks: the PlanData of the node's messages, all of it."""
    soles = {foot: (np.zeros(3), np.eye(3), f"{foot}_sole") for foot in ("left", "right")}
    out = plan_messages(plan, soles)
    topics = ["joint_trajectory", "base_trajectory", "contact_points", "contact_forces", "com_trajectory",
              "centroidal_momentum"]
    back = plan_from_messages(*(out[f"dcc_planner/{t}"] for t in topics))
    assert back.stamp_ns == plan.stamp_ns and back.frame_id == plan.frame_id
    assert back.joint_names == plan.joint_names and back.contact_names == plan.contact_names
    for name in ("t", "joint_positions", "joint_velocities", "contact_positions", "contact_velocities",
                 "contact_forces", "com", "base_positions", "base_quaternions", "base_linear_velocities",
                 "base_angular_velocities", "momentum"):
        assert np.allclose(getattr(back, name), getattr(plan, name), rtol=0, atol=1e-9), name
    # messages of two plans are not one plan
    other = out["dcc_planner/com_trajectory"]
    other.header.stamp.sec += 1
    with pytest.raises(ValueError, match="different plans"):
        plan_from_messages(*(out[f"dcc_planner/{t}"] for t in topics))


def test_joint_trajectory_round_trip(plan):
    names, t, pos, vel, stamp = joint_trajectory_to_arrays(joint_trajectory(plan))
    assert names == plan.joint_names and stamp == plan.stamp_ns
    assert np.allclose(t, plan.t, atol=1e-9) and t[0] == 0.0
    assert np.array_equal(pos, plan.joint_positions) and np.array_equal(vel, plan.joint_velocities)


def test_joint_velocity_command_is_now_in_parameter_order(plan):
    msg = joint_velocity_command(plan)
    assert list(msg.data) == plan.joint_velocities[0].tolist()
    assert msg.layout.dim[0].size == len(plan.joint_names)


def test_contact_points_round_trip(plan):
    msg = contact_points(plan)
    names, pos, vel = contact_points_to_arrays(msg)
    assert names == plan.contact_names and msg.header.frame_id == "odom"
    assert np.array_equal(pos, plan.contact_positions) and np.array_equal(vel, plan.contact_velocities)


def test_contact_forces_layout_round_trip(plan):
    msg = contact_forces(plan)
    assert [d.label for d in msg.layout.dim] == ["knot", "contact", "axis"]
    assert np.array_equal(forces_from_message(msg), plan.contact_forces)


def test_foot_wrench_balances_the_points_forces(plan):
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # sole yawed 90 degrees
    o = np.array([0.1, 0.2, 0.0])
    msg = foot_wrench(plan, "left", o, R, "l_sole")
    f = plan.contact_forces[0, :4]
    F = R @ np.array([msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z])
    T = R @ np.array([msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z])
    assert np.allclose(F, f.sum(axis=0))
    assert np.allclose(T, np.cross(plan.contact_positions[0, :4] - o, f).sum(axis=0))
    assert msg.header.frame_id == "l_sole" and stamp_to_ns(msg.header.stamp) == plan.stamp_ns


def test_footsteps_path_markers(plan):
    fs = footsteps(plan)
    assert len(fs.poses) == 2 and fs.poses[1].position.x == 0.4
    yaw = 2 * np.arctan2(fs.poses[1].orientation.z, fs.poses[1].orientation.w)
    assert yaw == pytest.approx(0.1)
    path = com_path(plan)
    assert len(path.poses) == len(plan.t)
    assert stamp_to_ns(path.poses[3].header.stamp) == plan.stamp_ns + 300_000_000
    assert np.allclose([path.poses[5].pose.position.x, path.poses[5].pose.position.y], plan.com[5, :2])
    ma = markers(plan)
    ns = [m.ns for m in ma.markers]
    assert ns.count("contact_forces") == 8 and ns.count("footsteps") == 2 and ns.count("contact_points") == 1
    assert all(m.header.frame_id == "odom" for m in ma.markers)
