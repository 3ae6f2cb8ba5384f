"""The stage form (horizon.interval_end: prediction, docs/design.md).

Each interval's rows and costs read its end at the Euler step of the dynamics from its own state
and control instead of at the next knot. On a plan that meets the dynamics the two are the same
problem; off it, an interval depends on (x_k, u_k) alone, so the Lagrangian's Hessian has no block
between u_k and x_{k+1} and a Riccati solver (HPIPM, fatrop) can take the NLP stage by stage.
"""

import casadi as ca
import numpy as np
import pytest

from dcc_planner_ros.core.planning.horizon_solve import HorizonSolver
from dcc_planner_ros.core.problem.ocp import DCCProblem
from dcc_planner_ros.core.planning.planner_state import standing_state


def two_knot_problem(icub, icub_settings, icub_symbolic, interval_end):
    """A two-interval problem with CasADi's own derivatives: nothing to compile."""
    settings = icub_settings.replace(**{"horizon.interval_end": interval_end, "horizon.knots": 2,
                                        "solver.derivatives": "casadi"})
    return DCCProblem(icub, settings, icub_symbolic)


@pytest.fixture(scope="module")
def problems(icub, icub_settings, icub_symbolic):
    return {end: two_knot_problem(icub, icub_settings, icub_symbolic, end) for end in ("knot", "prediction")}


def moving_state_and_control(P, seed=3):
    """A state near standing with the joints moved, and a control that moves everything."""
    rng = np.random.default_rng(seed)
    chi = standing_state(P)
    chi[P.X.slices["s"]] += 0.05 * rng.normal(size=P.n)
    u = 0.2 * rng.normal(size=P.nu)
    P.U.set_np(u, "u_f", 20.0 * rng.normal(size=(3, P.nc)))
    return chi, u


