"""The kinematic robot of walk and the mock robot (core.kinematic_robot): the planner's Euler step
of (41)-(43), and a base twist turned into the quaternion rate (36) takes."""

import numpy as np
import pytest

from dcc_planner_ros.core.model.kinematic_robot import KinematicRobot, quaternion_rate
from dcc_planner_ros.core.planning.references import yaw_of
from dcc_planner_ros.core.model.robot_model import quat_rate_map, rotation_from_quat


def test_the_quaternion_rate_of_a_twist_gives_the_twist_back():
    rng = np.random.default_rng(4)
    for _ in range(20):
        rho = rng.normal(size=4)
        rho /= np.linalg.norm(rho)
        omega = rng.normal(size=3)
        u_rho = quaternion_rate(rho, omega)
        np.testing.assert_allclose(2 * quat_rate_map(rho) @ u_rho, omega, atol=1e-12)     # (36)
        assert abs(rho @ u_rho) < 1e-12         # tangent: the norm does not change to first order


def test_a_turning_walking_base_follows_the_twist():
    """1 s at 0.4 m/s forward (base frame) while turning at 0.5 rad/s, in 100 steps: the heading is
    0.5 rad and the base has gone along the arc, to the Euler step's first order."""
    robot = KinematicRobot([0.0, 0.0, 0.6], [1.0, 0.0, 0.0, 0.0], np.zeros(3))
    h, v, w = 0.01, 0.4, 0.5
    for _ in range(100):
        robot.step_twist(h, [v, 0.0, 0.0], [0.0, 0.0, w], [0.1, 0.0, -0.2])
    assert np.linalg.norm(robot.rho) == pytest.approx(1.0)
    assert yaw_of(rotation_from_quat(robot.rho)) == pytest.approx(w * 1.0, abs=1e-5)
    arc = np.array([v / w * np.sin(w), v / w * (1 - np.cos(w)), 0.6])
    np.testing.assert_allclose(robot.p_B, arc, atol=2e-3)
    np.testing.assert_allclose(robot.s, [0.1, 0.0, -0.2])
