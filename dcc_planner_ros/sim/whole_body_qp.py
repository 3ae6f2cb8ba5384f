"""The inner whole-body QP controller: the consumer the planner's references are for.

At each control step, one QP over the joint accelerations a (the base's too) and the contact
points' forces f, with the joint torques eliminated, tau = M_s a + h_s - J_s^T f:

* equalities: the floating base's dynamics M_B a + h_B = J_B^T f (its 6 rows, no actuation), each
  stance foot's spatial acceleration J_foot a + J'_foot v = -K_d J_foot v (rigid contact), and no
  force on a swinging foot's points;
* inequalities: each point's friction pyramid |f_x|, |f_y| <= mu f_z and f_z >= 0, and the joints'
  torque limits;
* tasks, weighted: the CoM's acceleration to its reference (feed-forward and PD), the base's
  orientation, the joints to their positions and velocities, the forces to the planned ones, a
  swinging foot to its place.

The dynamics terms are Pinocchio's, on the simulation's own rigid-body model
(:func:`physics_model.bounded_inertias` with the simulation's armature), so that the controller and
MuJoCo integrate the same robot. The QPs are proxsuite's dense solver, one per contact mode
(the sizes differ), warm-started from the previous step's solution.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from proxsuite import proxqp

from ..core.planning.planner_state import balanced_forces
from ..core.model.robot_model import RobotModel
from .physics_model import bounded_inertias

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
LOCAL = pin.ReferenceFrame.LOCAL


@dataclass
class WholeBodyGains:
    """Task weights and feedback gains of the controller.

    The CoM weighs 1000 and the posture 0.1: the plan's joints are the posture the controller falls
    back on, its CoM and momentum what it must give, since the next plan starts from them. Tracking
    the 1 m walk's plans open loop (40 cycles), a posture weight of 10 against a CoM weight of 100
    braked the CoM in double support before each lift-off (a horizontal force of -37 N where the
    plan has +2 N; with the CoM task alone the momentum followed the plan's): the linear momentum
    was 2.59 kg m/s RMS off the plan's at the windows' ends, 0.55 at 0.1 and 1000, the joints 0.047
    rad RMS off instead of 0.018; in the closed loop the warm solves from the simulated states then
    mostly converged and the walk reached its goal (docs/design.md, "The whole walk in physics").
    The base's orientation weighs 100. CoM gains of 20 and 5 instead of 100 and 20 let a standing
    iCub's base drift 4.5 cm in 5 s."""

    com_weight: float = 1000.0
    com_kp: float = 100.0
    com_kd: float = 20.0
    momentum_weight: float = 10.0
    momentum_kp: float = 20.0
    base_weight: float = 100.0
    base_kp: float = 100.0
    base_kd: float = 20.0
    posture_weight: float = 0.1
    posture_kp: float = 100.0
    posture_kd: float = 20.0
    force_weight: float = 1e-3
    swing_weight: float = 100.0
    swing_kp: float = 400.0
    swing_kd: float = 40.0
    contact_kd: float = 10.0
    friction: float = 0.5


@dataclass
class WholeBodyReference:
    """What the controller tracks at one instant (the planner's references, interpolated).

    Joints in the model's order (``RobotModel.model_joint_names``); forces (3, n_c) per contact
    point, world; a foot not in ``stance`` is tracked to ``foot_placement`` with ``foot_velocity``
    (6: linear, angular, world-aligned)."""

    joints: np.ndarray
    joint_velocities: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    forces: np.ndarray
    stance: dict
    base_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    com_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    joint_accelerations: np.ndarray | None = None
    foot_placement: dict = field(default_factory=dict)
    foot_velocity: dict = field(default_factory=dict)
    angular_momentum: np.ndarray | None = None       # about the CoM, world [kg m^2/s]
    angular_momentum_rate: np.ndarray = field(default_factory=lambda: np.zeros(3))


class WholeBodyQP:
    """Torques from the state (q, v) and a reference, one QP a control step."""

    def __init__(self, robot: RobotModel, armature: float = 0.0, gains: WholeBodyGains | None = None):
        self.robot = robot
        self.gains = gains or WholeBodyGains()
        model = bounded_inertias(robot.model)
        model.armature[6:] = armature
        self.corner_frames = []
        for i, cp in enumerate(robot.contact_points):
            sole = model.frames[model.getFrameId(robot.foot_frames[cp.foot])]
            self.corner_frames.append(model.addFrame(pin.Frame(
                f"contact_{cp.name}", sole.parentJoint, sole.placement * pin.SE3(np.eye(3), cp.position),
                pin.FrameType.OP_FRAME)))
        self.model, self.data = model, model.createData()
        self.foot_frame_ids = {foot: model.getFrameId(frame) for foot, frame in robot.foot_frames.items()}
        self.feet_index = {foot: [i for i, cp in enumerate(robot.contact_points) if cp.foot == foot]
                           for foot in ("left", "right")}
        self.nv, self.nc = model.nv, len(robot.contact_points)
        self.n = self.nv - 6
        effort = np.asarray(model.effortLimit[6:], dtype=float)
        self.torque_limit = np.where(np.isfinite(effort) & (effort > 0), effort, 1e4)
        self._qps: dict = {}
        self.last_status = ""
        self.resolved = 0           # QPs solved a second time, afresh, after a failed warm-started solve

    def _qp(self, n_eq: int, n_in: int, key) -> tuple[proxqp.dense.QP, bool]:
        """The QP of a contact mode, and whether it is new (to be initialised rather than updated)."""
        qp = self._qps.get(key)
        if qp is None:
            qp = proxqp.dense.QP(self.nv + 3 * self.nc, n_eq, n_in)
            qp.settings.eps_abs = 1e-6
            qp.settings.verbose = False
            self._qps[key] = qp
            return qp, True
        return qp, False

    def torques(self, q: np.ndarray, v: np.ndarray, ref: WholeBodyReference) -> tuple[np.ndarray, np.ndarray]:
        """(joint torques (n), contact forces (3, n_c)) for the state (q, v) under `ref`."""
        m, d, g = self.model, self.data, self.gains
        nv, nc = self.nv, self.nc
        pin.computeAllTerms(m, d, q, v)
        M = np.triu(d.M) + np.triu(d.M, 1).T
        h = d.nle.copy()
        J_com = d.Jcom.copy()
        if ref.angular_momentum is not None:
            dAg = pin.computeCentroidalMapTimeVariation(m, d, q, v)
            A_ang, drift_ang, L = d.Ag[3:].copy(), dAg[3:] @ v, d.hg.angular.copy()
        pin.forwardKinematics(m, d, q, v, np.zeros(nv))     # drift accelerations (a = 0)
        pin.updateFramePlacements(m, d)
        pin.centerOfMass(m, d, q, v, np.zeros(nv))
        com, com_vel, com_drift = d.com[0].copy(), d.vcom[0].copy(), d.acom[0].copy()
        Jc = np.vstack([pin.getFrameJacobian(m, d, fid, LWA)[:3] for fid in self.corner_frames])   # (3 n_c, nv)

        nx = nv + 3 * nc
        A_rows, b_rows = [], []
        # the base's dynamics (its 6 rows): M_B a - J_B^T f = -h_B
        A_rows.append(np.hstack([M[:6], -Jc[:, :6].T]))
        b_rows.append(-h[:6])
        for foot, fid in self.foot_frame_ids.items():
            idx = self.feet_index[foot]
            if ref.stance[foot]:        # rigid contact: the sole's spatial acceleration damped to rest
                J = pin.getFrameJacobian(m, d, fid, LOCAL)
                drift = pin.getFrameAcceleration(m, d, fid, LOCAL).vector
                A_rows.append(np.hstack([J, np.zeros((6, 3 * nc))]))
                b_rows.append(-drift - g.contact_kd * (J @ v))
            else:                       # no force on a foot in the air
                sel = np.zeros((3 * len(idx), nx))
                for r, i in enumerate(idx):
                    sel[3 * r:3 * r + 3, nv + 3 * i:nv + 3 * i + 3] = np.eye(3)
                A_rows.append(sel)
                b_rows.append(np.zeros(3 * len(idx)))
        A, b = np.vstack(A_rows), np.concatenate(b_rows)

        # friction pyramids (5 rows a point) and torque limits
        mu = g.friction
        pyramid = np.array([[1, 0, -mu], [-1, 0, -mu], [0, 1, -mu], [0, -1, -mu], [0, 0, -1.0]])
        C_f = np.zeros((5 * nc, nx))
        for i in range(nc):
            C_f[5 * i:5 * i + 5, nv + 3 * i:nv + 3 * i + 3] = pyramid
        C_tau = np.hstack([M[6:], -Jc[:, 6:].T])
        C = np.vstack([C_f, C_tau])
        lo = np.concatenate([np.full(5 * nc, -1e20), -self.torque_limit - h[6:]])
        hi = np.concatenate([np.zeros(5 * nc), self.torque_limit - h[6:]])

        # tasks: 1/2 w |T x - t|^2
        H = 1e-6 * np.eye(nx)
        c = np.zeros(nx)

        def task(T, t, w):
            nonlocal H, c
            H += w * T.T @ T
            c -= w * T.T @ t

        a_com = ref.com_acceleration + g.com_kp * (ref.com - com) + g.com_kd * (ref.com_velocity - com_vel)
        task(np.hstack([J_com, np.zeros((3, 3 * nc))]), a_com - com_drift, g.com_weight)
        if ref.angular_momentum is not None:     # the centroidal angular momentum: A_ang a + A'_ang v = L'
            L_rate = ref.angular_momentum_rate + g.momentum_kp * (ref.angular_momentum - L)
            task(np.hstack([A_ang, np.zeros((3, 3 * nc))]), L_rate - drift_ang, g.momentum_weight)
        R = d.oMi[1].rotation
        omega = v[3:6]
        a_rot = g.base_kp * pin.log3(R.T @ ref.base_rotation) - g.base_kd * omega
        T = np.zeros((3, nx))
        T[:, 3:6] = np.eye(3)
        task(T, a_rot, g.base_weight)
        s, s_dot = q[7:], v[6:]
        a_s = g.posture_kp * (ref.joints - s) + g.posture_kd * (ref.joint_velocities - s_dot)
        if ref.joint_accelerations is not None:
            a_s = a_s + ref.joint_accelerations
        T = np.zeros((self.n, nx))
        T[:, 6:nv] = np.eye(self.n)
        task(T, a_s, g.posture_weight)
        T = np.zeros((3 * nc, nx))
        T[:, nv:] = np.eye(3 * nc)
        task(T, np.asarray(ref.forces, dtype=float).T.ravel(), g.force_weight)
        for foot, fid in self.foot_frame_ids.items():
            if ref.stance[foot] or foot not in ref.foot_placement:
                continue
            J = pin.getFrameJacobian(m, d, fid, LWA)
            drift = pin.getFrameClassicalAcceleration(m, d, fid, LWA).vector
            oMf = d.oMf[fid]
            target = ref.foot_placement[foot]
            err = np.concatenate([target.translation - oMf.translation,
                                  oMf.rotation @ pin.log3(oMf.rotation.T @ target.rotation)])
            vel = pin.getFrameVelocity(m, d, fid, LWA).vector
            a_sw = g.swing_kp * err + g.swing_kd * (ref.foot_velocity.get(foot, np.zeros(6)) - vel)
            task(np.hstack([J, np.zeros((6, 3 * nc))]), a_sw - drift, g.swing_weight)

        key = tuple(bool(ref.stance[f]) for f in ("left", "right"))
        qp, new = self._qp(A.shape[0], C.shape[0], key)
        if new:
            qp.init(H, c, A, b, C, lo, hi)
        else:
            qp.settings.initial_guess = proxqp.WARM_START_WITH_PREVIOUS_RESULT
            qp.update(H, c, A, b, C, lo, hi)
        qp.solve()
        if qp.results.info.status != proxqp.PROXQP_SOLVED:
            # proxsuite's infeasibility test, warm-started from the previous step's solution, fires on
            # QPs that are feasible (measured on the 1 m walk: 9 of 4400 steps, each a torque spike
            # that unloaded the stance foot for a step); solved afresh from no guess they converge
            del self._qps[key]
            qp, _ = self._qp(A.shape[0], C.shape[0], key)
            qp.init(H, c, A, b, C, lo, hi)
            qp.solve()
            self.resolved += 1
        self.last_status = str(qp.results.info.status)
        x = qp.results.x
        a, f = x[:nv], x[nv:]
        tau = M[6:] @ a + h[6:] - Jc[:, 6:].T @ f
        return np.clip(tau, -self.torque_limit, self.torque_limit), f.reshape(nc, 3).T

    def standing_reference(self, q: np.ndarray) -> WholeBodyReference:
        """Standing still at q: its joints and CoM, the weight on the points nearest to equal shares
        with no moment about the CoM (as the planner's standing forces, eq. 39 with h' = 0)."""
        m, d = self.model, self.data
        com = pin.centerOfMass(m, d, q).copy()
        pin.framesForwardKinematics(m, d, q)
        points = np.array([d.oMf[fid].translation for fid in self.corner_frames]).T     # (3, n_c)
        return WholeBodyReference(joints=q[7:].copy(), joint_velocities=np.zeros(self.n), com=com,
                                  com_velocity=np.zeros(3), forces=balanced_forces(points, com, self.robot.mass),
                                  stance={"left": True, "right": True}, base_rotation=d.oMi[1].rotation.copy())
