"""The whole-body problem holds the robot standing: the first stage of the method's checkable path."""

import numpy as np
import pytest

from dcc_planner_ros.core.problem.complementarity import ComplementarityParameters, interval_normal_residual
from dcc_planner_ros.core.model.robot_model import GRAVITY
from dcc_planner_ros.core.problem.layout import References
from dcc_planner_ros.core.planning.horizon_solve import HorizonSolver
from dcc_planner_ros.core.planning.planner_state import standing_state


@pytest.fixture(scope="module")
def problem(icub_problem):
    return icub_problem


@pytest.fixture(scope="module")
def standing(problem, standing_references):
    chi0 = standing_state(problem)
    return chi0, HorizonSolver(problem).solve(chi0, standing_references(problem, chi0))


def test_standing_start_forces_balance_gravity(problem, standing, icub):
    chi0, _ = standing
    f = problem.X.get_np(chi0, "f")
    p = problem.points(chi0)
    com = problem.X.get_np(chi0, "com")
    assert np.allclose(f.sum(axis=1), -icub.mass * GRAVITY, atol=1e-9)
    torque = sum(np.cross(p[:, i] - com, f[:, i]) for i in range(p.shape[1]))
    assert np.abs(torque).max() < 1e-9
    assert np.abs(p[2]).max() < 1e-9 and (f[2] > 0).all()
    # the CoM state is Pinocchio's CoM of the configuration
    p_B, rho, s = (problem.X.get_np(chi0, k) for k in ("p_B", "rho", "s"))
    assert np.allclose(com, icub.com(icub.pin_configuration(p_B, rho, s)), atol=1e-12)


def test_standing_solve_stays_standing(problem, standing, icub, icub_settings):
    chi0, sol = standing
    assert sol.success, sol.status
    X = problem.X
    m, g = icub.mass, np.linalg.norm(GRAVITY)
    prm = ComplementarityParameters.from_settings(icub_settings.contact)
    mu = icub_settings.contact.friction_coefficient
    for k, chi in enumerate(sol.X):
        f, p = X.get_np(chi, "f"), problem.points(chi)
        # forces carry the weight at every knot, both feet stay on the ground
        assert abs(f[2].sum() - m * g) < 0.02 * m * g
        assert np.abs(p[2]).max() < 1e-3
        # inside the friction cone (49)
        assert (np.hypot(f[0], f[1]) <= mu * f[2] + 1e-6).all()
        # CoM state consistent with the joints (45), checked with numeric Pinocchio
        q = icub.pin_configuration(*(X.get_np(chi, key) for key in ("p_B", "rho", "s")))
        assert np.abs(X.get_np(chi, "com") - icub.com(q)).max() < 1e-4
        # contact points on the feet (44), checked with numeric Pinocchio
        assert np.abs(p.T - icub.contact_positions(q)).max() < 1e-4
    # the chosen normal complementarity holds at every interval
    for k in range(problem.N):
        chi, u = sol.X[k], sol.U[k]
        p, f = problem.points(chi), X.get_np(chi, "f")
        u_f = problem.U.get_np(u, "u_f")
        p_dot = problem.point_velocities(sol.X[k:k + 2], sol.U[k:k + 1])[0]
        p1, f1 = problem.points(sol.X[k + 1]), X.get_np(sol.X[k + 1], "f")
        c = icub_settings.contact
        r = interval_normal_residual(c.normal, c.dcc_discretization, prm, problem.dt, (p[2], f[2], p_dot[2], u_f[2]),
                                     (p1[2], f1[2], p_dot[2], u_f[2]), last=k == problem.N - 1)
        assert r.max() <= icub_settings.solver.constraint_tolerance
    # standing costs almost nothing: the CoM barely moves
    com = np.array([X.get_np(chi, "com") for chi in sol.X])
    assert np.abs(com - com[0]).max() < 5e-3


def test_structured_jacobian_matches_casadi(problem, standing):
    """The compiled, assembled Jacobian of the constraints equals CasADi's own, at a perturbed point."""
    import casadi as ca
    from dcc_planner_ros.core.solvers.structured_nlp import build_nlp_functions
    chi0, sol = standing
    funcs = {f.name(): f for f in build_nlp_functions(problem, "gauss-newton")}
    rng = np.random.default_rng(0)
    w = sol.w + 1e-3 * rng.normal(size=sol.w.size)
    # the settle terms (ground contact, support centre) half on, so their derivatives are checked too
    ref = References(centroid_target=np.zeros(2), foot_yaw=0.0, com_velocity=np.zeros(3), travel_yaw=0.0,
                     frame_rotation=np.eye(3), relaxation=1.0, settle=0.5).vector()
    g_s, J_s = funcs["nlp_jac_g"](w, ref)
    wx = ca.SX.sym("w", problem.n_w)
    step = problem.nx + problem.nu
    g_expr = ca.vertcat(*[problem.interval(wx[k * step:k * step + problem.nx], wx[k * step + problem.nx:(k + 1) * step],
                                           wx[(k + 1) * step:(k + 1) * step + problem.nx], ref,
                                           problem.knot_weights[k])[0] for k in range(problem.N)])
    J_ref = ca.Function("J", [wx], [ca.jacobian(g_expr, wx)])(w)
    assert np.abs(np.asarray(g_s).ravel() - np.asarray(ca.Function("g", [wx], [g_expr])(w)).ravel()).max() < 1e-9
    assert np.abs((J_s - J_ref).full()).max() < 1e-8
