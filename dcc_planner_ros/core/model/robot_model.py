"""The robot: a Pinocchio model from example-robot-data, reduced to the planned joints.

Conventions at this boundary (tested against Pinocchio in ``test/test_robot_model.py``):

* the planner's base quaternion is ``rho = (w, x, y, z)`` (the report's convention);
  Pinocchio's configuration stores it as ``(x, y, z, w)`` in ``q[3:7]``.
  :func:`pin_configuration` and :func:`planner_state` convert;
* Pinocchio's base velocity ``v[0:6]`` is (linear, angular) expressed in the
  base frame; the planner's ``v_B`` is the same linear part (eq. 41) and the
  angular part is ``omega_B = 2 G(rho) rho'`` (eq. 36);
* the joint vector ``s`` is in the order of the config's ``robot.joints``,
  which is also the reduced model's order (:attr:`RobotModel.joint_names`).
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..settings import RobotSettings, SettingsError

STANDARD_GRAVITY = 9.81                               # |g| [m/s^2]
GRAVITY = np.array([0.0, 0.0, -STANDARD_GRAVITY])   # g_vec [m/s^2], world frame


def robots_folder() -> Path:
    """example-robot-data's ``robots/`` folder, found from the installed distribution."""
    dist = importlib.metadata.distribution("example-robot-data")
    for rel in ("cmeel.prefix/share/example-robot-data/robots", "share/example-robot-data/robots"):
        path = Path(dist.locate_file(rel))
        if path.is_dir():
            return path
    raise FileNotFoundError("example-robot-data is installed but its robots/ folder was not found")


def quat_wxyz_to_xyzw(rho: np.ndarray) -> np.ndarray:
    """Planner quaternion (w, x, y, z) to Pinocchio's storage order (x, y, z, w)."""
    rho = np.asarray(rho, dtype=float)
    return np.array([rho[1], rho[2], rho[3], rho[0]])


