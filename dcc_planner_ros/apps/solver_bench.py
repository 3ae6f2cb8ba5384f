"""The solvers CasADi ships, side by side on one receding-horizon cycle.

One warm-start point is made with the project's own loop: the cold start from standing towards a
goal 1 m ahead, the kinematic robot following the plan's first intervals, the previous plan shifted
(primal and dual) as the next cycle starts from it. From that same point, through the same compiled
functions:

- Ipopt, the project's warm-started solver (the reference: converged);
- Ipopt stopped after a few iterations;
- ``sqpmethod`` with the ``piqp`` QP solver and the exact Hessian (regularised), as a real-time
  iteration: 1, 2 and 5 full steps, no line search;
- the stage form (``horizon.interval_end: prediction``): SQP steps with HPIPM's Riccati QP
  (``solver.rti_qp: hpipm``, core/stage_rti.py), 1, 3 and 5 full steps;
- ``fatrop`` on the stage form, with the stage structure given (x_k, u_k stage-wise, the
  constraints reordered by stage), on an SX graph of the horizon that CasADi differentiates itself,
  and on the compiled interval functions (core/fatrop_nlp.py), with and without a larger first barrier.

Each is reported with its wall time, iterations, the constraint violation it leaves, its cost, and
how far its first control (what the robot executes) is from the converged one.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..core.solvers.fatrop_nlp import FatropSolver
from ..core.solvers.ipopt import IpoptSolver
from ..core.problem.ocp import DCCProblem
from ..core.problem.rows import bound_violation
from ..core.planning.planner_state import standing_state
from ..core.planning.planning_core import PlanningCore
from ..core.planning.references import Goal
from ..core.settings import Settings
from ..core.solvers.structured_nlp import sqp_functions


def warm_start_point(settings: Settings) -> tuple[DCCProblem, dict, dict]:
    """(the planner's Ipopt solver, the warm cycle's solver arguments, the cold start's time and
    iterations) of the second cycle."""
    from .walk import WalkRobot

    core = PlanningCore(settings)
    problem = core.problem
    chi = standing_state(problem)
    robot = WalkRobot(problem, chi)
    goal = Goal(1.0, 0.0, 0.0)
    t0 = time.perf_counter()
    first = core.advance(chi, goal, 0)
    cold_s = time.perf_counter() - t0
    cold = first.solution
    if not cold.success:
        raise RuntimeError(f"the cold start failed ({cold.status}): no warm-start point")
    advance = settings.walk.advance_knots
    chi = robot.follow(first.U, advance)
    refs = core.planner.references(chi, goal)
    args, _ = core.planner.solver.arguments(chi, refs, cold, shift_knots=advance)
    return core.planner.solver.ipopt, args, {"cold_solve_s": cold_s, "cold_iterations": cold.iterations}


def _violation(problem: DCCProblem, args: dict, w: np.ndarray, g: np.ndarray) -> float:
    """The largest violation of a bound of g or of x."""
    return max(bound_violation(g, args["lbg"], args["ubg"]), bound_violation(w, args["lbx"], args["ubx"]))


def solver_cases(settings: Settings, repeats: int = 3, progress=None) -> list[dict]:
    """Each solver from the same warm-start point, `repeats` times; the converged Ipopt solve first
    (the reference of the cost and of the first control)."""
    if settings.solver.derivatives != "structured":
        raise ValueError("the solvers bench calls the compiled library: solver.derivatives must be structured")
    t0 = time.perf_counter()
    ipopt, args, cold = warm_start_point(settings)
    problem = ipopt.problem
    point_s = time.perf_counter() - t0
    _, _, fg = sqp_functions(problem, ipopt.source)
    nx, nu = problem.nx, problem.nu
    advance_s = settings.walk.advance_knots * problem.dt
    first_control = slice(nx, nx + nu)
    base = {"robot": settings.robot.name, "knots": problem.N, "dt": problem.dt, "variables": problem.n_w,
            "constraints": len(problem.lbg), **cold}
    out: list[dict] = []
    reference: dict = {}

    def measures(w: np.ndarray) -> dict:
        """A solution's cost and constraint violation, and its first control against the reference's."""
        f, g = fg(w, args["p"])
        if not reference:
            reference.update(w=w, cost=float(f))
        return {"cost": float(f), "constraint_violation": _violation(problem, args, w, np.asarray(g).ravel()),
                "first_control_difference": float(np.max(np.abs(w[first_control] - reference["w"][first_control]))),
                "reference_cost": reference["cost"]}

    def run(name: str, make, inputs: dict | None = None):
        if progress:
            progress(len(out), 15, name)
        case = {"name": f"solver: {name}", **base}
        walls = []
        try:
            solver = make()
            for _ in range(repeats):                      # the same solve from the same point
                t1 = time.perf_counter()
                res = solver(**(inputs or args))
                walls.append(time.perf_counter() - t1)
        except Exception as ex:                           # a solver that cannot run says why
            case.update(error=str(ex).strip().splitlines()[-1][:300])
            out.append(case)
            return
        stats = solver.stats()
        it = int(stats.get("iter_count", -1))
        median = float(np.median(walls))
        # each iteration split into the NLP's functions and the rest (the linear algebra: MUMPS in
        # Ipopt, the Riccati recursion in fatrop), from the solver's own timers of the last solve
        inner = stats.get("fatrop")
        if inner:
            functions = sum(inner[k] for k in ("eval_hess_time", "eval_jac_time", "eval_cv_time",
                                               "eval_grad_time", "eval_obj_time"))
            linear_algebra = inner["compute_sd_time"]
        else:
            functions = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))
            linear_algebra = walls[-1] - functions
        if it > 0:
            case.update(function_ms_per_iteration=1e3 * functions / it,
                        linear_algebra_ms_per_iteration=1e3 * linear_algebra / it)
        case.update(status=str(stats.get("return_status", stats.get("success", ""))), iterations_median=it, samples=repeats,
                    warm_cycle_s={"median": median, "p95": float(np.percentile(walls, 95))},
                    real_time_factor=median / advance_s, time_per_iteration_ms=1e3 * median / max(it, 1),
                    **measures(np.asarray(res["x"]).ravel()))
        out.append(case)

    run("Ipopt, warm-started, converged (the planner's)", lambda: ipopt.nlp_solver(True, True))
    if not reference:
        raise RuntimeError(f"the reference Ipopt solve did not run: {out[-1].get('error')}")
    # what a solver has to improve on: the shifted previous plan itself, followed without a solve
    out.append({"name": "solver: none, the shifted previous plan", **base, "status": "not solved",
                "iterations_median": 0, "samples": 1, "warm_cycle_s": {"median": 0.0, "p95": 0.0},
                "real_time_factor": 0.0, "time_per_iteration_ms": 0.0,
                **measures(np.asarray(args["x0"], dtype=float))})
    for n in (1, 5, 20):
        def truncated(n=n):
            opts = ipopt.ipopt_options(True, True)
            opts["ipopt"] = {**opts["ipopt"], "max_iter": n}
            return ca.nlpsol(f"ipopt_{n}", "ipopt", ipopt.source, opts)
        run(f"Ipopt stopped after {n} iterations", truncated)
    for n in (1, 2, 5):     # the planner's bounded cycle (solver.mode rti) with n steps
        run(f"SQP real-time iteration, piqp, {n} step{'s' if n > 1 else ''}", lambda n=n: ipopt.rti_solver(n))
    # the stage form (horizon.interval_end prediction): the same point, each interval reading its end
    # at the Euler step; a plan's cost and violation are measured on the problem above (the same on
    # a plan that meets the dynamics)
    stage = DCCProblem(problem.robot, settings.replace(**{"horizon.interval_end": "prediction",
                                                          "solver.rti_qp": "hpipm"}))
    stage_ipopt = IpoptSolver(stage)
    for n in (1, 3, 5):
        run(f"SQP real-time iteration, HPIPM on the stage form, {n} step{'s' if n > 1 else ''}",
            lambda n=n: stage_ipopt.rti_solver(n))
    # fatrop fixes the initial state by rows (core/fatrop_nlp.py): the shifted start's first knot is chi0
    for compiled, mu in ((False, None), (True, None), (True, 1e-2)):
        fatrop_options = {"print_level": 0, "max_iter": 400, "tol": 1e-3, **({"mu_init": mu} if mu else {})}
        fatrop = FatropSolver(stage, fatrop_options, compiled=compiled)
        how = "compiled" if compiled else "CasADi's SX derivatives of the horizon"
        run(f"fatrop on the stage form, {how}{f', mu_init {mu:g}' if mu else ''}, 400 iterations at most",
            lambda fatrop=fatrop: fatrop.solver, fatrop.inputs(args))
    for c in out:
        c["point_s"] = point_s
    return out
