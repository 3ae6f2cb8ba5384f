"""Property test: random and malformed state and goal messages through msg_conversion are either
accepted as valid planner data or rejected with an InputError naming what is wrong; nothing else escapes."""

import math

import numpy as np
from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from msg_conversion.state import InputError, goal_from_pose, joint_state_to_joints, odometry_to_base

JOINTS = ["hip", "knee", "ankle"]
KNOWN = set(JOINTS) | {"neck"}
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.floats(-10, 10), st.sampled_from([0.0, 1.0, -1.0, 1e308]))
names = st.lists(st.sampled_from(JOINTS + ["neck", "tail", ""]), max_size=6)
frames = st.sampled_from(["world", "map", "", "odom"])


@settings(max_examples=300, deadline=None)
@given(names, st.lists(floats, max_size=7), st.lists(floats, max_size=7))
def test_joint_states(n, pos, vel):
    msg = JointState(name=n, position=pos, velocity=vel)
    try:
        s = joint_state_to_joints(msg, JOINTS, KNOWN)
    except InputError as e:
        assert str(e)
        return
    assert s.positions.shape == s.velocities.shape == (3,)
    assert np.isfinite(s.positions).all() and np.isfinite(s.velocities).all()
    assert sorted(set(n) & set(JOINTS)) == sorted(JOINTS)


@settings(max_examples=300, deadline=None)
@given(frames, st.lists(floats, min_size=13, max_size=13))
def test_odometry(frame, v):
    msg = Odometry()
    msg.header.frame_id = frame
    p, o, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = v[:7]
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = v[7:]
    try:
        b = odometry_to_base(msg, "world")
    except InputError as e:
        assert str(e)
        return
    assert frame == "world"
    assert abs(np.linalg.norm(b.quaternion) - 1.0) < 1e-12
    for a in (b.position, b.linear_velocity, b.angular_velocity):
        assert a.shape == (3,) and np.isfinite(a).all()


@settings(max_examples=300, deadline=None)
@given(frames, st.lists(floats, min_size=7, max_size=7))
def test_goals(frame, v):
    msg = PoseStamped()
    msg.header.frame_id = frame
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = v
    try:
        x, y, yaw = goal_from_pose(msg, "world")
    except InputError as e:
        assert str(e)
        return
    assert frame == "world" and all(math.isfinite(c) for c in (x, y, yaw)) and -math.pi <= yaw <= math.pi
