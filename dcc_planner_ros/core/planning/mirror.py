"""The mirror image of a plan in the robot's sagittal plane (y -> -y), ROS-free.

A humanoid is symmetric about its sagittal plane, and so is the OCP: the mirror image of a plan
towards the left is a plan of the same problem towards the right, the other foot stepping first.
The shipped first plans of the right-hand directions are solved from the mirror images of the
left-hand ones (``dcc-planner plans --mirror``): a cold start from an unloaded-foot guess
(``solver.first_guess: unload-left``, with which they were built) unloads that foot, and towards the
right that is the trailing foot (docs/design.md, "The mode search from a shipped plan").

Which joint is which joint's image, and with which sign, is read from the robot's kinematics, not
from its joint names alone: the CoM and the contact points of the standing posture with one joint
moved, mirrored, must be those of the posture with its image moved (a robot that is not symmetric
raises).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..problem.ocp import DCCProblem

from ..problem.layout import References
from .planner_state import standing_state

M = np.diag([1.0, -1.0, 1.0])
"""The reflection y -> -y."""


def _counterpart(name: str) -> str:
    """The joint's image by name: left and right swapped (``l_``/``r_`` prefixes, ``left``/``right``)."""
    for a, b in (("left", "right"), ("right", "left")):
        if a in name:
            return name.replace(a, b)
    for a, b in (("l_", "r_"), ("r_", "l_")):
        if name.startswith(a):
            return b + name[len(a):]
    return name


