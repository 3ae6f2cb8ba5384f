"""The task costs of one interval, eqs. (57)-(68), each a named residual (ROS-free).

Every cost but the ground term is 1/2 w |r|^2 of a residual r that one function here builds from
CasADi expressions; the OCP (ocp.py) weights and sums them, and stacks the weighted residuals for
the Gauss-Newton Hessian J_r^T J_r. They read the interval's state and control and its end state
(the next knot, or its Euler prediction: horizon.interval_end).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .complementarity import lowest_point_weights
from ..model.robot_model import STANDARD_GRAVITY


def centroid(points):
    """The mean of the contact points (3 x n_c): where (57) reads the robot."""
    return ca.sum2(points) / points.shape[1]


def centroid_residual(centroid_end, target):
    """(57): the contact points' centroid (x, y) at the target p*."""
    return centroid_end[0:2] - target


def com_velocity_residual(h_end, mass: float, com_velocity, travel_cs, axes):
    """(58): the CoM velocity h^p / m at x'*, in the axes of the direction of travel (cos, sin),
    weighted along, across and vertically by W_v (axes)."""
    c, s = travel_cs[0], travel_cs[1]
    R_travel = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
    return ca.sqrt(ca.DM(axes)) * (R_travel.T @ (h_end[0:3] - mass * com_velocity))


def foot_yaw_residual(R_left, R_right, yaw_cs, yaw_cs_right=None):
    """(59)-(61): each sole's x axis along its heading gamma* (cos, sin), its y axis across it; the
    right sole's gamma* is `yaw_cs_right` if given, else both feet's is `yaw_cs`."""
    r = []
    for R, cs in ((R_left, yaw_cs), (R_right, yaw_cs if yaw_cs_right is None else yaw_cs_right)):
        c, s = cs[0], cs[1]
        l_o, l_perp = R[0:2, 0], R[0:2, 1]
        r += [-s * l_o[0] + c * l_o[1], c * l_perp[0] + s * l_perp[1]]
    return ca.vertcat(*r)


def frame_residual(R_ref, R_frame):
    """(62): quat(R*^T R) - I_q, the kept frame's orientation error as a quaternion."""
    R_err = R_ref.T @ R_frame
    q_w = 0.5 * ca.sqrt(ca.fmax(1 + ca.trace(R_err), 1e-9))
    q_v = ca.vertcat(R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]) / (4 * q_w)
    return ca.vertcat(q_w - 1, q_v)


def force_distribution_residual(f, feet_index: dict):
    """(64), alpha = 1/n_p: each point's force at its foot's mean. The forces acting during the
    interval (those at its start): the last knot's act on no interval, and a cost on them alone
    would leave them free to leave the weight."""
    r = []
    for idx in feet_index.values():
        total = ca.sum2(f[:, idx])
        r += [f[:, i] - total / len(idx) for i in idx]
    return ca.vertcat(*r)


def joint_residual(u_s, s_end, posture, gain: float):
    """(65): joint velocities towards the posture, u_s + k (s - s*)."""
    return u_s + gain * (s_end - ca.DM(posture))


def swing_residual(heights, planar_rates, swing_height: float):
    """(66) per contact point: its planar velocity weighted by its height off the swing height."""
    return ca.vertcat(*[(heights[i] - swing_height) * planar_rates[0:2, i] for i in range(heights.shape[0])])


def foot_swing_residual(heights, u_foot, feet_index: dict, swing_height: float):
    """(66) on each foot's planar twist control, as on its n_p points' controls moving with it, at
    its lowest points' height (complementarity.lowest_point_weights)."""
    return ca.vertcat(*[np.sqrt(len(idx)) * (ca.dot(lowest_point_weights(heights[idx]), heights[idx])
                                             - swing_height) * u_foot[:, j]
                        for j, idx in enumerate(feet_index.values())])


def capture_point_residual(com, h, points, f, mass: float, lead_velocity):
    """The instantaneous capture point x + x'/omega, omega = sqrt(g / x_z), at lead_velocity / omega
    ahead of the centre of pressure (not in the report, which leaves the horizon's end open: a
    terminal cost, so that no plan ends falling). With lead_velocity = 0 the plan ends where the
    robot could stop; with (58)'s x'* it ends as a walk at x'* goes on, the capture point as far
    ahead of the centre of pressure as that walk's (x' = omega (xi - p) of the linear pendulum)."""
    omega0 = ca.sqrt(STANDARD_GRAVITY / ca.fmax(com[2], 0.05))
    cop = ca.mtimes(points[0:2, :], f[2, :].T) / ca.fmax(ca.sum2(f[2, :]), 1.0)
    return com[0:2] + (h[0:2] / mass - lead_velocity) / omega0 - cop


def support_residual(settle, com_end, centroid_end):
    """Near the goal (settle > 0) the CoM over the mean contact point: the walk ends standing on both
    feet (an addition to the report; measured, TALOS ended on one foot, the other down unloaded)."""
    return ca.sqrt(settle) * (com_end[0:2] - centroid_end[0:2])


def ground_heights(points_end):
    """The ground term's value: the contact points' heights, linear (heights are >= 0, (48)), since a
    quadratic's gradient vanishes near the ground; measured, a TALOS foot then sank from 2.7 cm to
    0.3 cm in 4 s unloaded (an addition to the report, faded in near the goal by settle). Not a
    squared residual: the OCP weights it as it is."""
    return ca.sum2(points_end[2, :])
