"""The whole-body DCC optimal control problem of the report's section 3 (eqs. 23-76).

Read with the report's corrected formulation. State chi and control U (76)::

    chi = ({f_i, p_i} for every contact point, h (6), x (3), p_B (3), rho_B (4), s (n))
    U   = ({u_f_i, u_p_i} for every contact point, v_B (3), u_rho (4), u_s (n))

With ``contact.points: kinematic`` (the default) the points are not variables: p_i is the
forward kinematics of (p_B, rho_B, s) (44), its velocity over an interval the displacement between
the interval's knots, and the tanh planar condition holds once per foot on a twist control
``u_foot`` (docs/design.md, "Contact points from the joints")::

    chi = ({f_i}, h, x, p_B, rho_B, s),   U = ({u_f_i}, u_foot (3 per foot), v_B, u_rho, u_s)

Multiple shooting with forward Euler over N intervals of dt. The decision
vector is ``[chi_0, U_0, chi_1, U_1, ..., chi_{N-1}, U_{N-1}, chi_N]`` and the
constraints come in N equal blocks, one per interval, so a solution (primal
and dual) shifts by whole blocks for the next receding-horizon cycle.
No contact sequence, footstep or timing enters: steps come out of the
complementarity constraints and the costs.

The builder reads top to bottom as the report: layout, dynamics (37)-(43),
equalities (44)-(47), inequalities (48)-(52) with the normal and planar
complementarity, whole-motion constraints (53)-(56), costs (57)-(68), bounds,
solver.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from . import costs
from .complementarity import (FLAT, ComplementarityParameters, foot_planar_dcc, has_invariant_row,
                              interval_normal_rows, invariant_row, invariant_weight, normal_rates,
                              planar_complementarity, planar_velocity)
from .layout import KNOT_WEIGHTS, N_REFERENCE, REFERENCE, Layout, References
from .plan import Plan
from .rows import ConstraintRows, bound_violation
from ..model.robot_model import GRAVITY, RobotModel
from ..settings import Settings
from ..model.symbolic_model import SymbolicModel, quat_rate_map, rotation_from_quat

CHEAP_TERMS = ("dynamics", "unit_quaternion", "friction_cone", "normal", "normal_interval_end", "planar_relaxed",
               "dcc_invariant")
"""The rows whose curvature the Gauss-Newton Hessian keeps (structured_nlp): all but the kinematic
equalities (44)-(46), the planar DCC and the whole-motion inequalities (52)-(56)."""

WHOLE_MOTION_TERMS = ("feet_distance", "feet_height_difference", "com_height", "angular_momentum")
"""The whole-motion inequalities (53)-(56), which a plan cannot always bring back within an interval
once an estimate violates them (planning.planner_state.knot_bounds_at)."""


# ============================================================================ the problem
class DCCProblem:
    """The NLP of eq. (69)-(76), built once: its layout, its interval's rows and costs by name, its
    bounds. It solves nothing: the solvers (core.solvers) are built from it, and the planning policies
    (core.planning) decide where each solve starts."""

    def __init__(self, robot: RobotModel, settings: Settings, symbolic: SymbolicModel | None = None):
        t_build = time.perf_counter()
        self.robot, self.settings = robot, settings
        self.sym = symbolic or SymbolicModel(robot)
        self.N, self.dt = settings.horizon.knots, settings.horizon.dt
        self.nc = len(robot.contact_points)
        self.n = robot.n_joints
        self.prm = ComplementarityParameters.from_settings(settings.contact)
        self.normal_kind, self.planar_kind = settings.contact.normal, settings.contact.planar
        # DCC (14) on its rate at each interval's start, with its invariant set at every knot (the
        # default) or at the last only, on the product's finite difference between knots, or on its
        # rate at both ends (complementarity.DCC_DISCRETIZATIONS)
        self.dcc_difference = self.normal_kind == "dcc" and settings.contact.dcc_discretization == "difference"
        self.dcc_both_ends = self.normal_kind == "dcc" and settings.contact.dcc_discretization == "both_ends"
        # indices of each foot's contact points, "left" and "right"
        self.feet_index = {foot: [i for i, cp in enumerate(robot.contact_points) if cp.foot == foot]
                            for foot in ("left", "right")}
        # each foot's largest distance of a contact point from their centroid (the yaw rate's lever)
        self.foot_radius = {}
        for foot, idx in self.feet_index.items():
            corners = np.array([robot.contact_points[i].position for i in idx])
            self.foot_radius[foot] = float(np.linalg.norm(corners - corners.mean(axis=0), axis=1).max())

        # the contact points: states tied to the joints by (44), or functions of the joints
        # (settings.contact.points, docs/design.md "Contact points from the joints")
        self.kinematic_points = settings.contact.points == "kinematic"
        # the tanh planar condition once per foot on the foot's planar twist (foot_planar_dcc)
        self.foot_twist = self.kinematic_points and self.planar_kind == "tanh"

        # ---- layout (76)
        X, U = Layout(), Layout()
        X.add("f", 3, self.nc)      # contact forces f_i, world [N]
        if not self.kinematic_points:
            X.add("p", 3, self.nc)  # contact points p_i, world [m]
        X.add("h", 6)               # centroidal momentum (h^p, h^w) [kg m/s, kg m^2/s]
        X.add("com", 3)             # CoM x [m]
        X.add("p_B", 3)             # base position [m]
        X.add("rho", 4)             # base quaternion (w, x, y, z)
        X.add("s", self.n)          # joint positions [rad]
        U.add("u_f", 3, self.nc)    # force rates [N/s]
        if not self.kinematic_points:
            U.add("u_p", 3, self.nc)    # contact-point velocity controls [m/s]
        if self.foot_twist:
            U.add("u_foot", 3, 2)   # each foot's planar twist control (v_x, v_y, r w_z) [m/s]
        U.add("v_B", 3)             # base linear velocity, base frame [m/s]
        U.add("u_rho", 4)           # quaternion rate [1/s]
        U.add("u_s", self.n)        # joint velocities [rad/s]
        self.X, self.U = X, U
        self.nx, self.nu = X.size, U.size

        self._build_functions()
        self._build_horizon()
        self.build_time_s = time.perf_counter() - t_build

    # ------------------------------------------------------------------ per-knot expressions
    def _build_functions(self) -> None:
        X, U, sym, robot = self.X, self.U, self.sym, self.robot
        cfg, lim, wts, tgt = self.settings, self.settings.limits, self.settings.weights, self.settings.targets
        m = robot.mass
        x = ca.SX.sym("chi", self.nx)
        u = ca.SX.sym("U", self.nu)
        x_next = ca.SX.sym("chi_next", self.nx)
        ref = ca.SX.sym("ref", N_REFERENCE)
        # this interval's frame weight (it grows along the horizon), its terminal weights (the capture
        # point's, the CoM target's) and whether it is the last interval (1) or not (0)
        knot_w = ca.SX.sym("knot_weights", KNOT_WEIGHTS.size)
        w_frame, w_terminal, last, w_terminal_com, w_terminal_support = (
            KNOT_WEIGHTS.get(knot_w, name) for name in KNOT_WEIGHTS.slices)

        f = X.get(x, "f")
        h, com, p_B, rho, s = (X.get(x, k) for k in ("h", "com", "p_B", "rho", "s"))
        u_f = U.get(u, "u_f")
        v_B, u_rho, u_s = (U.get(u, k) for k in ("v_B", "u_rho", "u_s"))
        p_B_dot = rotation_from_quat(rho) @ v_B                                            # (41)

        def points_of(chi):
            """p_i (3 x n_c) of a state: its own variables, or the forward kinematics (44)."""
            if not self.kinematic_points:
                return X.get(chi, "p")
            return sym.contact_positions(X.get(chi, "p_B"), X.get(chi, "rho"), X.get(chi, "s"))

        p = points_of(x)
        if not self.kinematic_points:
            u_p = U.get(u, "u_p")
            p_dot = ca.horzcat(*[planar_velocity(self.planar_kind, self.prm, FLAT.height(p[:, i]), u_p[:, i])
                                 for i in range(self.nc)])                                # (38), (30)-(31)

        # ---- dynamics (37)-(43)
        force = ca.sum2(f)
        torque = sum(ca.cross(p[:, i] - com, f[:, i]) for i in range(self.nc))
        h_dot = ca.vertcat(m * ca.DM(GRAVITY) + force, torque)                             # (39)
        com_dot = h[0:3] / m                                                               # (40)
        point_rates = [] if self.kinematic_points else [ca.vec(p_dot)]                     # (38)
        chi_dot = ca.vertcat(ca.vec(u_f), *point_rates, h_dot, com_dot, p_B_dot, u_rho, u_s)  # (37),(42),(43)
        self.dynamics = ca.Function("dynamics", [x, u], [chi_dot], ["chi", "U"], ["chi_dot"])

        # the state the interval's rows and costs read at its end (horizon.interval_end): the next
        # knot, or the Euler step (37) from this interval's own state and control, which is the next
        # knot on any plan that meets the dynamics, and makes the interval a stage of (x_k, u_k) alone
        x_end = x + self.dt * chi_dot if self.settings.horizon.interval_end == "prediction" else x_next
        if self.kinematic_points:
            # the points' velocity over the interval: their displacement between its knots, as for
            # points that are states (38), where p_k+1 = p_k + dt p', so that a point at rest is at
            # the same place at both knots, not only at rest at the first (J_i(q) q' at one knot
            # leaves the Euler step of the joints free to move it by O(dt^2 |q'|^2))
            p_dot = (points_of(x_end) - p) / self.dt
        self.contact_kinematics = ca.Function("contact_kinematics", [x, u, x_next], [p, p_dot],
                                              ["chi", "U", "chi_next"], ["p", "p_dot"])
        self._contact_points = ca.Function("contact_points", [x], [p], ["chi"], ["p"])

        # ---- equalities at a knot (44), (45), (47); (44) holds by construction for kinematic points
        point_rows = [] if self.kinematic_points else [ca.vec(p - sym.contact_positions(p_B, rho, s))]  # (44)
        eq_knot = ca.vertcat(*point_rows,
                             com - sym.com(p_B, rho, s),                                   # (45)
                             ca.sumsqr(rho) - 1)                                           # (47)
        # ---- inequalities at a knot: friction cone (49), whole-motion (53)-(56)
        mu = cfg.contact.friction_coefficient
        cone = ca.vertcat(*[mu ** 2 * f[2, i] ** 2 - f[0, i] ** 2 - f[1, i] ** 2
                            for i in range(self.nc)])                                      # (49) >= 0
        p_left = ca.sum2(p[:, self.feet_index["left"]]) / len(self.feet_index["left"])
        p_right = ca.sum2(p[:, self.feet_index["right"]]) / len(self.feet_index["right"])
        feet = sym.feet(p_B, rho, s)
        R_right = feet[3]
        lateral = (R_right.T @ (p_left - p_right))[1]                                     # (53) e2^T r_x_l
        # (53)'s d_min for parallel feet, falling towards min_feet_distance_turned as the soles'
        # headings part (cos dyaw, the soles' x axes' dot product): a foot turning on the spot
        # keeps its mean point on a circle about the stance's centre, and on it the lateral
        # distance in the other foot's frame shrinks as (1 + cos dyaw) / 2
        cos_turn = ca.dot(feet[1][:, 0], R_right[:, 0])
        turn_share = ca.exp(-(1 - cos_turn) / (1 - np.cos(lim.feet_turn_scale)))
        lateral = lateral - (lim.min_feet_distance - lim.min_feet_distance_turned) * turn_share
        height_diff = p_left[2] - p_right[2]                                               # (54)
        # capturability at the last knot (a terminal cost, costs.capture_point_residual)
        lead_velocity = ca.SX.sym("lead_velocity", 2)
        capture = costs.capture_point_residual(com, h, p, f, m, lead_velocity)
        # (52) h(p_i) >= 0: a bound on a point state, a row on kinematic points
        heights = [p[2, :].T] if self.kinematic_points else []
        ineq_knot = ca.vertcat(cone, lateral, height_diff, com[2], h[3:6], *heights)      # (49),(52)-(56)
        knot_inequalities = [   # name, rows, lower, upper, equation
            ("friction_cone", self.nc, 0.0, np.inf, "(49)"),
            ("feet_distance", 1, lim.min_feet_distance_turned, np.inf, "(53)"),
            ("feet_height_difference", 1, -lim.max_feet_height_difference, lim.max_feet_height_difference, "(54)"),
            ("com_height", 1, lim.min_com_height, np.inf, "(55)"),
            ("angular_momentum", 3, -lim.max_angular_momentum, lim.max_angular_momentum, "(56)"),
        ] + ([("point_heights", self.nc, 0.0, np.inf, "(52)")] if self.kinematic_points else [])
        self.capture_point = ca.Function("capture_point_error", [x, lead_velocity], [capture])

        # ---- constraints on an interval: momentum (46), normal and planar complementarity
        omega_B = 2 * quat_rate_map(rho) @ u_rho                                           # (36)
        nu = ca.vertcat(v_B, omega_B, u_s)
        h_cmm = sym.centroidal_momentum(p_B, rho, s, nu)
        eq_interval = [h[3:6] - h_cmm[3:6]]                                                # (46)
        interval_equalities = [("centroidal_momentum", 3, "(46)")]
        p_B1, rho1, s1 = X.get(x_end, "p_B"), X.get(x_end, "rho"), X.get(x_end, "s")
        feet1 = sym.feet(p_B1, rho1, s1)
        p_end, f_end = points_of(x_end), X.get(x_end, "f")
        gate_reads = self.settings.contact.planar_gate                                     # start | lowest | interval
        if self.foot_twist:     # the planar DCC (29)-(31), once per foot
            for j, (foot, idx) in enumerate(self.feet_index.items()):
                R_foot, R_next = feet[2 * j + 1], feet1[2 * j + 1]
                turn = R_next @ R_foot.T                                                   # over the interval
                yaw_rate = (turn[1, 0] - turn[0, 1]) / (2 * self.dt)                       # w_z dt = sin(yaw)
                h_end = None if gate_reads == "start" else p_end[2, idx].T
                g, _, _ = foot_planar_dcc(self.prm, p[2, idx].T, p_dot[:, idx], yaw_rate, self.foot_radius[foot],
                                          U.get(u, "u_foot")[:, j], foot_load=ca.sum2(f[2, idx]),
                                          slide=REFERENCE.get(ref, "slide")[j], load_scale=REFERENCE.get(ref, "slide_load"),
                                          heights_end=h_end, gate_at_lower_end=gate_reads == "interval")
                eq_interval.append(g)
                interval_equalities.append(("planar_dcc", g.numel(), "(29)-(31)"))
        eq_interval = ca.vertcat(*eq_interval)
        # The relaxations are scaled by the reference 'relaxation' (1 = the configured values): a
        # continuation from a looser contact model towards the configured one, for cold starts.
        relax = REFERENCE.get(ref, "relaxation")
        prm = self.prm
        prm_relaxed = ComplementarityParameters(
            prm.dcc_gain, relax * prm.dcc_epsilon, prm.hyperbolic_scaling / relax, prm.hyperbolic_gain,
            relax * prm.classical_epsilon, prm.max_force_rate, prm.planar_scaling, relax * prm.planar_epsilon)
        comp, complementarity = [], []       # the rows, and their (name, size) in order
        for i in range(self.nc):
            # the point's (h, n^T f, h', (n^T f)') at the interval's start and end under its control
            p_dot_end = p_dot[:, i] if self.kinematic_points else planar_velocity(
                self.planar_kind, self.prm, FLAT.height(p_end[:, i]), u_p[:, i])
            start = normal_rates(FLAT, p[:, i], f[:, i], p_dot[:, i], u_f[:, i])
            end = normal_rates(FLAT, p_end[:, i], f_end[:, i], p_dot_end, u_f[:, i])
            for name, row in interval_normal_rows(self.normal_kind, cfg.contact.dcc_discretization, prm_relaxed,
                                                  self.dt, start, end):           # (9), (14), (21)
                comp.append(row)
                complementarity.append((name, 1, "(9), (14), (21)"))
            planar = planar_complementarity(self.planar_kind, prm_relaxed, p_dot[:, i], f[:, i])
            if planar is not None:                                                         # (102)
                comp += [planar[0] - planar[2], planar[1] - planar[0]]
                complementarity.append(("planar_relaxed", 2, "(102)"))
        if has_invariant_row(self.normal_kind, cfg.contact.dcc_discretization):
            # DCC's invariant set: under (14) in continuous time, phi <= eps / K_bs holds once it
            # holds (at that bound phi' <= 0); the rate at each interval's start does not keep it
            # between knots, and leaves the last knot free. At the horizon's end always (measured
            # without it: plans ended with a point 4 mm up carrying 78 N, from which the next
            # horizon has no feasible rate), at every knot with dcc_discretization 'invariant'
            # (docs/design.md, "DCC's invariant set at the knots"). Elsewhere the row is constant.
            at = invariant_weight(cfg.contact.dcc_discretization, last)
            for i in range(self.nc):
                comp.append(invariant_row(prm_relaxed, prm, (FLAT.height(p_end[:, i]),
                                                             ca.dot(FLAT.normal(p_end[:, i]), f_end[:, i])), at))
                complementarity.append(("dcc_invariant", 1, "(14)"))
        if lim.terminal_foot_load > 0:
            # a last knot the next horizon can go on from (an addition to the report; an option, off):
            # both feet loaded (with DCC's invariant row, loaded is down), the normal forces balancing
            # the weight, the CoM's velocity within 5 cm/s and the angular momentum within 0.5 kg m^2/s.
            # Measured: with the loads and the vertical balance alone the new tail was infeasible in 51
            # of 52 cycles (the CoM moving sideways at 0.18 m/s, then a pitch momentum of 5.3); with
            # all of them it is feasible in 14-18 iterations, and a warm cycle takes about 35
            # (docs/history.md, "A last knot the next horizon can go on from")
            weight = m * abs(GRAVITY[2])
            for idx in self.feet_index.values():
                comp.append(last * (lim.terminal_foot_load * weight - ca.sum2(f_end[2, idx])) - (1 - last))
                complementarity.append(("terminal_foot_load", 1, "(addition)"))
            vertical = ca.sum2(f_end[2, :]) - weight
            h_end = X.get(x_end, "h")
            v_com, h_w = h_end[0:3] / m, h_end[3:6]
            for r in (vertical - lim.terminal_foot_load * weight, -vertical - lim.terminal_foot_load * weight,
                      *[sign * v_com[i] - 0.05 for i in range(3) for sign in (1, -1)],
                      *[sign * h_w[i] - 0.5 for i in range(3) for sign in (1, -1)]):
                comp.append(last * r - (1 - last))
                complementarity.append(("terminal_balance", 1, "(addition)"))
        comp = ca.vertcat(*comp)

        # ---- costs (57)-(68): each term is 1/2 w |r|^2 of a residual r, at the interval's control
        #      and its end state, so the cost is 1/2 |r|^2 of the stacked weighted residuals (and
        #      J_r^T J_r is its Gauss-Newton Hessian)
        fn = x_end
        p1 = p_end
        R = REFERENCE
        centroid = costs.centroid(p1)
        if self.foot_twist:   # (66) and (67) on the feet's twist controls; (67) also on the points' rise
            u_foot = U.get(u, "u_foot")
            r_swing = costs.foot_swing_residual(p[2, :].T, u_foot, self.feet_index, tgt.swing_height)
            r_up = ca.vertcat(*[np.sqrt(len(idx)) * u_foot[:, j] for j, idx in enumerate(self.feet_index.values())],
                              p_dot[2, :].T)
        else:   # on the points' controls (their velocities, for kinematic points)
            planar_rate = p_dot if self.kinematic_points else u_p
            r_swing = costs.swing_residual(p[2, :].T, planar_rate, tgt.swing_height)
            r_up = ca.vec(planar_rate)                                                      # (67), u_p* = 0
        named = {   # name: (weight, residual)
            "centroid": (wts.contact_centroid, costs.centroid_residual(centroid, R.get(ref, "centroid_target"))),  # (57)
            "com_velocity": (wts.com_velocity, costs.com_velocity_residual(
                X.get(fn, "h"), m, R.get(ref, "com_velocity"), R.get(ref, "travel_yaw"), wts.com_velocity_axes)),
            "frame": (w_frame, costs.frame_residual(R.get(ref, "frame_rotation"),
                                                    sym.frame_rotation(p_B1, rho1, s1))),           # (62)
            "quaternion_rate": (wts.base_quaternion_rate, u_rho),                          # (63), u_rho* = 0
            "force_distribution": (wts.force_distribution, costs.force_distribution_residual(f, self.feet_index)),
            "joints": (wts.joint_regularization, costs.joint_residual(u_s, s1, robot.settings.posture,
                                                                       wts.joint_posture_gain)),   # (65)
            "swing": (wts.swing, r_swing),                                                 # (66)
            "foot_yaw": (wts.foot_yaw, costs.foot_yaw_residual(feet1[1], feet1[3], R.get(ref, "foot_yaw"),
                                                                R.get(ref, "foot_yaw_right"))),
            "point_velocity": (wts.point_velocity, r_up),                                  # (67)
            "force_rate": (wts.force_rate, ca.vec(u_f)),                                   # (68), u_f* = 0
            "capture": (w_terminal, self.capture_point(fn, R.get(ref, "capture_velocity"))),
            "support": (wts.support_centre, costs.support_residual(R.get(ref, "settle"), X.get(fn, "com"),
                                                                   centroid)),
            "terminal_com": (w_terminal_com, ca.sqrt(R.get(ref, "finish")) * (X.get(fn, "com")[0:2]
                                                                              - R.get(ref, "com_target"))),
            "terminal_support": (w_terminal_support, ca.sqrt(R.get(ref, "finish")) * (X.get(fn, "com")[0:2]
                                                                                      - centroid[0:2])),
        }
        residuals = list(named.values())
        self.cost_names = list(named) + ["ground"]
        terms = [0.5 * wt * ca.sumsqr(r) for wt, r in residuals]
        terms.append(wts.ground_contact * R.get(ref, "settle") * costs.ground_heights(p1))   # (48), linear
        r_all = ca.vertcat(*[ca.sqrt(wt) * r for wt, r in residuals])

        # ---- one interval: dynamics residual (Euler), constraints, cost
        defect = x_next - (x + self.dt * chi_dot)
        eq_next = ca.substitute(eq_knot, x, x_next)
        ineq_next = ca.substitute(ineq_knot, x, x_next)
        g = ca.vertcat(defect, eq_next, eq_interval, ineq_next, comp)
        self.interval = ca.Function("interval", [x, u, x_next, ref, knot_w], [g, sum(terms)],
                                    ["chi", "U", "chi_next", "ref", "knot_weights"], ["g", "cost"])
        self.cost_terms = ca.Function("cost_terms", [x, u, x_next, ref, knot_w], [ca.vertcat(*terms)])
        # each cost (costs.py) as its own function of the interval, by name
        self.costs = {name: ca.Function(name, [x, u, x_next, ref, knot_w], [term],
                                        ["chi", "U", "chi_next", "ref", "knot_weights"], ["cost"])
                      for name, term in zip(self.cost_names, terms)}
        # ---- the block's rows by name (rows.py), in the order g stacks them
        rows = ConstraintRows()
        rows.add("defect", "dynamics", self.nx, equation="(37)-(43)")
        if not self.kinematic_points:
            rows.add("knot_equalities", "contact_points", 3 * self.nc, equation="(44)")
        rows.add("knot_equalities", "com", 3, equation="(45)")
        rows.add("knot_equalities", "unit_quaternion", 1, equation="(47)")
        for name, size, equation in interval_equalities:
            rows.add("interval_equalities", name, size, equation=equation)
        for name, size, lower, upper, equation in knot_inequalities:
            rows.add("knot_inequalities", name, size, lower, upper, equation)
        for name, size, equation in complementarity:
            rows.add("complementarity", name, size, -np.inf, 0.0, equation)
        if rows.size != g.numel():
            raise AssertionError(f"the named rows ({rows.size}) are not the block's ({g.numel()})")
        self.rows = rows
        self.g_block_lb, self.g_block_ub = rows.bounds()
        self.n_g_block = g.numel()
        self.g_slices = rows.groups
        # each row group and each term of the interval as its own function, by name: the dynamics
        # (37)-(43), the knot's equalities (44)-(47), the momentum and planar rows (46), (29)-(31), the
        # knot's inequalities (49), (52)-(56), the complementarity (9), (14), (21), (102)
        self.constraints = {name: ca.Function(name, [x, u, x_next, ref, knot_w], [g[group]],
                                              ["chi", "U", "chi_next", "ref", "knot_weights"], ["g"])
                            for name, group in self.g_slices.items()}
        self.constraint_terms = {name: ca.Function(name, [x, u, x_next, ref, knot_w], [g[rows.of(name).tolist()]],
                                                   ["chi", "U", "chi_next", "ref", "knot_weights"], ["g"])
                                 for name in rows.names()}
        # the pieces the structured NLP differentiates (structured_nlp.py)
        self.residual = ca.Function("residual", [x, u, x_next, ref, knot_w], [r_all])
        self.cheap_rows = rows.of(*CHEAP_TERMS)
        self.cheap_constraints = ca.Function("cheap", [x, u, x_next, ref, knot_w], [g[self.cheap_rows.tolist()]])

    # ------------------------------------------------------------------ the horizon
    def _build_horizon(self) -> None:
        N, nx, nu = self.N, self.nx, self.nu
        self.n_w = N * (nx + nu) + nx
        # each interval's knot weights (layout.KNOT_WEIGHTS): the frame's (62) grows along the horizon,
        # the terminal ones are the last interval's
        wts = self.settings.weights
        knot_weights = np.zeros((N, KNOT_WEIGHTS.size))
        knot_weights[:, KNOT_WEIGHTS.slices["frame"]] = (
            wts.frame_orientation * np.exp(wts.frame_orientation_growth * np.arange(1, N + 1) / N))[:, None]
        for name, value in (("terminal_capture", wts.terminal_capture), ("last", 1.0),
                            ("terminal_com", wts.terminal_com), ("terminal_support", wts.terminal_support)):
            knot_weights[-1, KNOT_WEIGHTS.slices[name]] = value
        self.knot_weights = knot_weights
        self.lbg = np.tile(self.g_block_lb, N)
        self.ubg = np.tile(self.g_block_ub, N)
        self._bounds()

    def horizon_expressions(self) -> dict:
        """The whole horizon as one SX expression graph, {x, p, f, g} (``solver.derivatives: casadi``),
        which CasADi differentiates itself: the fastest to evaluate in its virtual machine."""
        N, nx, step = self.N, self.nx, self.nx + self.nu
        w = ca.SX.sym("w", self.n_w)
        ref = ca.SX.sym("ref", N_REFERENCE)
        gs, cost = [], 0
        for k in range(N):
            o = k * step
            gk, ck = self.interval(w[o:o + nx], w[o + nx:o + step], w[o + step:o + step + nx], ref,
                                   self.knot_weights[k])
            gs.append(gk)
            cost += ck
        return {"x": w, "p": ref, "f": cost, "g": ca.vertcat(*gs)}

    def _bounds(self) -> None:
        X, U, lim, c = self.X, self.U, self.settings.limits, self.settings.contact
        xl, xu = np.full(self.nx, -np.inf), np.full(self.nx, np.inf)
        f_lo = np.full((3, self.nc), -np.inf)
        f_lo[2, :] = 0.0                                                                   # (48) f_z >= 0
        X.set_np(xl, "f", f_lo)
        if not self.kinematic_points:
            p_lo = np.full((3, self.nc), -np.inf)
            p_lo[2, :] = 0.0                                                               # (52) h(p) >= 0
            X.set_np(xl, "p", p_lo)
        X.set_np(xl, "s", self.robot.joint_lower)                                          # joint limits
        X.set_np(xu, "s", self.robot.joint_upper)
        ul, uu = np.full(self.nu, -np.inf), np.full(self.nu, np.inf)
        U.set_np(ul, "u_f", -c.max_force_rate * np.ones((3, self.nc)))                   # (51)
        U.set_np(uu, "u_f", c.max_force_rate * np.ones((3, self.nc)))
        if not self.kinematic_points:
            M_v = np.repeat(np.asarray(c.max_point_velocity)[:, None], self.nc, axis=1)
            U.set_np(ul, "u_p", -M_v)                                                      # (50)
            U.set_np(uu, "u_p", M_v)
        if self.foot_twist:
            M_foot = np.repeat(np.asarray(c.max_point_velocity)[[0, 1, 0], None], 2, axis=1)
            U.set_np(ul, "u_foot", -M_foot)                                                # (50), per foot
            U.set_np(uu, "u_foot", M_foot)
        vmax = np.minimum(self.robot.joint_velocity_limit, lim.max_joint_velocity)
        U.set_np(ul, "u_s", -vmax)
        U.set_np(uu, "u_s", vmax)
        U.set_np(ul, "v_B", -lim.max_base_velocity * np.ones(3))
        U.set_np(uu, "v_B", lim.max_base_velocity * np.ones(3))
        U.set_np(ul, "u_rho", -lim.max_quaternion_rate * np.ones(4))
        U.set_np(uu, "u_rho", lim.max_quaternion_rate * np.ones(4))
        self.x_lb, self.x_ub, self.u_lb, self.u_ub = xl, xu, ul, uu

    def bounds(self, chi0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """lbx, ubx with the initial state fixed to chi0."""
        lb = np.concatenate([np.concatenate([self.x_lb, self.u_lb])] * self.N + [self.x_lb])
        ub = np.concatenate([np.concatenate([self.x_ub, self.u_ub])] * self.N + [self.x_ub])
        lb[:self.nx] = chi0
        ub[:self.nx] = chi0
        return lb, ub

    # ------------------------------------------------------------------ the contact points of a plan
    def points(self, X: np.ndarray) -> np.ndarray:
        """The contact points p_i (..., 3, n_c) of states X (..., nx): the state's own, or (44)."""
        X = np.asarray(X, dtype=float)
        if not self.kinematic_points:
            return self.X.get_np(X, "p")
        flat = X.reshape(-1, self.nx)
        # the map's output is (3, K n_c), knot after knot
        P = np.asarray(self._contact_points.map(len(flat))(flat.T)).reshape(3, len(flat), self.nc)
        return P.transpose(1, 0, 2).reshape(X.shape[:-1] + (3, self.nc))

    def point_velocities(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """p_i' (K, 3, n_c) over the intervals of states X (K+1, nx) under controls U (K, nu): (38),
        or the displacement between the knots over dt for points of the joints."""
        X, U = np.atleast_2d(X), np.atleast_2d(U)
        K = len(U)
        V = np.asarray(self.contact_kinematics.map(K)(X[:K].T, U.T, X[1:K + 1].T)[1])      # (3, K n_c)
        return V.reshape(3, K, self.nc).transpose(1, 0, 2)

    # ------------------------------------------------------------------ packing
    def pack(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """w from states (N+1, nx) and controls (N, nu)."""
        return self.plan(X, U).vector()

    def unpack(self, w: np.ndarray) -> Plan:
        """The plan of a decision vector w."""
        return Plan.from_vector(w, self.X, self.U)

    def plan(self, X: np.ndarray, U: np.ndarray) -> Plan:
        """The plan of states (N+1, nx) and controls (N, nu)."""
        return Plan(np.asarray(X), np.asarray(U), self.X, self.U)

    def violation(self, X: np.ndarray, U: np.ndarray, refs: References) -> float:
        """The largest constraint violation of a plan (states (N+1, nx), controls (N, nu))."""
        p = refs.vector()
        return max(bound_violation(np.asarray(self.interval(X[k], U[k], X[k + 1], p, self.knot_weights[k])[0])
                                   .ravel(), self.g_block_lb, self.g_block_ub) for k in range(self.N))
