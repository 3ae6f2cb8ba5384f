"""The planner's state chi (eq. 76) from a robot configuration, and the standing start.

The estimator gives joints and the floating base (q, nu); the planner's state
also holds the contact points, CoM and centroidal momentum, which follow from
the kinematics (eqs. 44-46), and the contact forces, which no sensor gives:
they are carried over from the previous plan, or, at a standing start, the
distribution that balances the weight (computed here, not typed in).
"""

from __future__ import annotations

import numpy as np

from ..problem.layout import References
from ..problem.ocp import DCCProblem, WHOLE_MOTION_TERMS
from ..model.robot_model import GRAVITY, STANDARD_GRAVITY


# a point carrying force this close to the ground is on it: the plans' constraints hold to 1e-4 [m]
ON_GROUND = 1e-4


def standing_forces(problem: DCCProblem, points: np.ndarray, com: np.ndarray) -> np.ndarray:
    """Contact forces (3, n_c) that balance the robot's weight standing (balanced_forces)."""
    return balanced_forces(points, com, problem.robot.mass)


def balanced_forces(points: np.ndarray, com: np.ndarray, m: float) -> np.ndarray:
    """Contact forces (3, n_c) at `points` (3, n_c) that balance the gravity of a mass m [kg] with no
    moment about the CoM, nearest to equal shares.

    min sum |f_i - m|g|/n_c e3|^2  s.t.  sum f_i = -m g,  sum (p_i - x) x f_i = 0   (eq. 39 with h' = 0)
    """
    nc = points.shape[1]
    A = np.zeros((6, 3 * nc))
    for i in range(nc):
        A[0:3, 3 * i:3 * i + 3] = np.eye(3)
        r = points[:, i] - com
        A[3:6, 3 * i:3 * i + 3] = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    b = np.concatenate([-m * GRAVITY, np.zeros(3)])
    f_bar = np.tile([0.0, 0.0, m * STANDARD_GRAVITY / nc], nc)
    f = f_bar + A.T @ np.linalg.solve(A @ A.T, b - A @ f_bar)
    return f.reshape(nc, 3).T


def state_from_configuration(problem: DCCProblem, p_B, rho_B, s, nu=None, forces=None) -> np.ndarray:
    """chi (eq. 76) from the base pose, joints, optional velocity nu = (v_B, omega_B, s') and forces."""
    sym, X = problem.sym, problem.X
    n = problem.n
    nu = np.zeros(6 + n) if nu is None else np.asarray(nu, dtype=float)
    p = np.asarray(sym.contact_positions(p_B, rho_B, s))
    com = np.asarray(sym.com(p_B, rho_B, s)).ravel()
    h = np.asarray(sym.centroidal_momentum(p_B, rho_B, s, nu)).ravel()
    f = standing_forces(problem, p, com) if forces is None else np.asarray(forces, dtype=float)
    chi = np.zeros(problem.nx)
    X.set_np(chi, "f", f)
    if "p" in X.slices:
        X.set_np(chi, "p", p)
    X.set_np(chi, "h", h)
    X.set_np(chi, "com", com)
    X.set_np(chi, "p_B", p_B)
    X.set_np(chi, "rho", rho_B)
    X.set_np(chi, "s", s)
    return chi


def standing_state(problem: DCCProblem, yaw: float = 0.0, xy=(0.0, 0.0)) -> np.ndarray:
    """chi of the robot standing at its posture, feet flat on the ground, weight balanced."""
    q = problem.robot.standing_configuration(yaw=yaw, xy=xy)
    p_B, rho_B, s = problem.robot.planner_state(q)
    return state_from_configuration(problem, p_B, rho_B, s)



