"""State and goal messages to planner data: round trips, any joint order, and each bad input named."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from msg_conversion.state import (BaseSample, InputError, fill_joint_state, fill_odometry, goal_from_pose,
                                  joint_state_to_joints, odometry_to_base)

JOINTS = ["a", "b", "c"]


def test_joint_state_round_trip_any_order_extra_ignored():
    msg = JointState()
    fill_joint_state(msg, ["c", "x", "a", "b"], [3.0, 9.0, 1.0, 2.0], [0.3, 0.9, 0.1, 0.2], 1_500_000_000)
    sample = joint_state_to_joints(msg, JOINTS)
    assert np.allclose(sample.positions, [1.0, 2.0, 3.0]) and np.allclose(sample.velocities, [0.1, 0.2, 0.3])
    assert sample.stamp_ns == 1_500_000_000
    back = JointState()
    fill_joint_state(back, JOINTS, sample.positions, sample.velocities, sample.stamp_ns)
    again = joint_state_to_joints(back, JOINTS)
    assert np.array_equal(again.positions, sample.positions) and again.stamp_ns == sample.stamp_ns


@pytest.mark.parametrize("names, pos, vel, words", [
    (["a", "b"], [1.0, 2.0], [], ["lacks", "c"]),
    (["a", "b", "c", "a"], [1.0, 2.0, 3.0, 4.0], [], ["more than once", "a"]),
    (["a", "b", "c"], [1.0, 2.0], [], ["3 names", "2 positions"]),
    (["a", "b", "c"], [1.0, float("nan"), 3.0], [], ["non-finite", "position", "index 1"]),
    (["a", "b", "c"], [1.0, 2.0, 3.0], [0.0, float("inf"), 0.0], ["non-finite", "velocity"]),
])
def test_bad_joint_states_are_named(names, pos, vel, words):
    msg = JointState(name=names, position=pos, velocity=vel)
    with pytest.raises(InputError) as e:
        joint_state_to_joints(msg, JOINTS)
    for w in words:
        assert w in str(e.value)


def test_odometry_round_trip_and_quaternion_order():
    base = BaseSample(np.array([1.0, 2.0, 0.6]), np.array([math.cos(0.2), 0.0, 0.0, math.sin(0.2)]),
                      np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.0, 0.3]), "odom", "root_link", 42)
    msg = Odometry()
    fill_odometry(msg, base)
    assert msg.pose.pose.orientation.w == pytest.approx(math.cos(0.2))   # message fields are named
    assert msg.pose.pose.orientation.z == pytest.approx(math.sin(0.2))
    back = odometry_to_base(msg, "odom")
    assert np.allclose(back.quaternion, base.quaternion) and np.allclose(back.position, base.position)
    assert np.allclose(back.angular_velocity, base.angular_velocity) and back.child_frame_id == "root_link"


def test_odometry_quaternion_normalised_when_close_rejected_when_far():
    msg = Odometry()
    msg.header.frame_id = "odom"
    msg.pose.pose.orientation.w = 1.005
    assert np.allclose(odometry_to_base(msg).quaternion, [1, 0, 0, 0])
    msg.pose.pose.orientation.w = 2.0
    with pytest.raises(InputError, match="norm 2.0000"):
        odometry_to_base(msg)
    msg.pose.pose.orientation.w = 1.0
    with pytest.raises(InputError, match="frame 'odom', expected 'world'"):
        odometry_to_base(msg, "world")


def test_goal_as_rviz_sends_it():
    msg = PoseStamped()
    msg.header.frame_id = "odom"
    msg.pose.position.x, msg.pose.position.y = 1.0, -0.5
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(0.4), math.cos(0.4)
    x, y, yaw = goal_from_pose(msg, "odom")
    assert (x, y) == (1.0, -0.5) and yaw == pytest.approx(0.8)
    msg.header.frame_id = "map"
    with pytest.raises(InputError, match="'map'"):
        goal_from_pose(msg, "odom")


def test_a_joint_the_robot_does_not_have_is_rejected_and_a_known_unplanned_one_ignored():
    msg = JointState()
    fill_joint_state(msg, ["a", "b", "c", "d"], [1.0, 2.0, 3.0, 4.0], [0.0] * 4, 0)
    assert np.allclose(joint_state_to_joints(msg, JOINTS, known={"a", "b", "c", "d"}).positions, [1, 2, 3])
    with pytest.raises(InputError, match="unknown joint.*d"):
        joint_state_to_joints(msg, JOINTS, known={"a", "b", "c"})
