"""The robot's physics model in MuJoCo, built from the planner's own Pinocchio model.

One MuJoCo body per joint of :attr:`RobotModel.model`, the reduced model the planner uses (the
locked joints' links are merged into their parents by Pinocchio, as the planner sees them), so the
two never disagree:

* the kinematic tree: each body at its joint's placement in the parent's frame, a free joint at
  the base and a hinge about each joint's axis, with its position limits;
* masses and inertias: each body's mass, centre of mass and rotational inertia about it. MuJoCo
  asks for positive principal inertias, and some URDF links have none (iCub's right leg); those
  are bounded below by ``MIN_INERTIA`` (MuJoCo's ``compiler.boundinertia``), the one difference;
* a motor per joint (with a rotor inertia, ``armature``, that the controller's model has too), its
  torque bounded by the URDF's effort limit where the URDF gives one;
* a box under each sole matching the planner's contact rectangle (``robot.foot_length``,
  ``foot_width``, ``foot_offset_x``), whose bottom face's corners are the planner's contact points.
  The URDF's meshes are not loaded (MuJoCo reads no .dae): primitive collision geometry only.

Conventions (tested against Pinocchio in ``test/test_physics_model.py``): MuJoCo's ``qpos`` is
(p_B, quaternion (w, x, y, z), joints in the model's order) where Pinocchio's ``q`` stores the
quaternion as (x, y, z, w); MuJoCo's free-joint velocity is (base linear velocity in the world
frame, angular velocity in the base frame), Pinocchio's both in the base frame.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from ..core.model.robot_model import (GRAVITY, RobotModel, quat_from_rotation, quat_wxyz_to_xyzw, quat_xyzw_to_wxyz,
                                rotation_from_quat)

MIN_INERTIA = 1e-6
"""Lower bound on each body's principal inertias [kg m^2] (links the URDF gives none)."""
SOLE_THICKNESS = 0.01
"""Height of each foot's collision box [m], above the sole plane (its bottom face is the sole)."""
SOLE_TIME_CONSTANT = 0.004
"""The sole contacts' stiffness as MuJoCo's solref time constant [s], critically damped (MuJoCo's
default is 0.02): four control steps. At the default a loaded sole sank 0.4 mm and rolled 0.2 mm
across its length with its centre of pressure, leaving loaded points below and above the ground,
an estimate from which the planner's first interval has no feasible plan (docs/design.md)."""
SOLE_IMPEDANCE = [0.99, 0.999, 0.001, 0.5, 2.0]
"""The sole contacts' solimp (MuJoCo's default starts at 0.9, 0.95): with SOLE_TIME_CONSTANT, a
standing iCub's soles sink 0.09-0.1 mm and roll 0.01 mm across their length."""


def bounded_inertias(model: pin.Model) -> pin.Model:
    """A copy of a Pinocchio model with each body's principal inertias bounded below by
    ``MIN_INERTIA``, as MuJoCo's ``compiler.boundinertia`` bounds them: the rigid-body model the
    simulation integrates, for a controller that computes its dynamics with Pinocchio."""
    bounded = model.copy()
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        eigenvalues, axes = np.linalg.eigh(inertia.inertia)
        if eigenvalues.min() < MIN_INERTIA:
            rotational = axes @ np.diag(np.maximum(eigenvalues, MIN_INERTIA)) @ axes.T
            bounded.inertias[i] = pin.Inertia(inertia.mass, inertia.lever, rotational)
    return bounded


def _hinge_axis(joint) -> np.ndarray:
    name = joint.shortname()
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return np.eye(3)["XYZ".index(name[-1])]
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(joint.extract().axis, dtype=float)
    raise ValueError(f"joint type {name} has no MuJoCo counterpart here (revolute joints only)")


