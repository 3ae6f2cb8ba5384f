"""The warm start's feasible shift: the knots past the old horizon's end re-solved, not held.

A plan that moves (here the CoM asked sideways, so the forces shift between the feet) ends with
non-zero force rates; held, the new tail breaks the dynamics there by dt u_f. Re-solved from the
old last knot, the shifted plan meets every constraint of the problem and the walk's own checks.
"""

import dataclasses

import numpy as np
import pytest

from dcc_planner_ros.core.planning.planner_state import standing_state
from dcc_planner_ros.core.planning.receding_horizon import RecedingHorizonPlanner


@pytest.fixture(scope="module")
def swaying(icub_problem, standing_references):
    """(planner, a converged plan from standing with the CoM asked to the left at 5 cm/s, its references)."""
    planner = RecedingHorizonPlanner(icub_problem)
    chi0 = standing_state(icub_problem)
    refs = standing_references(icub_problem, chi0, com_velocity=(0.0, 0.05, 0.0))
    sol = planner.solver.solve(chi0, refs)
    assert sol.success, sol.status
    return planner, sol, refs


def test_the_held_tail_breaks_the_dynamics(swaying):
    planner, sol, refs = swaying
    problem = planner.problem
    plan = problem.unpack(planner.warm_start.shift(sol, 2)[0])
    X, U = plan.X, plan.U
    # the plan ends with the forces still changing: held, the tail's force-rate rows are off by dt u_f
    u_f = problem.U.get_np(sol.U[-1], "u_f")
    assert np.abs(u_f).max() > 1.0
    assert problem.violation(X, U, refs) >= 0.99 * problem.dt * np.abs(u_f).max()


@pytest.mark.parametrize("knots", [1, 2, 3])   # 3: two tail pieces of solver.tail_knots
def test_the_feasible_shift_meets_every_constraint_and_check(swaying, icub_settings, knots):
    planner, sol, refs = swaying
    problem = planner.problem
    w, lam_x, lam_g, tail = planner.warm_start.shift(sol, knots, refs)
    plan = problem.unpack(w)
    X, U = plan.X, plan.U
    tol = icub_settings.solver.constraint_tolerance
    assert tail.held == 0      # every tail interval solved, none held
    # the knots kept are the plan's own, from `knots` on
    assert np.array_equal(X[:problem.N + 1 - knots], sol.X[knots:])
    assert np.array_equal(U[:problem.N - knots], sol.U[knots:])
    # every row of the problem holds on the shifted plan: dynamics (37)-(43), (44)-(47), (48)-(56), DCC (14)
    assert problem.violation(X, U, refs) <= tol
    # and the walk's independent checks, with numeric Pinocchio, at every knot
    check = planner.check(problem.plan(X, U))
    assert check.max_complementarity_residual <= tol
    assert check.max_com_consistency_error <= 1e-4
    assert check.max_contact_point_error <= 1e-4
    assert check.max_friction_violation <= 1e-6
    assert check.max_loaded_slip_speed <= 0.01
    # the tail still carries the weight: forces balance gravity up to the momentum's change (39)
    m, g = problem.robot.mass, 9.81
    for chi in X[-knots:]:
        assert abs(problem.X.get_np(chi, "f")[2].sum() - m * g) < 0.05 * m * g
    # the multipliers are the plan's, shifted and held
    step = problem.nx + problem.nu
    assert np.array_equal(lam_g[:(problem.N - knots) * problem.n_g_block], sol.lam_g[knots * problem.n_g_block:])
    assert np.array_equal(lam_x[problem.nx:(problem.N - knots) * step], sol.lam_x[knots * step + problem.nx:problem.N * step])


def test_a_solve_records_the_feasible_shift_it_started_from(swaying):
    """The retry after a failed warm solve starts from the recorded start, with no second tail solve."""
    planner, sol, refs = swaying
    problem = planner.problem
    chi = sol.X[2]
    w0 = planner.warm_start.shift(sol, 2, refs)[0].copy()
    w0[:problem.nx] = chi
    warm = planner.solver.solve(chi, refs, guess=sol, shift_knots=2, budget=True)
    assert warm.report.tail.iterations > 0 and warm.report.tail.held == 0
    assert np.array_equal(warm.report.start, w0)


def test_a_checked_cycle_stops_at_a_feasible_iterate_that_passes_the_plan_checks(swaying, icub_settings):
    """solver.mode checked: Ipopt stops at the first iterate that meets every row and bound and that the
    walk's checks pass; that plan is physics by the same checks as a converged one, in no more
    iterations."""
    planner, sol, refs = swaying
    problem = planner.problem
    chi = sol.X[2]
    faster = dataclasses.replace(refs, com_velocity=np.array([0.0, 0.1, 0.0]))     # work for the solve to do
    converged = planner.solver.solve(chi, faster, guess=sol, shift_knots=2, budget=True)
    checked = planner.solver.solve(chi, faster, guess=sol, shift_knots=2, budget=True, accept=planner.iterate_passes)
    assert converged.success and converged.status.startswith("Solve")
    assert checked.success and checked.status == "Solved_To_Plan_Checks"
    assert checked.iterations <= converged.iterations
    tol = icub_settings.solver.constraint_tolerance
    assert checked.constraint_violation <= tol
    assert problem.violation(checked.X, checked.U, faster) <= tol
    check = planner.check(checked)
    assert planner.passes(check)
    assert check.max_loaded_slip_speed <= 0.01 and check.max_contact_product <= 0.02
    assert check.max_com_consistency_error <= 1e-4
    m, g = problem.robot.mass, 9.81       # the plan still carries the weight at every knot (39)
    for x in checked.X:
        assert abs(problem.X.get_np(x, "f")[2].sum() - m * g) < 0.1 * m * g
    assert planner.solver.ipopt.iterate_watch is None      # the watch is the one solve's only