def state_from_estimate(problem: DCCProblem, p_B, rho_B, s, v_B, omega_B, s_dot, forces=None,
                        contact_height: float = 2e-3) -> np.ndarray:
    """chi (eq. 76) from an estimated base pose and twist (base frame) and joints.

    Contact points, CoM and centroidal momentum follow from the kinematics (eqs. 44-46,
    h = CMM nu). The forces, which no estimator gives, are the previous plan's at this
    time (`forces`), or the standing distribution. A contact point within `contact_height`
    of the ground that carries force is put on it: an estimate's millimetre of error would
    otherwise leave the point carrying force in the air, where the DCC of the first interval
    (eq. 14) allows no force, or below the ground (52); a point higher up carries none. Contact
    points that are states are moved down; contact points of the joints (settings.contact.points:
    kinematic) are put on the ground by the least change of the base's height and the joints
    (put_on_ground), where one is farther than ON_GROUND from it. A sole on a compliant ground
    sinks and rolls with its centre of pressure (measured in MuJoCo: 0.1-0.4 mm), which leaves
    some loaded points below the ground and some above, and no feasible first interval: a
    loaded foot does not move, so it cannot flatten itself.
    """
    nu = np.concatenate([v_B, omega_B, s_dot])
    p_B, rho_B, s = (np.asarray(v, float) for v in (p_B, rho_B, s))
    chi = state_from_configuration(problem, p_B, rho_B, s, nu, forces)
    X = problem.X
    p, f = problem.points(chi).copy(), X.get_np(chi, "f").copy()
    carrying = f[2] > 0.0
    down = carrying & (p[2] <= contact_height)
    f[:, carrying & ~down] = 0.0
    if problem.kinematic_points and down.any() and np.abs(p[2, down]).max() > ON_GROUND:
        p_B, s = put_on_ground(problem, p_B, rho_B, s, down)
        return state_from_configuration(problem, p_B, rho_B, s, nu, f)
    X.set_np(chi, "f", f)
    if problem.kinematic_points:
        return chi
    p[2, down] = 0.0
    p[2] = np.maximum(p[2], 0.0)                                                          # (52)
    X.set_np(chi, "p", p)
    return chi


def put_on_ground(problem: DCCProblem, p_B, rho_B, s, down: np.ndarray, steps: int = 3):
    """(p_B, s) with the contact points `down` at height 0: the least-squares change of the base's
    height and the joints (Gauss-Newton, minimum norm), the base's orientation and x, y kept."""
    p_B, s = p_B.copy(), s.copy()
    for _ in range(steps):
        z, dz_ds = (np.asarray(v) for v in problem.sym.contact_heights_jacobian(p_B, rho_B, s))
        z = z.ravel()[down]
        if np.abs(z).max() <= 1e-3 * ON_GROUND:
            break
        J = np.hstack([np.ones((int(down.sum()), 1)), dz_ds[down]])       # d z / d (p_B,z, s)
        step = -np.linalg.lstsq(J, z, rcond=None)[0]
        p_B[2] += step[0]
        s = s + step[1:]
    return p_B, s


def forces_at(problem: DCCProblem, X_plan: np.ndarray, t: float) -> np.ndarray:
    """The forces (3, n_c) of a plan's states at time t from its start (linear between knots, eq. 42)."""
    k = min(max(t / problem.dt, 0.0), problem.N)
    k0 = min(int(k), problem.N - 1)
    a = k - k0
    f0, f1 = problem.X.get_np(X_plan[k0], "f"), problem.X.get_np(X_plan[k0 + 1], "f")
    return (1 - a) * f0 + a * f1


KNOT_BOUND_MARGIN = 1e-6
"""How far beyond an initial state's own value a knot inequality it violates is widened, and the
least violation that counts (knot_bounds_at)."""


def knot_bounds_at(problem: DCCProblem, chi0: np.ndarray, refs: References) -> tuple[np.ndarray, np.ndarray]:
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
    s = problem.g_slices["knot_inequalities"]
    # the first knot with no control: its momentum and CoM are the state's by (37), (39), (40);
    # (with horizon.interval_end: prediction the rows read each one Euler step on)
    first = chi0 + problem.dt * np.asarray(problem.dynamics(chi0, np.zeros(problem.nu))).ravel()
    g = np.stack([np.asarray(problem.constraints["knot_inequalities"](
        x, np.zeros(problem.nu), x, refs.vector(), problem.knot_weights[0])).ravel() for x in (chi0, first)])
    lb, ub = problem.g_block_lb[s], problem.g_block_ub[s]
    # (53)-(56) only: the feet's distance and heights, the CoM's height, the angular momentum, which
    # a plan cannot always bring back within an interval; a cone (49) or a point's height (52) it can
    whole = np.zeros(g.shape[1], dtype=bool)
    for name in WHOLE_MOTION_TERMS:
        whole[problem.rows.term_rows(name, within="knot_inequalities")] = True
    g_low, g_high = g.min(axis=0), g.max(axis=0)
    low = whole & (g_low < lb - KNOT_BOUND_MARGIN)          # by more than rounding
    high = whole & (g_high > ub + KNOT_BOUND_MARGIN)
    if not (low.any() or high.any()):
        return problem.lbg, problem.ubg
    lb_block, ub_block = problem.g_block_lb.copy(), problem.g_block_ub.copy()
    lb_block[s] = np.where(low, g_low - KNOT_BOUND_MARGIN, lb)
    ub_block[s] = np.where(high, g_high + KNOT_BOUND_MARGIN, ub)
    return np.tile(lb_block, problem.N), np.tile(ub_block, problem.N)