class PhysicsModel:
    """A MuJoCo model and data of one robot, and the state conversions to and from Pinocchio's."""

    def __init__(self, robot: RobotModel, timestep: float = 0.001, friction: float = 1.0, armature: float = 0.0):
        self.robot = robot
        self.armature = armature
        m = robot.model
        mu = friction
        spec = mujoco.MjSpec()
        spec.modelname = robot.settings.name
        spec.compiler.degree = False
        spec.compiler.boundinertia = MIN_INERTIA
        spec.option.timestep = timestep
        spec.option.gravity = GRAVITY
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50, 50, 0.1],
                                friction=[mu, 0.005, 0.0001])
        bodies = {0: spec.worldbody}
        for i in range(1, m.njoints):
            joint, placement, inertia = m.joints[i], m.jointPlacements[i], m.inertias[i]
            body = bodies[m.parents[i]].add_body(name=m.names[i], pos=placement.translation,
                                                 quat=quat_from_rotation(placement.rotation))
            bodies[i] = body
            body.explicitinertial = True
            body.mass = inertia.mass
            body.ipos = inertia.lever
            I = inertia.inertia
            body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
            if joint.shortname() == "JointModelFreeFlyer":
                body.add_freejoint(name=m.names[i])
                continue
            iq, iv = joint.idx_q, joint.idx_v
            hinge = body.add_joint(name=m.names[i], type=mujoco.mjtJoint.mjJNT_HINGE, axis=_hinge_axis(joint))
            hinge.armature = armature           # the rotors' inertia, the same in the controller's model
            lo, hi = m.lowerPositionLimit[iq], m.upperPositionLimit[iq]
            if np.isfinite(lo) and np.isfinite(hi) and lo < hi:
                hinge.range = [lo, hi]
                hinge.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            motor = spec.add_actuator(name=m.names[i], target=m.names[i], trntype=mujoco.mjtTrn.mjTRN_JOINT)
            motor.set_to_motor()
            effort = m.effortLimit[iv]
            if np.isfinite(effort) and effort > 0:
                motor.forcerange = [-effort, effort]
                motor.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        s = robot.settings
        self.sole_geoms = {}
        for foot, frame in robot.foot_frames.items():
            f = m.frames[m.getFrameId(frame)]
            centre = f.placement * pin.SE3(np.eye(3), np.array([s.foot_offset_x, 0.0, SOLE_THICKNESS / 2]))
            name = f"{foot}_sole"
            bodies[f.parentJoint].add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
                                           size=[s.foot_length / 2, s.foot_width / 2, SOLE_THICKNESS / 2],
                                           pos=centre.translation, quat=quat_from_rotation(centre.rotation),
                                           friction=[mu, 0.005, 0.0001], solref=[SOLE_TIME_CONSTANT, 1.0], solimp=SOLE_IMPEDANCE)
            self.sole_geoms[foot] = name
        self.spec = spec
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.sole_geom_ids = {foot: self.model.geom(name).id for foot, name in self.sole_geoms.items()}

    # ------------------------------------------------------------------ state conversions
    @staticmethod
    def qpos_from_pin(q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return np.concatenate([q[:3], quat_xyzw_to_wxyz(q[3:7]), q[7:]])

    @staticmethod
    def pin_from_qpos(qpos: np.ndarray) -> np.ndarray:
        qpos = np.asarray(qpos, dtype=float)
        return np.concatenate([qpos[:3], quat_wxyz_to_xyzw(qpos[3:7]), qpos[7:]])

    @staticmethod
    def qvel_from_pin(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        qvel = np.array(v, dtype=float)
        qvel[:3] = rotation_from_quat(quat_xyzw_to_wxyz(q[3:7])) @ qvel[:3]
        return qvel

    @staticmethod
    def pin_from_qvel(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        v = np.array(qvel, dtype=float)
        v[:3] = rotation_from_quat(qpos[3:7]).T @ v[:3]
        return v

    def set_state(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """The simulation's state from a Pinocchio configuration (and velocity), forward-computed."""
        self.data.qpos[:] = self.qpos_from_pin(q)
        self.data.qvel[:] = 0.0 if v is None else self.qvel_from_pin(q, v)
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The simulation's (q, v) in Pinocchio's conventions."""
        return self.pin_from_qpos(self.data.qpos), self.pin_from_qvel(self.data.qpos, self.data.qvel)

    # ------------------------------------------------------------------ what the tests compare
    def total_mass(self) -> float:
        return float(mujoco.mj_getTotalmass(self.model))

    def com(self) -> np.ndarray:
        """The whole robot's centre of mass (the base body's subtree) [m], world."""
        return self.data.subtree_com[1].copy()

    def centroidal_momentum(self) -> np.ndarray:
        """h = (linear, angular about the CoM) [kg m/s, kg m^2/s], world axes, summed over MuJoCo's
        bodies from their own velocities and inertias."""
        m, d = self.model, self.data
        c = self.com()
        h = np.zeros(6)
        vel = np.zeros(6)
        for b in range(1, m.nbody):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)   # (w, v) at the body's CoM, world
            w, v = vel[:3], vel[3:]
            R = d.ximat[b].reshape(3, 3)
            I = R @ np.diag(m.body_inertia[b]) @ R.T
            p = m.body_mass[b] * v
            h[:3] += p
            h[3:] += I @ w + np.cross(d.xipos[b] - c, p)
        return h

    def sole_corners(self) -> dict[str, np.ndarray]:
        """Each sole box's bottom corners (4, 3) [m], world, in the planner's contact-point order
        (front-left, front-right, back-left, back-right)."""
        out = {}
        for foot, gid in self.sole_geom_ids.items():
            R, p = self.data.geom_xmat[gid].reshape(3, 3), self.data.geom_xpos[gid]
            hx, hy, hz = self.model.geom_size[gid]
            out[foot] = np.array([p + R @ [x, y, -hz] for x, y in ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy))])
        return out

    def sole_contact_forces(self) -> dict[str, np.ndarray]:
        """The ground's force on each sole box [N], world, summed over its contacts."""
        m, d = self.model, self.data
        out = {foot: np.zeros(3) for foot in self.sole_geom_ids}
        f6 = np.zeros(6)
        for i in range(d.ncon):
            con = d.contact[i]
            for foot, gid in self.sole_geom_ids.items():
                if gid in (con.geom1, con.geom2):
                    mujoco.mj_contactForce(m, d, i, f6)
                    f = con.frame.reshape(3, 3).T @ f6[:3]          # on geom2, by geom1
                    out[foot] += f if con.geom2 == gid else -f
        return out
