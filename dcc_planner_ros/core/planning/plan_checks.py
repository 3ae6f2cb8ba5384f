"""The plan checks: a plan's physics measured independently of the solver, at every knot and
between knots.

Numeric Pinocchio for the CoM and the contact points at every knot, the complementarity and friction
residuals, and along the forward-Euler line between knots, the slip of a loaded point and h n^T f.
The thresholds a plan must meet (the walk's physics checks) are settings (``walk.max_*``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.contact_state import lift_off_knots, lifted_feet, point_load_threshold
from ..problem.complementarity import ComplementarityParameters, interval_normal_residual
from ..problem.ocp import DCCProblem
from ..problem.plan import Plan
from ..solvers.solution import Solution


@dataclass
class PlanCheck:
    """Independent checks of one solve (every knot)."""

    max_complementarity_residual: float
    max_com_consistency_error: float
    max_contact_point_error: float
    max_friction_violation: float
    max_loaded_slip_speed: float     # planar speed of a loaded contact point (contact_state), at and between knots [m/s]
    max_contact_product: float       # h n^T f (eq. 8) after the initial (measured) state, at and between knots [N m]
    max_loaded_sway: float = 0.0     # a loaded point's forward kinematics off its line between knots [m]


class PlanChecker:
    """Checks plans of one problem against the ``walk.max_*`` thresholds."""

    def __init__(self, problem: DCCProblem):
        self.problem = problem
        self.settings = problem.settings
        self.robot = problem.robot
        self.prm = ComplementarityParameters.from_settings(self.settings.contact)

    def passes(self, check: PlanCheck) -> bool:
        """Whether a plan meets the walk's physics: no loaded point slides, none carries force off the
        ground (at and between knots), the CoM is the joints', the forces in their cones."""
        c = self.settings.walk
        return (check.max_loaded_slip_speed <= c.max_loaded_slip_speed
                and check.max_contact_product <= c.max_contact_product
                and check.max_com_consistency_error <= c.max_com_error
                and check.max_friction_violation <= c.max_friction_violation)

    def lifted_feet(self, sol: Plan | Solution) -> list[str]:
        """The feet a plan lifts off the ground at some knot after its first (contact_state.lifted_feet)."""
        return lifted_feet(self.problem.points(sol.X)[1:, 2, :], self.problem.feet_index)

    def lift_off_knots(self, sol: Plan | Solution) -> dict:
        """The knot (from 1) at which each foot a plan lifts is first off the ground
        (contact_state.lift_off_knots): the plan's contact mode, as the mode search compares them."""
        return {foot: k + 1 for foot, k in lift_off_knots(self.problem.points(sol.X)[1:, 2, :],
                                                           self.problem.feet_index).items()}

    def check(self, sol: Plan | Solution) -> PlanCheck:
        """Numeric Pinocchio and residuals at every knot of a plan; the slip and h n^T f between knots too."""
        P, X, U, robot = self.problem, self.problem.X, self.problem.U, self.robot
        com_err = point_err = 0.0
        mu = self.settings.contact.friction_coefficient
        friction = 0.0
        for chi in sol.X:
            q = robot.pin_configuration(X.get_np(chi, "p_B"), X.get_np(chi, "rho") / np.linalg.norm(X.get_np(chi, "rho")),
                                        X.get_np(chi, "s"))
            com_err = max(com_err, float(np.abs(X.get_np(chi, "com") - robot.com(q)).max()))
            point_err = max(point_err, float(np.abs(P.points(chi).T - robot.contact_positions(q)).max()))
            f = X.get_np(chi, "f")
            friction = max(friction, float(np.max(np.hypot(f[0], f[1]) - mu * f[2])))
        comp = 0.0
        points = P.points(sol.X)
        velocities = P.point_velocities(sol.X, sol.U)
        contact = self.settings.contact
        for k in range(P.N):
            p, f, p1, f1 = points[k], X.get_np(sol.X[k], "f"), points[k + 1], X.get_np(sol.X[k + 1], "f")
            v_z, u_z = velocities[k][2], U.get_np(sol.U[k], "u_f")[2]     # flat ground: h = p_z, n = e3
            r = interval_normal_residual(contact.normal, contact.dcc_discretization, self.prm, P.dt,
                                         (p[2], f[2], v_z, u_z), (p1[2], f1[2], v_z, u_z), last=k == P.N - 1)
            comp = max(comp, float(r.max()))
        slip, product, sway = self.between_knots(sol.X)
        return PlanCheck(comp, com_err, point_err, max(friction, 0.0), slip, max(product, 0.0), sway)

    def between_knots(self, states: np.ndarray, substeps: int | None = None) -> tuple[float, float, float]:
        """(largest planar speed of a loaded contact point, largest h n^T f, largest sway of a loaded
        point) along a plan's states, at the knots and between them.

        Between two knots the plan is the forward-Euler line of every state from one knot to the
        next (37), the contact points' too (38): the report's points are states, tied to the joints
        by (44) at the knots, and the controller tracks them as the contact-point references. So a
        point may rise while it carries force, or slide while its force grows, between two knots that
        each look right. Each interval is sampled at `substeps` + 1 instants. A point is loaded on a
        piece between two samples where it carries more than its share of contact_state's load at
        either end; its speed there is its displacement over the piece. h n^T f (8) is read at every
        sample after the initial state, the measured one.

        The sway is how far the forward kinematics of the joints' own Euler line (43) takes a loaded
        point from that line of points, at most: the joints' velocity references followed open loop
        move a foot that is at one place at both knots by O(dt^2 |q'|^2) between them
        (docs/design.md, "The plan check between knots")."""
        P, X = self.problem, self.problem.X
        substeps = self.settings.walk.check_substeps if substeps is None else substeps
        states = np.asarray(states, float)
        sigma = np.arange(substeps) / substeps

        def on_lines(values):       # (K+1, ...) at the knots -> (S, ...) at the samples
            lines = values[:-1, None] + sigma.reshape((1, -1) + (1,) * (values.ndim - 1)) * np.diff(values, axis=0)[:, None]
            return np.concatenate([lines.reshape((-1,) + values.shape[1:]), values[-1:]])

        samples = on_lines(states)
        rho = X.get_np(samples, "rho")
        samples[:, X.slices["rho"]] = rho / np.linalg.norm(rho, axis=-1, keepdims=True)
        points = on_lines(P.points(states))                          # (S, 3, n_c), (38)
        normal = X.get_np(samples, "f")[:, 2, :]                     # (S, n_c), flat ground: n = e3
        product = float(np.max(points[1:, 2, :] * normal[1:])) if len(samples) > 1 else 0.0
        speed = np.hypot(*(np.diff(points[:, :2, :], axis=0) / (P.dt / substeps)).transpose(1, 0, 2))
        threshold = point_load_threshold(P.robot.mass, len(P.feet_index["left"]))
        loaded = np.maximum(normal[:-1], normal[1:]) > threshold
        slip = float(speed[loaded].max()) if loaded.any() else 0.0
        sway = np.linalg.norm(P.points(samples) - points, axis=1)   # (S, n_c)
        sway = float(sway[normal > threshold].max()) if np.any(normal > threshold) else 0.0
        return slip, product, sway
