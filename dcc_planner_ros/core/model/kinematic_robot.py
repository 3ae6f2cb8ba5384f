"""The kinematic robot of ``walk`` and of the mock robot: a floating base and joints that follow
a plan's velocities (ROS-free).

Both integrate the base twist and the joint velocities of the plan, piecewise constant over each
interval, by the planner's own forward Euler: p_B' = R(rho) v_B (41), rho' = u_rho (42),
s' = s_dot (43), the quaternion re-normalised after each step. ``walk`` carries the rest of the
planner state (forces, centroidal momentum, CoM) by the OCP's dynamics (37)-(40) beside it; the mock
robot publishes the pose and the velocities, from which the node estimates the rest.
"""

from __future__ import annotations

import numpy as np

from .robot_model import quat_rate_map, rotation_from_quat


def quaternion_rate(rho: np.ndarray, omega_B: np.ndarray) -> np.ndarray:
    """rho' of a unit quaternion turning at omega_B (base frame): the inverse of (36), G G^T = I."""
    return 0.5 * quat_rate_map(rho).T @ np.asarray(omega_B, dtype=float)


class KinematicRobot:
    """Base position p_B, quaternion rho (w, x, y, z) and joint positions s, stepped by Euler."""

    def __init__(self, p_B, rho, s):
        self.p_B, self.rho, self.s = (np.array(v, dtype=float) for v in (p_B, rho, s))

    def step(self, h: float, v_B, u_rho, s_dot) -> None:
        """h seconds under a base velocity v_B (base frame), quaternion rate u_rho, joint velocities."""
        R, v = rotation_from_quat(self.rho), np.asarray(v_B, dtype=float)
        # R v summed term by term in the order of the OCP's own product (CasADi's mtimes), so that walk's
        # robot moves exactly as the plan's Euler step (37)-(43) does, to the last bit
        self.p_B = self.p_B + h * (R[:, 0] * v[0] + R[:, 1] * v[1] + R[:, 2] * v[2])               # (41)
        rho = self.rho + h * np.asarray(u_rho, dtype=float)                                       # (42)
        self.rho = rho / np.linalg.norm(rho)
        self.s = self.s + h * np.asarray(s_dot, dtype=float)                                       # (43)

    def step_twist(self, h: float, v_B, omega_B, s_dot) -> None:
        """The same step under a base twist (v_B, omega_B), both in the base frame."""
        self.step(h, v_B, quaternion_rate(self.rho, omega_B), s_dot)