class Mirror:
    """The reflection of one problem's states, controls and plans."""

    def __init__(self, problem: DCCProblem, step: float = 0.05, tolerance: float = 1e-3):
        self.problem = problem
        robot = problem.robot
        names = list(robot.joint_names)
        # contact points: the other foot's point at the mirrored place in its sole frame
        points = robot.contact_points
        perm = [next((j for j, b in enumerate(points)
                      if b.foot != a.foot and np.allclose(b.position, M @ a.position)), None) for a in points]
        if None in perm:
            raise ValueError(f"{robot.settings.name} is not symmetric: contact point {perm.index(None)} has no "
                             "mirror image on the other foot")
        self.point_perm = np.array(perm)
        # joints: each one's image and sign, from the kinematics
        chi0 = standing_state(problem)
        p_B, rho, s0 = (problem.X.get_np(chi0, k) for k in ("p_B", "rho", "s"))
        # the kept frame (62) lies in the sagittal plane; its image is itself with its own lateral axis
        # flipped, the reflection in its own axes (iCub's chest: its z axis, across the robot)
        R0 = robot.frame_placement(robot.pin_configuration(p_B, rho, s0), robot.settings.orientation_frame).rotation
        self.frame_reflection = R0.T @ M @ R0

        def features(s):      # the CoM and the contact points, the base held
            q = robot.pin_configuration(p_B, rho, s)
            return np.concatenate([robot.com(q), np.asarray(robot.contact_positions(q)).T.ravel(order="F")])

        def mirrored(v):
            com, pts = v[:3], v[3:].reshape(3, -1, order="F")
            return np.concatenate([M @ com, (M @ pts)[:, np.argsort(self.point_perm)].ravel(order="F")])

        self.joint_perm = np.zeros(len(names), dtype=int)
        self.joint_sign = np.zeros(len(names))
        for i, name in enumerate(names):
            image = _counterpart(name)
            k = names.index(image) if image in names else i
            moved = s0.copy()
            moved[i] += step
            want = mirrored(features(moved))
            errors = {}
            for sign in (1.0, -1.0):
                s = s0.copy()
                s[k] += sign * step
                errors[sign] = float(np.max(np.abs(features(s) - want)))
            sign = min(errors, key=errors.get)
            if errors[sign] > tolerance:
                raise ValueError(f"{robot.settings.name} is not symmetric at joint {name!r}: its image "
                                 f"{names[k]!r} moves the CoM and contact points {errors[sign]:.2e} m "
                                 "off the mirror image")
            self.joint_perm[i], self.joint_sign[i] = k, sign

    def _joints(self, s: np.ndarray) -> np.ndarray:
        out = np.empty_like(s)
        out[self.joint_perm] = self.joint_sign * s
        return out

    def _points(self, v: np.ndarray) -> np.ndarray:
        """(3, n_c) per contact point: reflected, and each moved to its image's column."""
        out = np.empty_like(v)
        out[:, self.point_perm] = M @ v
        return out

    @staticmethod
    def _quaternion(q: np.ndarray, sign: float = 1.0) -> np.ndarray:
        """(w, x, y, z) of the reflected rotation M R M (a quaternion's rate likewise); of the two
        quaternions of a rotation, `sign` picks the one (a plan keeps one all along)."""
        return sign * np.array([q[0], -q[1], q[2], -q[3]])

    def quaternion_sign(self, chi: np.ndarray) -> float:
        """The sign that keeps a state's mirrored quaternion in its own hemisphere: iCub's base frame
        is turned half a turn about z, (0, 0, 0, 1), whose reflection is the same rotation."""
        rho = self.problem.X.get_np(chi, "rho")
        return 1.0 if float(np.dot(self._quaternion(rho), rho)) >= 0 else -1.0

    def state(self, chi: np.ndarray, sign: float | None = None) -> np.ndarray:
        X = self.problem.X
        out = chi.copy()
        X.set_np(out, "f", self._points(X.get_np(chi, "f")))
        if "p" in X.slices:
            X.set_np(out, "p", self._points(X.get_np(chi, "p")))
        h = X.get_np(chi, "h")
        X.set_np(out, "h", np.concatenate([M @ h[:3], -M @ h[3:]]))      # momentum, angular a pseudovector
        for name in ("com", "p_B"):
            X.set_np(out, name, M @ X.get_np(chi, name))
        sign = self.quaternion_sign(chi) if sign is None else sign
        X.set_np(out, "rho", self._quaternion(X.get_np(chi, "rho"), sign))
        X.set_np(out, "s", self._joints(X.get_np(chi, "s")))
        return out

    def control(self, u: np.ndarray, sign: float = 1.0) -> np.ndarray:
        U = self.problem.U
        out = u.copy()
        U.set_np(out, "u_f", self._points(U.get_np(u, "u_f")))
        if "u_p" in U.slices:
            U.set_np(out, "u_p", self._points(U.get_np(u, "u_p")))
        if "u_foot" in U.slices:
            tw = U.get_np(u, "u_foot")                 # (v_x, v_y, r w_z), a column per foot (left, right)
            U.set_np(out, "u_foot", (np.diag([1.0, -1.0, -1.0]) @ tw)[:, ::-1])
        U.set_np(out, "v_B", M @ U.get_np(u, "v_B"))
        U.set_np(out, "u_rho", self._quaternion(U.get_np(u, "u_rho"), sign))
        U.set_np(out, "u_s", self._joints(U.get_np(u, "u_s")))
        return out

    def plan(self, w: np.ndarray) -> np.ndarray:
        """A plan's decision vector, knot by knot."""
        plan = self.problem.unpack(w)
        X, U = plan.X, plan.U
        sign = self.quaternion_sign(X[0])
        return self.problem.pack(np.array([self.state(x, sign) for x in X]),
                                 np.array([self.control(u, sign) for u in U]))

    def references(self, refs: References) -> References:
        """The references of the mirror image: targets reflected, yaws negated, the feet's gates and
        headings swapped."""
        return dataclasses.replace(
            refs, centroid_target=M[:2, :2] @ np.asarray(refs.centroid_target[:2]), foot_yaw=-refs.yaws()[1],
            foot_yaw_right=None if refs.foot_yaw_right is None else -refs.foot_yaw,
            com_velocity=M @ np.asarray(refs.com_velocity), travel_yaw=-refs.travel_yaw,
            frame_rotation=M @ np.asarray(refs.frame_rotation) @ self.frame_reflection,
            slide=tuple(reversed(refs.slide)),
            com_target=M[:2, :2] @ np.asarray(refs.com_target[:2]),
            capture_velocity=M[:2, :2] @ np.asarray(refs.capture_velocity[:2]))
