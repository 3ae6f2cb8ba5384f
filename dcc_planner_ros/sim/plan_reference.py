"""The whole-body controller's reference at any instant of a plan (a PlanData).

Between two knots every reference is on the plan's forward-Euler line (37): joints, base, CoM,
forces and contact points linear (as the plan check reads them), and the joint velocities and the
centroidal momentum linear too, from one knot's to the next's, with the momentum's rate as the CoM's
acceleration and the angular momentum's rate (39)-(40): tracking each interval's constant velocities
brought the robot to a knot with the previous interval's momentum (docs/design.md, "Planning from
the simulated state"). A plan without momentum gives the CoM line's slope as its velocity. A foot is in stance while all its planned points are within ``STANCE_HEIGHT`` of the ground; else
it swings, tracked to the plan's sole placement (forward kinematics of the reference joints) with
the placement's slope between the knots as its velocity, and carries no force.

The same reference serves ``dcc-planner sim`` (a PlanData from the planner) and the mock robot
with physics (a PlanData rebuilt from the node's messages by msg_conversion).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..core.planning.plan_data import PlanData
from ..core.model.robot_model import RobotModel
from .whole_body_qp import WholeBodyQP, WholeBodyReference

STANCE_HEIGHT = 1e-3
"""A planned foot whose points are all this close to the ground is in stance [m]."""


class PlanReference:
    """References of the controller `wbc` (its model, sole frames and feet) from plans of `robot`."""

    def __init__(self, robot: RobotModel, wbc: WholeBodyQP):
        self.robot, self.wbc = robot, wbc
        self.data = wbc.model.createData()
        self._order: dict[tuple, np.ndarray] = {}
        self._velocity_key, self._velocity = None, {}

    def _order_of(self, names: list, wanted: list, what: str) -> np.ndarray:
        """The plan's columns of `names` in the order `wanted` (the robot's joints or points)."""
        key = (what, tuple(names))
        if key not in self._order:
            missing = [j for j in wanted if j not in names]
            if missing:
                raise ValueError(f"the plan has no {what} {', '.join(missing)}")
            self._order[key] = np.array([names.index(j) for j in wanted])
        return self._order[key]

    def at(self, plan: PlanData, t: float) -> WholeBodyReference:
        """The reference `t` seconds after the plan's stamp (held at its last knot past the horizon)."""
        K = len(plan.t)
        dt = float(plan.t[1] - plan.t[0])
        k = int(np.clip(np.floor(t / dt + 1e-9), 0, K - 2))
        sigma = float(np.clip(t / dt - k, 0.0, 1.0))

        def line(a):
            return a[k] + sigma * (a[k + 1] - a[k])

        robot = self.robot
        cols = self._order_of(plan.joint_names, robot.joint_names, "joint")
        points_cols = self._order_of(plan.contact_names, [cp.name for cp in robot.contact_points], "contact point")
        s = line(plan.joint_positions)[cols]
        joints, velocities = np.zeros(robot.n_joints), np.zeros(robot.n_joints)
        joints[robot.joint_index], velocities[robot.joint_index] = s, line(plan.joint_velocities)[cols]
        rho = line(plan.base_quaternions)
        q_ref = robot.pin_configuration(line(plan.base_positions), rho / np.linalg.norm(rho), s)
        model, data = self.wbc.model, self.data
        pin.framesForwardKinematics(model, data, q_ref)
        points = line(plan.contact_positions)[points_cols]          # (n_c, 3), on their line (38)
        forces = line(plan.contact_forces)[points_cols].T.copy()    # (3, n_c)
        stance, placement = {}, {}
        for foot, idx in self.wbc.feet_index.items():
            stance[foot] = bool(points[idx, 2].max() < STANCE_HEIGHT)
            placement[foot] = data.oMf[self.wbc.foot_frame_ids[foot]].copy()
            if not stance[foot]:
                forces[:, idx] = 0.0
        base_rotation = data.oMi[1].rotation.copy()
        velocity = self._sole_velocities(plan, k, cols)       # (moves self.data to the knots)
        if plan.momentum is not None:
            h, h_rate, m = line(plan.momentum), (plan.momentum[k + 1] - plan.momentum[k]) / dt, robot.mass
            extra = dict(com_velocity=h[:3] / m, com_acceleration=h_rate[:3] / m,
                         angular_momentum=h[3:], angular_momentum_rate=h_rate[3:])
        else:
            extra = dict(com_velocity=(plan.com[k + 1] - plan.com[k]) / dt)
        return WholeBodyReference(joints=joints, joint_velocities=velocities, com=line(plan.com), forces=forces,
                                  stance=stance, base_rotation=base_rotation,
                                  foot_placement=placement, foot_velocity=dict(velocity), **extra)

    def _sole_velocities(self, plan: PlanData, k: int, cols: np.ndarray) -> dict:
        """Each sole's twist (linear, angular; world) over the plan's interval k: the slope of its
        placement from knot k to k + 1 (the soles of the knots' configurations), so that a swinging
        foot is tracked with its velocity fed forward and does not lag its placement."""
        key = (plan.stamp_ns, id(plan), k)
        if self._velocity_key != key:
            robot, model, data = self.robot, self.wbc.model, self.data
            dt = float(plan.t[k + 1] - plan.t[k])
            soles = []
            for j in (k, k + 1):
                rho = plan.base_quaternions[j]
                pin.framesForwardKinematics(model, data, robot.pin_configuration(
                    plan.base_positions[j], rho / np.linalg.norm(rho), plan.joint_positions[j][cols]))
                soles.append({foot: data.oMf[fid].copy() for foot, fid in self.wbc.foot_frame_ids.items()})
            self._velocity = {foot: np.concatenate([(soles[1][foot].translation - soles[0][foot].translation) / dt,
                                                    soles[0][foot].rotation @ pin.log3(soles[0][foot].rotation.T
                                                                                       @ soles[1][foot].rotation) / dt])
                              for foot in self.wbc.foot_frame_ids}
            self._velocity_key = key
        return self._velocity
