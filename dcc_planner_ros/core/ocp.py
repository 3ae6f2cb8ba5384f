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

import dataclasses
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import costs
from .complementarity import (FLAT, STATE_AT_INTERVAL_END, ComplementarityParameters, contact_product, dcc_difference,
                              foot_planar_dcc, normal_complementarity, normal_rates, planar_complementarity,
                              planar_velocity)
from .robot_model import GRAVITY, RobotModel
from .settings import Settings
from .symbolic_model import SymbolicModel, quat_rate_map, rotation_from_quat



# ============================================================================ layout
class Layout:
    """Named slices of a flat vector (one knot's state or control)."""

    def __init__(self):
        self.size = 0
        self.slices: dict[str, slice] = {}
        self.shapes: dict[str, tuple] = {}

    def add(self, name: str, rows: int, cols: int = 1) -> None:
        self.slices[name] = slice(self.size, self.size + rows * cols)
        self.shapes[name] = (rows, cols)
        self.size += rows * cols

    def get(self, vec, name):
        """The block, reshaped column-major to its (rows, cols)."""
        rows, cols = self.shapes[name]
        block = vec[self.slices[name]]
        return ca.reshape(block, rows, cols) if cols > 1 else block

    def get_np(self, vec: np.ndarray, name: str) -> np.ndarray:
        rows, cols = self.shapes[name]
        block = np.asarray(vec)[..., self.slices[name]]
        return block.reshape(block.shape[:-1] + (cols, rows)).swapaxes(-1, -2) if cols > 1 else block

    def set_np(self, vec: np.ndarray, name: str, value) -> None:
        rows, cols = self.shapes[name]
        value = np.asarray(value, dtype=float)
        vec[self.slices[name]] = value.T.ravel() if cols > 1 else value.ravel()


def shifted_plan(X: np.ndarray, U: np.ndarray, knots: int) -> tuple[np.ndarray, np.ndarray]:
    """A plan's states (N+1, nx) and controls (N, nu) from knot `knots` on, the last ones held."""
    return (np.concatenate([X[knots:], np.repeat(X[-1:], knots, axis=0)]),
            np.concatenate([U[knots:], np.repeat(U[-1:], knots, axis=0)]))


@dataclass
class References:
    """What the tasks track in one solve (the NLP's parameters)."""

    centroid_target: np.ndarray      # p* (x, y) of the mean contact point, eq. (57) [m]
    foot_yaw: float                  # gamma* of eq. (59)-(61) [rad]: both feet's, or the left's
    com_velocity: np.ndarray         # x'* (3), eq. (58) [m/s]
    travel_yaw: float                # direction of the W_v axes of eq. (58) [rad]
    frame_rotation: np.ndarray       # I R*_frame (3x3), eq. (62)
    relaxation: float = 1.0          # scale of the complementarity relaxations (1 = as configured)
    settle: float = 0.0              # scale (0..1) of the settle costs (ground contact, support
                                     # centre), faded in as the goal nears
    slide: tuple = (0.0, 0.0)        # the left and right feet's sliding gates, the mode search's
                                     # continuation (complementarity.foot_planar_dcc); 0 = (29)-(31)
    slide_load: float = 1.0          # the foot's load [N] over which that gate falls by e
    com_target: np.ndarray = field(default_factory=lambda: np.zeros(2))   # the CoM (x, y) at the
                                     # horizon's last knot (weights.terminal_com) [m]
    finish: float = 1.0              # scale (0..1) of the horizon-end costs (terminal_com,
                                     # terminal_support), faded in as the goal nears (1 = as configured)
    foot_yaw_right: float | None = None   # the right foot's gamma* where it differs (targets.foot_yaw_from)

    def yaws(self) -> tuple[float, float]:
        """The left and right feet's gamma* of eq. (61)."""
        return self.foot_yaw, self.foot_yaw if self.foot_yaw_right is None else self.foot_yaw_right

    def vector(self) -> np.ndarray:
        return np.concatenate([self.centroid_target[:2], [np.cos(self.foot_yaw), np.sin(self.foot_yaw)],
                               self.com_velocity, [np.cos(self.travel_yaw), np.sin(self.travel_yaw)],
                               np.asarray(self.frame_rotation).T.ravel(), [self.settle, self.relaxation],
                               self.slide, [self.slide_load], self.com_target[:2], [self.finish],
                               [np.cos(self.yaws()[1]), np.sin(self.yaws()[1])]])


