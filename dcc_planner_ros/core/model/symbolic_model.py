"""CasADi twins of the robot's kinematics: CoM, centroidal momentum, CMM, feet (eqs. 33-34, 44-46).

The ``pin`` wheel has no ``pinocchio.casadi``, so the expressions are built
here by walking the Pinocchio model: its parents, joint placements, joint
types and axes, body inertias and frames. Every function takes the planner's
variables ``p_B`` (3), ``rho_B`` (4, quaternion w, x, y, z) and ``s`` (n, in the
config's joint order). Velocities follow Pinocchio's convention: ``nu = (v_B,
omega_B, s')`` with the base's linear and angular velocity in the base frame.

``dcc-planner model-check`` compares every output with Pinocchio's own numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
import pinocchio as pin

from .robot_model import RobotModel

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
         "JointModelRZ": (0.0, 0.0, 1.0)}


def skew(v):
    """[v]x, so that skew(a) @ b = a x b."""
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]),
                      ca.horzcat(-v[1], v[0], 0))


def rotation_from_quat(rho):
    """R(rho) for a unit quaternion rho = (w, x, y, z); symbolic twin of robot_model.rotation_from_quat."""
    w, x, y, z = rho[0], rho[1], rho[2], rho[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def quat_rate_map(rho):
    """G(rho) of eq. (35) as corrected (the report's errata): omega_B = 2 G(rho) rho' (eq. 36)."""
    w, x, y, z = rho[0], rho[1], rho[2], rho[3]
    return ca.vertcat(ca.horzcat(-x, w, z, -y), ca.horzcat(-y, -z, w, x), ca.horzcat(-z, y, -x, w))


def axis_rotation(axis: np.ndarray, angle):
    """Rodrigues' rotation about a fixed unit axis (entries as small as 1e-9 kept exactly)."""
    K = ca.DM(pin.skew(axis))
    return ca.DM.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * (K @ K)


@dataclass
class _Kinematics:
    """World placements of every joint and frame, and spatial velocities, as SX."""

    R: list
    o: list
    omega: list
    v_o: list


class SymbolicModel:
    """Named CasADi functions of the robot's kinematics and centroidal momentum."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        m = robot.model
        n = robot.n_joints
        self.p_B = ca.SX.sym("p_B", 3)
        self.rho_B = ca.SX.sym("rho_B", 4)
        self.s = ca.SX.sym("s", n)
        self.nu = ca.SX.sym("nu", 6 + n)  # (v_B, omega_B, s') in the base frame, config joint order
        # s and s' in the model's joint order
        s_model = [None] * n
        sd_model = [None] * n
        for j, k in enumerate(robot.joint_index):
            s_model[k] = self.s[j]
            sd_model[k] = self.nu[6 + j]
        self._kin = self._forward(s_model, sd_model)
        self._m = m

    # ------------------------------------------------------------------ the tree walk
    def _forward(self, s_model, sd_model) -> _Kinematics:
        m = self.robot.model
        R_B = rotation_from_quat(self.rho_B)
        R = [ca.SX.eye(3)] * m.njoints
        o = [ca.SX.zeros(3)] * m.njoints
        omega = [ca.SX.zeros(3)] * m.njoints
        v_o = [ca.SX.zeros(3)] * m.njoints
        for i in range(1, m.njoints):
            joint = m.joints[i]
            kind = joint.shortname()
            placement = m.jointPlacements[i]
            parent = m.parents[i]
            if kind == "JointModelFreeFlyer":
                if parent != 0 or not placement.isIdentity():
                    raise ValueError("the free-flyer must be the root joint, at the identity")
                R[i], o[i] = R_B, self.p_B
                omega[i] = R_B @ self.nu[3:6]
                v_o[i] = R_B @ self.nu[0:3]
                continue
            if kind in _AXES:
                axis = np.array(_AXES[kind])
            elif kind == "JointModelRevoluteUnaligned":
                axis = np.array(joint.extract().axis, dtype=float)
            else:
                raise ValueError(f"joint '{m.names[i]}' of type {kind} is not supported")
            k = joint.idx_q - 7
            R_pl = ca.DM(placement.rotation)
            t_pl = ca.DM(placement.translation)
            o[i] = o[parent] + R[parent] @ t_pl
            R_pre = R[parent] @ R_pl
            R[i] = R_pre @ axis_rotation(axis, s_model[k])
            # revolute joint: the joint origin moves with the parent, the body turns about R_pre a
            v_o[i] = v_o[parent] + ca.cross(omega[parent], o[i] - o[parent])
            omega[i] = omega[parent] + (R_pre @ ca.DM(axis)) * sd_model[k]
        return _Kinematics(R, o, omega, v_o)

    # ------------------------------------------------------------------ expressions
    @cached_property
    def com_expr(self):
        """x = CoM(p_B, rho_B, s), eq. (33)/(45): the mass-weighted mean of the bodies' CoMs."""
        m, k = self._m, self._kin
        total = 0
        for i in range(1, m.njoints):
            inertia = m.inertias[i]
            total = total + inertia.mass * (k.o[i] + k.R[i] @ ca.DM(inertia.lever))
        return total / self.robot.mass

    @cached_property
    def momentum_expr(self):
        """h = (h^p, h^w) = J_CMM nu, eqs. (6), (34): linear and angular momentum about the CoM, world axes."""
        m, k = self._m, self._kin
        x = self.com_expr
        h_lin = 0
        h_ang = 0
        for i in range(1, m.njoints):
            inertia = m.inertias[i]
            if inertia.mass == 0:
                continue
            c = k.o[i] + k.R[i] @ ca.DM(inertia.lever)
            v_c = k.v_o[i] + ca.cross(k.omega[i], c - k.o[i])
            h_lin = h_lin + inertia.mass * v_c
            I_world = k.R[i] @ ca.DM(inertia.inertia) @ k.R[i].T
            h_ang = h_ang + inertia.mass * ca.cross(c - x, v_c) + I_world @ k.omega[i]
        return ca.vertcat(h_lin, h_ang)

    def frame_expr(self, frame: str):
        """(position, rotation) of a frame in the world, as SX."""
        m, k = self._m, self._kin
        f = m.frames[m.getFrameId(frame)]
        j = f.parentJoint
        R_f = k.R[j] @ ca.DM(f.placement.rotation)
        p_f = k.o[j] + k.R[j] @ ca.DM(f.placement.translation)
        return p_f, R_f

    @cached_property
    def contact_points_expr(self):
        """World positions of all contact points, 3 x n_c (eq. 44): p_i = H_foot p_i^foot."""
        cols = []
        feet = {foot: self.frame_expr(frame) for foot, frame in self.robot.foot_frames.items()}
        for cp in self.robot.contact_points:
            p_f, R_f = feet[cp.foot]
            cols.append(p_f + R_f @ ca.DM(cp.position))
        return ca.horzcat(*cols)

    # ------------------------------------------------------------------ named functions
    @cached_property
    def com(self) -> ca.Function:
        """CoM(p_B, rho_B, s) -> com (3)."""
        return ca.Function("com", [self.p_B, self.rho_B, self.s], [self.com_expr],
                           ["p_B", "rho_B", "s"], ["com"])

    @cached_property
    def centroidal_momentum(self) -> ca.Function:
        """h(p_B, rho_B, s, nu) -> h (6): J_CMM nu without forming the matrix."""
        return ca.Function("centroidal_momentum", [self.p_B, self.rho_B, self.s, self.nu],
                           [self.momentum_expr], ["p_B", "rho_B", "s", "nu"], ["h"])

    @cached_property
    def cmm(self) -> ca.Function:
        """J_CMM(p_B, rho_B, s) -> 6 x (6+n), Pinocchio's centroidal map with joints in config order."""
        J = ca.jacobian(self.momentum_expr, self.nu)  # exact: h is linear in nu
        return ca.Function("cmm", [self.p_B, self.rho_B, self.s], [J], ["p_B", "rho_B", "s"], ["cmm"])

    @cached_property
    def feet(self) -> ca.Function:
        """Foot frames' placements: (p_left, R_left, p_right, R_right)."""
        pl, Rl = self.frame_expr(self.robot.foot_frames["left"])
        pr, Rr = self.frame_expr(self.robot.foot_frames["right"])
        return ca.Function("feet", [self.p_B, self.rho_B, self.s], [pl, Rl, pr, Rr],
                           ["p_B", "rho_B", "s"], ["p_left", "R_left", "p_right", "R_right"])

    @cached_property
    def contact_positions(self) -> ca.Function:
        """Contact points' world positions, 3 x n_c, eq. (44)."""
        return ca.Function("contact_positions", [self.p_B, self.rho_B, self.s],
                           [self.contact_points_expr], ["p_B", "rho_B", "s"], ["p"])

    @cached_property
    def contact_heights_jacobian(self) -> ca.Function:
        """The contact points' heights (n_c) and their Jacobian (n_c x n) in the joints s."""
        z = self.contact_points_expr[2, :].T
        return ca.Function("contact_heights_jacobian", [self.p_B, self.rho_B, self.s], [z, ca.jacobian(z, self.s)],
                           ["p_B", "rho_B", "s"], ["z", "dz_ds"])

    @cached_property
    def frame_rotation(self) -> ca.Function:
        """Rotation of the orientation-task frame (eq. 62)."""
        _, R = self.frame_expr(self.robot.settings.orientation_frame)
        return ca.Function("frame_rotation", [self.p_B, self.rho_B, self.s], [R],
                           ["p_B", "rho_B", "s"], ["R"])

    @cached_property
    def kinematics(self) -> ca.Function:
        """Everything the OCP needs at a knot in one function: CoM, h, contact points."""
        return ca.Function("kinematics", [self.p_B, self.rho_B, self.s, self.nu],
                           [self.com_expr, self.momentum_expr, self.contact_points_expr],
                           ["p_B", "rho_B", "s", "nu"], ["com", "h", "p"])