def quat_xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Pinocchio's storage order (x, y, z, w) to the planner's (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    return np.array([q[3], q[0], q[1], q[2]])


def rotation_from_quat(rho: np.ndarray) -> np.ndarray:
    """Rotation matrix R(rho) of a unit quaternion rho = (w, x, y, z)."""
    w, x, y, z = rho
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_rotation(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix."""
    return quat_xyzw_to_wxyz(pin.Quaternion(np.asarray(R, dtype=float)).normalized().coeffs())


def quat_from_yaw(yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by yaw about the world z axis."""
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def quat_rate_map(rho: np.ndarray) -> np.ndarray:
    """G(rho) of eq. (35), corrected (the report's errata): omega_B = 2 G(rho) rho'."""
    w, x, y, z = rho
    return np.array([[-x, w, z, -y], [-y, -z, w, x], [-z, y, -x, w]])


@dataclass(frozen=True)
class ContactPoint:
    """One contact point ``i``: its foot and its position ``p_i^foot`` in the sole frame (eq. 44)."""

    name: str
    foot: str  # "left" | "right"
    position: np.ndarray


class RobotModel:
    """A humanoid's reduced Pinocchio model, its feet and their contact points."""

    def __init__(self, settings: RobotSettings):
        self.settings = settings
        self.urdf_path = robots_folder() / settings.urdf
        if not self.urdf_path.is_file():
            raise SettingsError(f"parameter 'robot.urdf': {settings.urdf} is not in {robots_folder()}")
        full = pin.buildModelFromUrdf(str(self.urdf_path), pin.JointModelFreeFlyer())
        self.full_model = full
        known = {full.names[i] for i in range(2, full.njoints)}
        unknown = [j for j in settings.joints if j not in known]
        if unknown:
            raise SettingsError(f"parameter 'robot.joints': {', '.join(unknown)} not in {settings.urdf}")
        locked = [i for i in range(2, full.njoints) if full.names[i] not in settings.joints]
        q_lock = pin.neutral(full)
        reduced = pin.buildReducedModel(full, locked, q_lock)
        # Reorder nothing: Pinocchio keeps the URDF's tree order; we map config order <-> model order.
        self.model = reduced
        self.data = reduced.createData()
        self.model_joint_names = [reduced.names[i] for i in range(2, reduced.njoints)]
        self.joint_names = list(settings.joints)
        # index of each config joint in the model's s (q[7:], v[6:])
        self.joint_index = np.array([self.model_joint_names.index(j) for j in self.joint_names])
        for frame in (settings.left_foot_frame, settings.right_foot_frame, settings.orientation_frame):
            if not reduced.existFrame(frame):
                raise SettingsError(f"frame '{frame}' of the config is not in {settings.urdf}")
        self.foot_frames = {"left": settings.left_foot_frame, "right": settings.right_foot_frame}
        self.mass = float(sum(inertia.mass for inertia in reduced.inertias))

    # ------------------------------------------------------------------ sizes and names
    @property
    def n_joints(self) -> int:
        """n, the number of planned joints."""
        return len(self.joint_names)

    @cached_property
    def contact_points(self) -> list[ContactPoint]:
        """The corners of each foot's rectangle, in the sole frame (front-left, front-right, back-left, back-right)."""
        s = self.settings
        hx, hy = s.foot_length / 2, s.foot_width / 2
        corners = [("front_left", hx, hy), ("front_right", hx, -hy),
                   ("back_left", -hx, hy), ("back_right", -hx, -hy)]
        return [ContactPoint(f"{foot}_{c}", foot, np.array([s.foot_offset_x + x, y, 0.0]))
                for foot in ("left", "right") for c, x, y in corners]

    @property
    def joint_lower(self) -> np.ndarray:
        """Lower joint limits, config order [rad]."""
        return self.model.lowerPositionLimit[7:][self.joint_index]

    @property
    def joint_upper(self) -> np.ndarray:
        """Upper joint limits, config order [rad]."""
        return self.model.upperPositionLimit[7:][self.joint_index]

    @property
    def joint_velocity_limit(self) -> np.ndarray:
        """Joint velocity limits of the URDF, config order [rad/s]."""
        return self.model.velocityLimit[6:][self.joint_index]

    # ------------------------------------------------------------------ conversions
    def pin_configuration(self, p_B, rho_B, s) -> np.ndarray:
        """Pinocchio's q from the planner's base position, quaternion (w, x, y, z) and joints (config order)."""
        q = np.empty(self.model.nq)
        q[0:3] = p_B
        q[3:7] = quat_wxyz_to_xyzw(rho_B)
        q[7:][self.joint_index] = s
        return q

    def planner_state(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p_B, rho_B (w, x, y, z), s in config order) from Pinocchio's q."""
        return q[0:3].copy(), quat_xyzw_to_wxyz(q[3:7]), q[7:][self.joint_index].copy()

    # ------------------------------------------------------------------ numeric kinematics
    def com(self, q: np.ndarray) -> np.ndarray:
        """CoM position, world frame (Pinocchio)."""
        return pin.centerOfMass(self.model, self.data, q).copy()

    def frame_placement(self, q: np.ndarray, frame: str) -> pin.SE3:
        """World placement of a frame (Pinocchio)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.model.getFrameId(frame)].copy()

    def contact_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions of all contact points, one row each (Pinocchio), eq. (44)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        rows = []
        for cp in self.contact_points:
            oMf = self.data.oMf[self.model.getFrameId(self.foot_frames[cp.foot])]
            rows.append(oMf.act(cp.position))
        return np.array(rows)

    def standing_configuration(self, s: np.ndarray | None = None, yaw: float = 0.0,
                               xy: tuple[float, float] = (0.0, 0.0), iterations: int = 50) -> np.ndarray:
        """q of the robot standing near posture s: both soles flat on z = 0, facing yaw.

        Computed, not typed in. With the base at the identity, the mid-sole
        frame (mean position and heading of the soles) is found and the base is
        placed so that this frame lies on the ground at ``xy`` with heading
        ``yaw``. A URDF is rarely exactly symmetric, so a damped Gauss-Newton
        inverse kinematics then moves the joints (least change from s) until
        each sole is level on z = 0, its heading ``yaw``, the feet as far apart
        as at the posture.
        """
        s = np.asarray(self.settings.posture if s is None else s, dtype=float)
        q = self.pin_configuration(np.zeros(3), np.array([1.0, 0, 0, 0]), s)
        left = self.frame_placement(q, self.foot_frames["left"])
        right = self.frame_placement(q, self.foot_frames["right"])
        mid_R = pin.exp3(0.5 * pin.log3(left.rotation.T @ right.rotation))
        mid = pin.SE3(left.rotation @ mid_R, 0.5 * (left.translation + right.translation))
        target = pin.SE3(rotation_from_quat(quat_from_yaw(yaw)), np.array([xy[0], xy[1], 0.0]))
        base = target * mid.inverse()
        q = self.pin_configuration(base.translation, quat_from_rotation(base.rotation), s)
        # sole targets: flat, on the ground, at the posture's lateral distance
        half = 0.5 * float(np.linalg.norm((mid.inverse() * left).translation[:2]
                                          - (mid.inverse() * right).translation[:2]))
        goals = {}
        for foot, sign in (("left", 1.0), ("right", -1.0)):
            offset = target.rotation @ np.array([0.0, sign * half, 0.0])
            goals[foot] = pin.SE3(target.rotation, target.translation + offset)
        m, d = self.model, self.data
        ids = {foot: m.getFrameId(frame) for foot, frame in self.foot_frames.items()}
        for _ in range(iterations):
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacements(m, d)
            errs, jacs = [], []
            for foot, fid in ids.items():
                errs.append(pin.log6(d.oMf[fid].actInv(goals[foot])).vector)
                jacs.append(pin.getFrameJacobian(m, d, fid, pin.LOCAL)[:, 6:])
            e, J = np.concatenate(errs), np.vstack(jacs)
            if np.abs(e).max() < 1e-12:
                break
            dq = np.linalg.solve(J.T @ J + 1e-10 * np.eye(J.shape[1]), J.T @ e)
            q[7:] += dq
        return q