# the references' places in the NLP's parameter vector (References.vector)
REFERENCE = Layout()
REFERENCE.add("centroid_target", 2)
REFERENCE.add("foot_yaw", 2)               # (cos, sin)
REFERENCE.add("com_velocity", 3)
REFERENCE.add("travel_yaw", 2)             # (cos, sin)
REFERENCE.add("frame_rotation", 3, 3)
REFERENCE.add("settle", 1)
REFERENCE.add("relaxation", 1)
REFERENCE.add("slide", 2)                  # left, right
REFERENCE.add("slide_load", 1)
REFERENCE.add("com_target", 2)
REFERENCE.add("finish", 1)
REFERENCE.add("foot_yaw_right", 2)         # (cos, sin); foot_yaw is then the left foot's
N_REFERENCE = REFERENCE.size
REF_SETTLE, REF_RELAXATION = REFERENCE.slices["settle"].start, REFERENCE.slices["relaxation"].start


@dataclass
class Solution:
    """A solved horizon: states at knots 0..N, controls on intervals 0..N-1, and the solver's word."""

    w: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    X: np.ndarray         # (N+1, nx)
    U: np.ndarray         # (N, nu)
    success: bool
    status: str
    iterations: int
    solve_time_s: float
    cost: float
    constraint_violation: float
    extra: dict = field(default_factory=dict)

    @classmethod
    def unsolved(cls, w: np.ndarray, X: np.ndarray, U: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray,
                 status: str, constraint_violation: float = 0.0) -> "Solution":
        """A plan no solver returned (a guess, a shifted or held plan), as a solve's starting point."""
        return cls(w=w, lam_g=lam_g, lam_x=lam_x, X=X, U=U, success=False, status=status, iterations=0,
                   solve_time_s=0.0, cost=0.0, constraint_violation=constraint_violation)


def bound_violation(g: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> float:
    """The largest violation of lb <= g <= ub (0 where it holds)."""
    return float(max(np.max(lb - g, initial=0), np.max(g - ub, initial=0)))


class _AbortCallback(ca.Callback):
    """Ipopt's iteration callback: asks Ipopt to stop when the problem's ``abort`` event is set."""

    def __init__(self, problem: "DCCProblem", n_w: int, n_g: int):
        ca.Callback.__init__(self)
        self.problem, self.n_w, self.n_g = problem, n_w, n_g
        self.construct("abort_callback", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n == "f":
            return ca.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.n_w)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self.n_g)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        abort, deadline, watch = self.problem.abort, self.problem.deadline, self.problem.iterate_watch
        # Ipopt calls back from the solving thread: its CPU time is the solve's, whatever else runs
        stop = (abort is not None and abort.is_set()) or (deadline is not None and time.thread_time() > deadline)
        if not stop and watch is not None and watch(np.asarray(arg[0]).ravel(), np.asarray(arg[2]).ravel()):
            self.problem.stopped_early = stop = True
        return [1 if stop else 0]


KNOT_BOUND_MARGIN = 1e-6
"""How far beyond an initial state's own value a knot inequality it violates is widened, and the
least violation that counts (knot_bounds_at)."""

STOPPED = ("User_Requested_Stop", "Cycle_Budget_Exceeded")
"""Statuses after which a cycle tries no more: the node is stopping, or the cycle's budget is spent."""


