"""Property test: random and malformed state and goal messages through msg_conversion are either
accepted as valid planner data or rejected with an InputError that names a fault the message has;
a message with no fault is accepted, and nothing else escapes."""

import math

import numpy as np
from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from msg_conversion.state import (QUATERNION_NORM_TOLERANCE, InputError, goal_from_pose, joint_state_to_joints,
                                  odometry_to_base)

JOINTS = ["hip", "knee", "ankle"]
KNOWN = set(JOINTS) | {"neck"}
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.floats(-10, 10), st.sampled_from([0.0, 1.0, -1.0, 1e308]))
names = st.lists(st.sampled_from(JOINTS + ["neck", "tail", ""]), max_size=6)
frames = st.sampled_from(["world", "map", "", "odom"])


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


def _not_unit(values) -> bool:
    return _finite(values) and abs(math.hypot(*values) - 1.0) > QUATERNION_NORM_TOLERANCE


def _taken_or_named(convert, faults: list[str]):
    """The conversion's result when the message has no fault; otherwise its InputError names one of
    `faults` (each a text the message of that fault contains)."""
    try:
        result = convert()
    except InputError as e:
        assert faults, f"a message without a fault was rejected: {e}"
        assert any(f in str(e) for f in faults), (str(e), faults)
        return None
    assert not faults, f"a message with {faults} was accepted"
    return result


@settings(max_examples=300, deadline=None)
@given(names, st.lists(floats, max_size=7), st.lists(floats, max_size=7))
def test_a_joint_state_is_taken_by_name_or_rejected_naming_its_fault(n, pos, vel):
    faults = [text for text, fault in [
        ("unknown joint", any(j not in KNOWN for j in n)),
        ("more than once", len(set(n)) != len(n)),
        ("positions", len(pos) != len(n)),
        ("velocities", len(vel) not in (0, len(n))),
        ("lacks the planned joint", any(j not in n for j in JOINTS)),
        ("joint_states.position", not _finite(pos)),
        ("joint_states.velocity", not _finite(vel))] if fault]
    s = _taken_or_named(lambda: joint_state_to_joints(JointState(name=n, position=pos, velocity=vel), JOINTS, KNOWN),
                        faults)
    if s is not None:
        assert s.positions.shape == s.velocities.shape == (3,)
        np.testing.assert_array_equal(s.positions, [pos[n.index(j)] for j in JOINTS])     # by name
        assert np.isfinite(s.positions).all() and np.isfinite(s.velocities).all()


@settings(max_examples=300, deadline=None)
@given(frames, st.lists(floats, min_size=13, max_size=13))
def test_an_odometry_is_taken_as_the_base_or_rejected_naming_its_fault(frame, v):
    msg = Odometry()
    msg.header.frame_id = frame
    p, o, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = v[:7]
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = v[7:]
    quaternion = [v[6], *v[3:6]]
    faults = [text for text, fault in [
        (f"frame '{frame}'", frame != "world"),
        ("odom.pose.position", not _finite(v[:3])),
        ("odom.pose.orientation", not _finite(quaternion) or _not_unit(quaternion)),
        ("odom.twist.linear", not _finite(v[7:10])),
        ("odom.twist.angular", not _finite(v[10:]))] if fault]
    b = _taken_or_named(lambda: odometry_to_base(msg, "world"), faults)
    if b is not None:
        assert abs(np.linalg.norm(b.quaternion) - 1.0) < 1e-12
        for a in (b.position, b.linear_velocity, b.angular_velocity):
            assert a.shape == (3,) and np.isfinite(a).all()


@settings(max_examples=300, deadline=None)
@given(frames, st.lists(floats, min_size=7, max_size=7))
def test_a_goal_is_taken_in_the_world_frame_or_rejected_naming_its_fault(frame, v):
    msg = PoseStamped()
    msg.header.frame_id = frame
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = v
    quaternion = [v[6], *v[3:6]]
    faults = [text for text, fault in [
        (f"frame '{frame}'", frame != "world"),
        ("goal_pose.position", not _finite(v[:3])),
        ("goal_pose.orientation", not _finite(quaternion) or _not_unit(quaternion))] if fault]
    goal = _taken_or_named(lambda: goal_from_pose(msg, "world"), faults)
    if goal is not None:
        x, y, yaw = goal
        assert (x, y) == (v[0], v[1]) and math.isfinite(yaw) and -math.pi <= yaw <= math.pi