def test_the_same_problem_on_a_plan_that_meets_the_dynamics(problems, standing_references):
    knot, pred = problems["knot"], problems["prediction"]
    chi, u = moving_state_and_control(knot)
    refs = standing_references(knot, chi, com_velocity=(0.2, 0.0, 0.0)).vector()
    chi1 = chi + knot.dt * np.asarray(knot.dynamics(chi, u)).ravel()      # the Euler step (37)
    for w in knot.knot_weights:          # an interval inside the horizon, and the last one
        g_knot, c_knot = (np.asarray(v).ravel() for v in knot.interval(chi, u, chi1, refs, w))
        g_pred, c_pred = (np.asarray(v).ravel() for v in pred.interval(chi, u, chi1, refs, w))
        assert np.abs(g_knot).max() > 1.0 and c_knot[0] > 1.0           # not a trivial point
        np.testing.assert_allclose(g_pred, g_knot, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(c_pred, c_knot, rtol=1e-9)
    # off the dynamics the two differ, and only the prediction's knot and defect rows see x_{k+1}
    off = chi1.copy()
    off[knot.X.slices["s"]] += 0.01
    g_knot = np.asarray(knot.interval(chi, u, off, refs, knot.knot_weights[0])[0]).ravel()
    g_pred = np.asarray(pred.interval(chi, u, off, refs, knot.knot_weights[0])[0]).ravel()
    interval_rows = knot.rows.stage_split()[2]
    assert np.abs(g_pred[interval_rows] - g_knot[interval_rows]).max() > 1e-4


def test_each_interval_is_a_stage_of_its_own_state_and_control(problems, standing_references):
    """The interval rows and the cost have no derivative in x_{k+1}; the Hessian of one interval's
    Lagrangian has no (x_k, u_k)-x_{k+1} block. With the next knot read, both do."""
    coupled = {}
    for end, P in problems.items():
        x, u, x1 = ca.SX.sym("x", P.nx), ca.SX.sym("u", P.nu), ca.SX.sym("x1", P.nx)
        chi = standing_state(P)
        refs = standing_references(P, chi).vector()
        g, c = P.interval(x, u, x1, refs, P.knot_weights[-1])
        lam = ca.SX.sym("lam", g.numel())
        stage_rows = P.rows.stage_split()[2].tolist()
        z = ca.vertcat(x, u, x1)
        H = ca.hessian(c + ca.dot(lam, g), z)[0]
        n = P.nx + P.nu
        coupled[end] = (ca.jacobian(ca.vertcat(g[stage_rows], c), x1).nnz(), H[:n, n:].nnz())
        # the defect is the one row block that reads x_{k+1}, through -I
        J_defect = ca.evalf(ca.jacobian(g[P.g_slices["defect"]], x1))
        np.testing.assert_array_equal(np.asarray(J_defect), np.eye(P.nx))
    assert coupled["prediction"] == (0, 0), coupled
    assert min(coupled["knot"]) > 0, coupled


def three_intervals_converged(icub, icub_settings, icub_symbolic, standing_references, **changes):
    """(the problem's solver, chi, references, Ipopt's plan): the stage form on three intervals with CasADi's own
    derivatives, from standing towards a CoM velocity of 0.2 m/s."""
    settings = icub_settings.replace(**{"horizon.interval_end": "prediction", "horizon.knots": 3,
                                        "solver.derivatives": "casadi", **changes})
    P = DCCProblem(icub, settings, icub_symbolic)
    chi = standing_state(P)
    refs = standing_references(P, chi, com_velocity=(0.2, 0.0, 0.0))
    solver = HorizonSolver(P)
    converged = solver.solve(chi, refs)
    assert converged.success
    return solver, chi, refs, converged


def test_real_time_iterations_with_the_riccati_qp_reach_ipopts_optimum(icub, icub_settings, icub_symbolic,
                                                                          standing_references):
    """SQP steps with HPIPM on the stage form (solver.rti_qp hpipm) from standing, towards a CoM
    velocity of 0.2 m/s, on three intervals: they end where Ipopt ends, feasible, at its cost."""
    from dcc_planner_ros.core.problem.rows import bound_violation
    horizon, chi, refs, converged = three_intervals_converged(icub, icub_settings, icub_symbolic, standing_references,
                                                              **{"solver.mode": "rti", "solver.rti_qp": "hpipm"})
    args, _ = horizon.arguments(chi, refs)
    solver = horizon.ipopt.rti_solver(12)
    violation = {}
    for steps in (1, 12):
        solver.steps = steps
        res = solver(**args)
        violation[steps] = max(bound_violation(res["g"], args["lbg"], args["ubg"]),
                               bound_violation(res["x"], args["lbx"], args["ubx"]))
        assert solver.stats()["iter_count"] == steps
    assert violation[12] < 1e-4 < violation[1], violation
    assert res["f"] == pytest.approx(converged.cost, rel=1e-3)


def test_fatrop_takes_the_stage_form_in_its_order_and_reaches_ipopts_optimum(icub, icub_settings, icub_symbolic,
                                                                              standing_references):
    """core/fatrop_nlp.py: the stage form's rows regrouped by stage (the defect x_{k+1} - F(x_k, u_k)
    first, then the rows of (x_k, u_k)), the initial state fixed by rows. fatrop solves it, from
    standing towards a CoM velocity of 0.2 m/s on three intervals, to Ipopt's plan."""
    from dcc_planner_ros.core.solvers.fatrop_nlp import FatropSolver, fatrop_functions, horizon_expressions
    horizon, chi, refs, converged = three_intervals_converged(icub, icub_settings, icub_symbolic, standing_references)
    P = horizon.problem
    funcs, order = fatrop_functions(P)
    F = {f.name(): f for f in funcs}
    # the same rows: the problem's in stage order, and x_0 - chi0 (zero on the plan)
    p = refs.vector()
    g_problem = np.concatenate([np.asarray(P.interval(converged.X[k], converged.U[k], converged.X[k + 1], p,
                                                      P.knot_weights[k])[0]).ravel() for k in range(P.N)])
    g_fatrop = np.asarray(F["nlp_g"](converged.w, np.r_[p, chi])).ravel()
    assert len(g_fatrop) == len(g_problem) + P.nx == sum(order.ng) + P.N * P.nx
    np.testing.assert_allclose(g_fatrop, order.take(g_problem), atol=1e-9)
    np.testing.assert_array_equal(order.back(order.take(g_problem)), g_problem)
    sx_nlp, sx_order = horizon_expressions(P)      # the same order in the horizon's SX expressions
    np.testing.assert_array_equal(sx_order.origin, order.origin)
    np.testing.assert_allclose(np.asarray(sx_nlp(converged.w, np.r_[p, chi])[1]).ravel(), g_fatrop, atol=1e-9)
    # the Hessian of the Lagrangian has no entry between two stages: fatrop's Riccati recursion sees it whole
    step = P.nx + P.nu
    stage = np.minimum(np.arange(P.n_w) // step, P.N)
    rows, cols = (np.array(i) for i in F["nlp_hess_l"].sparsity_out(1).get_triplet())
    assert len(rows) > 0 and np.array_equal(stage[rows], stage[cols])
    # fatrop, a Riccati interior point, ends at Ipopt's plan
    fatrop = FatropSolver(P, {"print_level": 0, "max_iter": 300, "tol": 1e-6}, compiled=False)
    args, _ = horizon.arguments(chi, refs)
    res = fatrop(args)
    g = np.asarray(F["nlp_g"](res["x"], np.r_[p, chi])).ravel()
    from dcc_planner_ros.core.problem.rows import bound_violation
    assert bound_violation(g, order.take(args["lbg"]), order.take(args["ubg"])) < 1e-5
    np.testing.assert_allclose(res["x"][:P.nx], chi, atol=1e-6)
    assert res["f"] == pytest.approx(converged.cost, rel=1e-3)