# ============================================================================ the problem
class DCCProblem:
    """The NLP of eq. (69)-(76), built once; ``solve`` takes the initial state and references."""

    def __init__(self, robot: RobotModel, settings: Settings, symbolic: SymbolicModel | None = None):
        t_build = time.perf_counter()
        self.abort = None       # a threading.Event: set, it stops the solve in progress (node shutdown)
        self.deadline = None    # time.thread_time() after which a solve stops: a warm cycle's CPU budget
        # called with each Ipopt iterate (w, g): True stops the solve there (an inexact cycle whose
        # iterate already passes the plan checks); stopped_early says that it did
        self.iterate_watch = None
        self.stopped_early = False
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
        self.dcc_invariant = self.normal_kind == "dcc" and settings.contact.dcc_discretization == "invariant"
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

        self._tail: DCCProblem | None = None     # tail_problem
        self.last_shift: dict = {}                 # what the last feasible_tail cost
        self._build_functions()
        self._build_nlp()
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
        knot_w = ca.SX.sym("knot_weights", 5)
        w_frame, w_terminal, last, w_terminal_com, w_terminal_support = (knot_w[i] for i in range(5))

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
        capture = costs.capture_point_residual(com, h, p, f, m)
        # (52) h(p_i) >= 0: a bound on a point state, a row on kinematic points
        heights = [p[2, :].T] if self.kinematic_points else []
        ineq_knot = ca.vertcat(cone, lateral, height_diff, com[2], h[3:6], *heights)      # (49),(52)-(56)
        n_h = self.nc if self.kinematic_points else 0
        self._ineq_knot_bounds = (
            np.concatenate([np.zeros(self.nc), [lim.min_feet_distance_turned, -lim.max_feet_height_difference,
                                                lim.min_com_height], -lim.max_angular_momentum * np.ones(3),
                            np.zeros(n_h)]),
            np.concatenate([np.full(self.nc, np.inf), [np.inf, lim.max_feet_height_difference, np.inf],
                            lim.max_angular_momentum * np.ones(3), np.full(n_h, np.inf)]))
        self.capture_point = ca.Function("capture_point_error", [x], [capture])

        # ---- constraints on an interval: momentum (46), normal and planar complementarity
        omega_B = 2 * quat_rate_map(rho) @ u_rho                                           # (36)
        nu = ca.vertcat(v_B, omega_B, u_s)
        h_cmm = sym.centroidal_momentum(p_B, rho, s, nu)
        eq_interval = [h[3:6] - h_cmm[3:6]]                                                # (46)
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
        eq_interval = ca.vertcat(*eq_interval)
        # The relaxations are scaled by the reference 'relaxation' (1 = the configured values): a
        # continuation from a looser contact model towards the configured one, for cold starts.
        relax = REFERENCE.get(ref, "relaxation")
        prm = self.prm
        prm_relaxed = ComplementarityParameters(
            prm.dcc_gain, relax * prm.dcc_epsilon, prm.hyperbolic_scaling / relax, prm.hyperbolic_gain,
            relax * prm.classical_epsilon, prm.max_force_rate, prm.planar_scaling, relax * prm.planar_epsilon)
        comp = []
        # the state the normal condition reads: the interval's start (DCC) or its end (classical,
        # hyperbolic), so that the last knot is constrained too (complementarity.STATE_AT_INTERVAL_END)
        p_n, f_n_state = (p_end, f_end) if STATE_AT_INTERVAL_END[self.normal_kind] else (p, f)
        for i in range(self.nc):
            if self.dcc_difference:                                                        # (14), between knots
                g, _, ub = dcc_difference(prm_relaxed, contact_product(FLAT, p[:, i], f[:, i]),
                                          contact_product(FLAT, p_end[:, i], f_end[:, i]), self.dt)
            else:
                hz, f_n, hz_dot, f_n_dot = normal_rates(FLAT, p_n[:, i], f_n_state[:, i], p_dot[:, i], u_f[:, i])
                g, _, ub = normal_complementarity(self.normal_kind, prm_relaxed, hz, f_n, hz_dot, f_n_dot)
            comp.append(g - ub)                                                            # (9), (14), (21)
            if self.dcc_both_ends:   # (14) at the interval's end too, under the interval's control
                p_dot_end = p_dot[:, i] if self.kinematic_points else planar_velocity(
                    self.planar_kind, self.prm, FLAT.height(p_end[:, i]), u_p[:, i])
                hz, f_n, hz_dot, f_n_dot = normal_rates(FLAT, p_end[:, i], f_end[:, i], p_dot_end, u_f[:, i])
                g, _, ub = normal_complementarity("dcc", prm_relaxed, hz, f_n, hz_dot, f_n_dot)
                comp.append(g - ub)
            planar = planar_complementarity(self.planar_kind, prm_relaxed, p_dot[:, i], f[:, i])
            if planar is not None:                                                         # (102)
                comp += [planar[0] - planar[2], planar[1] - planar[0]]
        if self.normal_kind == "dcc" and not self.dcc_difference:
            # DCC's invariant set: under (14) in continuous time, phi <= eps / K_bs holds once it
            # holds (at that bound phi' <= 0); the rate at each interval's start does not keep it
            # between knots, and leaves the last knot free. At the horizon's end always (measured
            # without it: plans ended with a point 4 mm up carrying 78 N, from which the next
            # horizon has no feasible rate), at every knot with dcc_discretization 'invariant'
            # (docs/design.md, "DCC's invariant set at the knots"). Elsewhere the row is constant.
            at = 1.0 if self.dcc_invariant else last
            for i in range(self.nc):
                phi = contact_product(FLAT, p_end[:, i], f_end[:, i])
                comp.append(at * (phi - prm_relaxed.dcc_epsilon / prm.dcc_gain) - (1 - at))
        comp = ca.vertcat(*comp)
        self._comp_bounds = (np.full(comp.numel(), -np.inf), np.zeros(comp.numel()))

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
            "capture": (w_terminal, self.capture_point(fn)),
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
        n_eq = self.nx + eq_knot.numel() + eq_interval.numel()
        lb = np.concatenate([np.zeros(n_eq), self._ineq_knot_bounds[0], self._comp_bounds[0]])
        ub = np.concatenate([np.zeros(n_eq), self._ineq_knot_bounds[1], self._comp_bounds[1]])
        self.g_block_lb, self.g_block_ub = lb, ub
        self.n_g_block = g.numel()
        self.g_slices = {"defect": slice(0, self.nx),
                         "kinematics": slice(self.nx, self.nx + eq_knot.numel()),
                         "momentum": slice(self.nx + eq_knot.numel(), n_eq),
                         "ineq": slice(n_eq, n_eq + ineq_knot.numel()),
                         "complementarity": slice(n_eq + ineq_knot.numel(), g.numel())}
        # each row group of the interval as its own function, by name (g_slices): the dynamics (37)-(43),
        # the knot's equalities (44)-(47), the momentum and planar rows (46), (29)-(31), the knot's
        # inequalities (49), (52)-(56), the complementarity (9), (14), (21), (102)
        self.constraints = {name: ca.Function(name, [x, u, x_next, ref, knot_w], [g[rows]],
                                              ["chi", "U", "chi_next", "ref", "knot_weights"], ["g"])
                            for name, rows in self.g_slices.items()}
        # the pieces the structured NLP differentiates (structured_nlp.py)
        self.residual = ca.Function("residual", [x, u, x_next, ref, knot_w], [r_all])
        cheap = ca.vertcat(defect, ca.sumsqr(X.get(x_next, "rho")) - 1, ineq_next[0:self.nc], comp)
        n_kin = eq_knot.numel() - 1
        self.cheap_rows = np.concatenate([np.arange(self.nx), [self.nx + n_kin],
                                          self.g_slices["ineq"].start + np.arange(self.nc),
                                          np.arange(self.g_slices["complementarity"].start, g.numel())])
        self.cheap_constraints = ca.Function("cheap", [x, u, x_next, ref, knot_w], [cheap])

    # ------------------------------------------------------------------ the NLP
    def _build_nlp(self) -> None:
        N, nx, nu = self.N, self.nx, self.nu
        step = nx + nu
        self.n_w = N * step + nx
        growth = self.settings.weights.frame_orientation_growth
        w_frame = np.zeros((N, 5))
        w_frame[:, 0] = self.settings.weights.frame_orientation * np.exp(growth * np.arange(1, N + 1) / N)
        w_frame[-1, 1] = self.settings.weights.terminal_capture
        w_frame[-1, 2] = 1.0
        w_frame[-1, 3] = self.settings.weights.terminal_com
        w_frame[-1, 4] = self.settings.weights.terminal_support
        self.frame_weights = w_frame
        self.lbg = np.tile(self.g_block_lb, N)
        self.ubg = np.tile(self.g_block_ub, N)
        s = self.settings.solver
        self._abort_callback = _AbortCallback(self, self.n_w, N * self.n_g_block)
        opts = {"print_time": False, "iteration_callback": self._abort_callback, "ipopt": {
            "tol": s.tolerance, "constr_viol_tol": s.constraint_tolerance, "max_iter": s.max_iterations,
            "max_cpu_time": s.max_cpu_time, "print_level": s.print_level, "sb": "yes",
            "linear_solver": s.linear_solver, "hessian_approximation": s.hessian,
            "acceptable_tol": s.acceptable_tolerance, "acceptable_iter": s.acceptable_iterations,
            "acceptable_constr_viol_tol": s.constraint_tolerance, "acceptable_compl_inf_tol": 1e-2,
            # the authors' Ipopt options (their C++ planner): scaling, dual step, perturbations
            "nlp_scaling_max_gradient": 100.0, "nlp_scaling_min_value": 1e-6, "dual_inf_tol": 1000.0,
            "compl_inf_tol": 1e-2, "alpha_for_y": "dual-and-full", "required_infeasibility_reduction": 0.8,
            "max_hessian_perturbation": 100.0,
            "mu_strategy": "monotone", "print_timing_statistics": "yes" if s.print_level >= 5 else "no",
            **self._extra_options()}}
        self._opts = opts
        t0 = time.perf_counter()
        if s.derivatives == "structured":
            from .structured_nlp import compiled_nlp_library
            hess = s.hessian
            library = compiled_nlp_library(self, hess)
            if hess == "gauss-newton":
                opts["ipopt"]["hessian_approximation"] = "exact"  # Ipopt calls our nlp_hess_l
            source = library
        else:
            source = self._horizon_nlp()
        self.compile_time_s = time.perf_counter() - t0
        self._source = source
        self._solvers: dict = {}     # (warm, budget) -> Ipopt; ("rti", steps) -> the bounded cycle
        self.solver = self.nlp_solver(warm=False, budget=False)
        self._bounds()

    def _horizon_nlp(self) -> dict:
        """The whole horizon as one SX expression graph (``solver.derivatives: casadi``), which CasADi
        differentiates itself: the fastest to evaluate in its virtual machine."""
        N, nx, step = self.N, self.nx, self.nx + self.nu
        w = ca.SX.sym("w", self.n_w)
        ref = ca.SX.sym("ref", N_REFERENCE)
        gs, cost = [], 0
        for k in range(N):
            o = k * step
            gk, ck = self.interval(w[o:o + nx], w[o + nx:o + step], w[o + step:o + step + nx], ref,
                                   self.frame_weights[k])
            gs.append(gk)
            cost += ck
        return {"x": w, "p": ref, "f": cost, "g": ca.vertcat(*gs)}

    def nlp_solver(self, warm: bool, budget: bool) -> ca.Function:
        """The Ipopt solver: `warm` with the warm start's initial point, pushes and barrier; `budget`
        limited to ``solver.warm_max_cpu_time`` (a cycle), else to ``solver.max_cpu_time``."""
        key = (warm and self.settings.solver.warm_start, budget)
        if key not in self._solvers:
            name = "dcc" + ("_warm" if key[0] else "") + ("_cycle" if budget else "")
            self._solvers[key] = ca.nlpsol(name, "ipopt", self._source, self.ipopt_options(*key))
        return self._solvers[key]

    def rti_solver(self, steps: int | None = None) -> ca.Function:
        """The bounded cycle (``solver.mode: rti``): `steps` (``solver.rti_steps``) full SQP steps through
        the same compiled functions, each QP solved by piqp on the exact Hessian regularised to be convex,
        or by HPIPM on the stage form (``solver.rti_qp``, stage_rti.StageRTI)."""
        steps = self.settings.solver.rti_steps if steps is None else steps
        if ("rti", steps) not in self._solvers and self.settings.solver.rti_qp == "hpipm":
            from .stage_rti import StageRTI
            self._solvers["rti", steps] = StageRTI(self, steps)
        if ("rti", steps) not in self._solvers:
            from .structured_nlp import sqp_functions
            jac_fg, hess_lag, _ = sqp_functions(self)
            self._solvers["rti", steps] = ca.nlpsol(f"dcc_rti_{steps}", "sqpmethod", self._source, {
                "jac_fg": jac_fg, "hess_lag": hess_lag, "qpsol": "piqp", "convexify_strategy": "regularize",
                "max_iter": steps, "max_iter_ls": 0, "print_header": False,
                "print_iteration": False, "print_status": False, "print_time": False, "calc_lam_p": False,
                "error_on_fail": False, "qpsol_options": {"error_on_fail": False, "piqp": {"verbose": False}}})
        return self._solvers["rti", steps]

    def ipopt_options(self, warm: bool, budget: bool) -> dict:
        """nlpsol's options of the Ipopt solver `nlp_solver` builds."""
        s, opts = self.settings.solver, self._opts
        ipopt = dict(opts["ipopt"])
        if warm:
            push = s.warm_start_push
            ipopt.update({"warm_start_init_point": "yes", "warm_start_bound_push": push,
                          "warm_start_mult_bound_push": push, "warm_start_slack_bound_push": push,
                          "warm_start_bound_frac": push, "warm_start_slack_bound_frac": push,
                          "mu_init": s.warm_start_mu})
        if budget:
            ipopt["max_cpu_time"] = s.warm_max_cpu_time
        return {**opts, "ipopt": ipopt}

    def _extra_options(self) -> dict:
        """solver.extra_ipopt_options, 'name=value' separated by ';', numbers parsed."""
        out = {}
        for item in filter(None, (i.strip() for i in self.settings.solver.extra_ipopt_options.split(";"))):
            key, _, value = item.partition("=")
            try:
                out[key.strip()] = int(value) if value.strip().lstrip("-").isdigit() else float(value)
            except ValueError:
                out[key.strip()] = value.strip()
        return out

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
        parts = []
        for k in range(self.N):
            parts += [X[k], U[k]]
        parts.append(X[self.N])
        return np.concatenate(parts)

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (N+1, nx) and controls (N, nu) from w."""
        w = np.asarray(w).ravel()
        step = self.nx + self.nu
        X = np.array([w[k * step:k * step + self.nx] for k in range(self.N + 1)])
        U = np.array([w[k * step + self.nx:(k + 1) * step] for k in range(self.N)])
        return X, U

    def shift(self, sol: Solution, knots: int, refs: References | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(w, lam_x, lam_g) of a solution shifted forward by `knots` (warm start).

        The knots past the old horizon's end are new. Held (the last knot and control repeated),
        they break the dynamics, the momentum equality (46) and the DCC rows of those intervals: the
        force-rate rows alone are off by dt u_f. With ``solver.shift: feasible`` and the cycle's
        references `refs`, they are re-solved instead (:meth:`feasible_tail`), so that the warm start
        is feasible wherever the old last knot allows it. The multipliers are shifted and held
        either way (the tail's own ones gave Ipopt steps it could not compute, measured).
        """
        Xs, Us = shifted_plan(sol.X, sol.U, knots)
        if refs is not None and self.settings.solver.shift == "feasible" and 0 < knots < self.N:
            Xs[self.N - knots:], Us[self.N - knots:] = self.feasible_tail(sol, knots, refs)
        step = self.nx + self.nu
        lx = sol.lam_x
        lx_blocks = [lx[k * step:(k + 1) * step] for k in range(self.N)]
        lx_blocks = lx_blocks[knots:] + [lx_blocks[-1]] * knots
        lam_x = np.concatenate(lx_blocks + [lx[self.N * step:]])
        lam_x[:self.nx] = 0.0  # the new initial state's bound multipliers are recomputed
        lg = sol.lam_g.reshape(self.N, self.n_g_block)
        lam_g = np.concatenate([lg[knots:], np.repeat(lg[-1:], knots, axis=0)]).ravel()
        return self.pack(Xs, Us), lam_x, lam_g

    def tail_problem(self) -> "DCCProblem":
        """The same problem over ``solver.tail_knots`` intervals (built once; its code is cached on disk)."""
        if self._tail is None:
            s = self.settings.solver
            settings = self.settings.replace(**{"horizon.knots": s.tail_knots, "solver.shift": "hold",
                                                "solver.max_iterations": s.tail_max_iterations})
            self._tail = DCCProblem(self.robot, settings, self.sym)
        return self._tail

    def feasible_tail(self, sol: Solution, knots: int, refs: References) -> tuple[np.ndarray, np.ndarray]:
        """States (knots+1, nx) and controls (knots, nu) after a plan's last knot, solved with the same
        constraints and costs, in pieces of ``solver.tail_knots`` intervals (one compiled problem for
        every shift), each from the last knot before it; a piece is held where its solve does worse.

        What it cost goes to ``last_shift`` (``shift_time_s``, ``shift_iterations``, ``shift_held``:
        the pieces held), and from there to the cycle's ``extra``.
        """
        T = self.tail_problem()
        T.abort, T.deadline = self.abort, self.deadline
        tail_refs = dataclasses.replace(refs, relaxation=1.0)
        X, U = [sol.X[-1]], []
        spent_s, spent_it, held_count, worst = 0.0, 0, 0, 0.0
        while len(U) < knots:
            Xg, Ug = np.repeat(X[-1][None, :], T.N + 1, axis=0), np.repeat(sol.U[-1:], T.N, axis=0)
            held = Solution.unsolved(T.pack(Xg, Ug), Xg, Ug, np.tile(sol.lam_g[-self.n_g_block:], T.N),
                                     np.zeros(T.n_w), "held", T.violation(Xg, Ug, tail_refs))
            tail = T.solve(X[-1], tail_refs, guess=held, warm=True, budget=True)
            spent_s, spent_it = spent_s + tail.solve_time_s, spent_it + tail.iterations
            ok = bool(np.all(np.isfinite(tail.w)) and tail.constraint_violation < held.constraint_violation)
            best = tail if ok else held
            held_count += not ok
            worst = max(worst, best.constraint_violation)
            X += list(best.X[1:])
            U += list(best.U)
        self.last_shift = {"shift_time_s": spent_s, "shift_iterations": spent_it, "shift_held": held_count,
                           "shift_violation": worst}
        return np.array(X[:knots + 1]), np.array(U[:knots])

    def violation(self, X: np.ndarray, U: np.ndarray, refs: References) -> float:
        """The largest constraint violation of a plan (states (N+1, nx), controls (N, nu))."""
        p = refs.vector()
        return max(bound_violation(np.asarray(self.interval(X[k], U[k], X[k + 1], p, self.frame_weights[k])[0])
                                   .ravel(), self.g_block_lb, self.g_block_ub) for k in range(self.N))

    # ------------------------------------------------------------------ solving
    def solve_arguments(self, chi0: np.ndarray, refs: References, guess: Solution | None = None,
                        shift_knots: int = 0, unloaded: dict[str, int] | None = None) -> dict:
        """The NLP solver's arguments: bounds with the initial state chi0 fixed (76), references, and
        the start: `guess` shifted by `shift_knots` with its multipliers, or chi0 at every knot.
        `unloaded` maps a foot to a knot from which its points' normal forces are bounded to zero
        (a continuation's step, RecedingHorizonPlanner.lift_off; with (48)-(49) every force of the
        foot is then zero)."""
        lbx, ubx = self.bounds(chi0)
        lbg, ubg = self.knot_bounds_at(chi0, refs)
        for foot, first in (unloaded or {}).items():
            ub = np.full(self.nx, np.inf)
            f_ub = np.full((3, self.nc), np.inf)
            f_ub[2, self.feet_index[foot]] = 0.0
            self.X.set_np(ub, "f", f_ub)
            step = self.nx + self.nu
            for k in range(max(first, 1), self.N + 1):
                ubx[k * step:k * step + self.nx] = np.minimum(ubx[k * step:k * step + self.nx], ub)
        args = {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg, "p": refs.vector()}
        if guess is not None:
            w0, lam_x, lam_g = (self.shift(guess, shift_knots, refs) if shift_knots
                                else (guess.w, guess.lam_x, guess.lam_g))
            w0 = w0.copy()
            w0[:self.nx] = chi0
            args.update(x0=w0, lam_x0=lam_x, lam_g0=lam_g)
        else:
            X0 = np.repeat(chi0[None, :], self.N + 1, axis=0)
            U0 = np.zeros((self.N, self.nu))
            args["x0"] = self.pack(X0, U0)
        return args

    def knot_bounds_at(self, chi0: np.ndarray, refs: References) -> tuple[np.ndarray, np.ndarray]:
        """lbg, ubg with each whole-motion inequality (53)-(56) that the initial state violates, or
        that the first knot the state alone fixes violates, widened, in every interval, to that
        value (KNOT_BOUND_MARGIN beyond it).

        A knot's inequalities (49), (52)-(56) hold at the plans' knots but not always at an estimate:
        measured in MuJoCo, TALOS's right foot landed with the feet 0.124 m apart in its frame
        against (53)'s 0.13, and with both feet loaded no plan can widen that before a step, so
        every solve from there was infeasible (8 cycles in a row). And the Euler step (37) makes the
        first knot's momentum and CoM the state's own: h_1 = h_0 + dt h_dot(chi_0) by (39), with the
        forces and points of chi_0, so a simulated state whose angular momentum grows past (56)'s
        bound within 0.1 s has no plan either (measured: L_x -5.05 at the state, -5.31 at the first
        knot, against 4.8). Widened only as far as those values, recomputed each cycle, the rows
        bound the plan as before once the state meets them."""
        s = self.g_slices["ineq"]
        # the first knot with no control: its momentum and CoM are the state's by (37), (39), (40);
        # (with horizon.interval_end: prediction the rows read each one Euler step on)
        first = chi0 + self.dt * np.asarray(self.dynamics(chi0, np.zeros(self.nu))).ravel()
        g = np.stack([np.asarray(self.constraints["ineq"](x, np.zeros(self.nu), x, refs.vector(),
                                                         self.frame_weights[0])).ravel() for x in (chi0, first)])
        lb, ub = self.g_block_lb[s], self.g_block_ub[s]
        # (53)-(56) only: the feet's distance and heights, the CoM's height, the angular momentum, which
        # a plan cannot always bring back within an interval; a cone (49) or a point's height (52) it can
        whole = np.zeros(g.shape[1], dtype=bool)
        whole[self.nc:self.nc + 6] = True
        g_low, g_high = g.min(axis=0), g.max(axis=0)
        low = whole & (g_low < lb - KNOT_BOUND_MARGIN)          # by more than rounding
        high = whole & (g_high > ub + KNOT_BOUND_MARGIN)
        if not (low.any() or high.any()):
            return self.lbg, self.ubg
        lb_block, ub_block = self.g_block_lb.copy(), self.g_block_ub.copy()
        lb_block[s] = np.where(low, g_low - KNOT_BOUND_MARGIN, lb)
        ub_block[s] = np.where(high, g_high + KNOT_BOUND_MARGIN, ub)
        return np.tile(lb_block, self.N), np.tile(ub_block, self.N)

    def solve(self, chi0: np.ndarray, refs: References, guess: Solution | None = None,
              shift_knots: int = 0, warm: bool = True, budget: bool = False, rti: bool = False,
              unloaded: dict[str, int] | None = None, accept=None) -> Solution:
        """Solve from initial state chi0, from `guess` shifted by `shift_knots`.

        With `accept` (a function of an iterate's states and controls, X and U), Ipopt stops at the
        first iterate that meets every constraint and bound within ``solver.constraint_tolerance`` and
        that `accept` passes: status ``Solved_To_Plan_Checks``, an inexact but feasible plan.

        With ``warm`` (and ``solver.warm_start``) Ipopt starts from the guess's multipliers too,
        with small pushes and barrier; without, it starts from the guess's primal only, as cold.
        Warm solves, and cold ones with ``budget``, stop at ``solver.warm_max_cpu_time``.
        """
        self.last_shift = {}
        args = self.solve_arguments(chi0, refs, guess, shift_knots, unloaded)
        shift = self.last_shift      # the feasible tail's solve, part of the cycle's time
        rti = rti and guess is not None
        solver = self.rti_solver() if rti else self.nlp_solver(warm and guess is not None, budget)
        tolerance = self.settings.solver.constraint_tolerance
        if accept is not None and not rti:
            def watch(w: np.ndarray, g: np.ndarray) -> bool:
                return (max(bound_violation(g, args["lbg"], args["ubg"]), bound_violation(w, args["lbx"], args["ubx"]))
                        <= tolerance and bool(accept(*self.unpack(w))))
            self.iterate_watch = watch
        self.stopped_early = False
        t0 = time.perf_counter()
        try:
            res = solver(**args)
        finally:
            self.iterate_watch = None
        dt = time.perf_counter() - t0 + shift.get("shift_time_s", 0.0)
        stats = solver.stats()
        w = np.asarray(res["x"]).ravel()
        g = np.asarray(res["g"]).ravel()
        viol = bound_violation(g, args["lbg"], args["ubg"])
        X, U = self.unpack(w)
        success = bool(stats.get("success", False))
        status = str(stats.get("return_status", ""))
        if status == "User_Requested_Stop" and self.stopped_early:
            status, success = "Solved_To_Plan_Checks", True
        elif status == "User_Requested_Stop" and not (self.abort is not None and self.abort.is_set()):
            status = "Cycle_Budget_Exceeded"
        if rti:   # a bounded cycle succeeds when its plan is feasible, converged or not
            viol = max(viol, bound_violation(w, args["lbx"], args["ubx"]))
            success = bool(np.all(np.isfinite(w)) and viol <= self.settings.solver.constraint_tolerance)
        return Solution(w=w, lam_g=np.asarray(res["lam_g"]).ravel(), lam_x=np.asarray(res["lam_x"]).ravel(),
                        X=X, U=U, success=success,
                        status=status, iterations=int(stats.get("iter_count", -1)),
                        solve_time_s=dt, cost=float(res["f"]), constraint_violation=viol,
                        # the compiled functions' share of the solve; the rest is Ipopt, mostly MUMPS
                        extra={"function_time_s": float(sum(v for k, v in stats.items()
                                                            if k.startswith("t_wall_nlp_"))),
                               # iterations whose KKT matrix had the wrong inertia: factorised again
                               # with a Hessian perturbation (the rank-deficient contact rows)
                               "inertia_corrections": int(sum(r > 0 for r in stats.get("iterations", {})
                                                              .get("regularization_size", []))),
                               # where the solve started (the shifted plan, the feasible tail's
                               # included): a retry starts there again, without the multipliers
                               "start": args["x0"], **shift})
