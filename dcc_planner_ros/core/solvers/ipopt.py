"""Ipopt on the DCC problem's NLP: its options, its run control (abort, CPU deadline, an iterate
watch) and its statuses.

Built from a :class:`~dcc_planner_ros.core.problem.ocp.DCCProblem` and apart from it: the problem
says what the NLP is, the NLP source (structured_nlp.nlp_source) how Ipopt evaluates it, and this
module how a solve runs and what it reports. Where a solve starts is the planning policies'
(core.planning); they hand :meth:`IpoptSolver.run` the nlpsol arguments.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..problem.rows import bound_violation
from .solution import Solution, SolveReport
from .structured_nlp import nlp_source, sqp_functions


class _AbortCallback(ca.Callback):
    """Ipopt's iteration callback: asks Ipopt to stop when the solver's ``abort`` event is set, its
    deadline has passed, or its iterate watch takes the iterate."""

    def __init__(self, solver: "IpoptSolver", n_w: int, n_g: int):
        ca.Callback.__init__(self)
        self.solver, self.n_w, self.n_g = solver, n_w, n_g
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
        abort, deadline, watch = self.solver.abort, self.solver.deadline, self.solver.iterate_watch
        # Ipopt calls back from the solving thread: its CPU time is the solve's, whatever else runs
        stop = (abort is not None and abort.is_set()) or (deadline is not None and time.thread_time() > deadline)
        if not stop and watch is not None and watch(np.asarray(arg[0]).ravel(), np.asarray(arg[2]).ravel()):
            self.solver.stopped_early = stop = True
        return [1 if stop else 0]


def parse_options(text: str) -> dict:
    """Ipopt options written 'name=value' separated by ';' (solver.extra_ipopt_options), numbers parsed."""
    out = {}
    for item in filter(None, (i.strip() for i in text.split(";"))):
        key, _, value = item.partition("=")
        try:
            out[key.strip()] = int(value) if value.strip().lstrip("-").isdigit() else float(value)
        except ValueError:
            out[key.strip()] = value.strip()
    return out


class IpoptSolver:
    """The problem's Ipopt solvers, one per (warm, budget), and the bounded cycle (``solver.mode: rti``).

    ``abort`` (a threading.Event: set, it stops the solve in progress, at node shutdown), ``deadline``
    (the time.thread_time() after which a solve stops: a warm cycle's CPU budget) and the iterate
    watch of :meth:`run` are read at every Ipopt iteration."""

    def __init__(self, problem):
        self.problem = problem
        self.settings = problem.settings
        self.abort = None
        self.deadline = None
        # called with each Ipopt iterate (w, g): True stops the solve there (an inexact cycle whose
        # iterate already passes the plan checks); stopped_early says that it did
        self.iterate_watch = None
        self.stopped_early = False
        s = self.settings.solver
        self._abort_callback = _AbortCallback(self, problem.n_w, problem.N * problem.n_g_block)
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
            **parse_options(s.extra_ipopt_options)}}
        if s.derivatives == "structured" and s.hessian == "gauss-newton":
            opts["ipopt"]["hessian_approximation"] = "exact"  # Ipopt calls our nlp_hess_l
        self._opts = opts
        t0 = time.perf_counter()
        self.source = nlp_source(problem)
        self.compile_time_s = time.perf_counter() - t0
        self._solvers: dict = {}     # (warm, budget[, mu]) -> Ipopt; ("rti", steps) -> the bounded cycle
        self.nlp_solver(warm=False, budget=False)

    def nlp_solver(self, warm: bool, budget: bool, mu: float | None = None) -> ca.Function:
        """The Ipopt solver: `warm` with the warm start's initial point, pushes and barrier (`mu`, else
        ``solver.warm_start_mu``); `budget` limited to ``solver.warm_max_cpu_time`` (a cycle), else to
        ``solver.max_cpu_time``."""
        warm = warm and self.settings.solver.warm_start
        plain = mu is None or not warm or mu == self.settings.solver.warm_start_mu
        key = (warm, budget) if plain else (warm, budget, mu)
        if key not in self._solvers:
            name = "dcc" + ("_warm" if warm else "") + ("_cycle" if budget else "") + ("_mu" if len(key) > 2 else "")
            self._solvers[key] = ca.nlpsol(name, "ipopt", self.source, self.ipopt_options(*key))
        return self._solvers[key]

    def rti_solver(self, steps: int | None = None) -> ca.Function:
        """The bounded cycle (``solver.mode: rti``): `steps` (``solver.rti_steps``) full SQP steps through
        the same compiled functions, each QP solved by piqp on the exact Hessian regularised to be convex,
        or by HPIPM on the stage form (``solver.rti_qp``, stage_rti.StageRTI)."""
        steps = self.settings.solver.rti_steps if steps is None else steps
        if ("rti", steps) not in self._solvers and self.settings.solver.rti_qp == "hpipm":
            from .stage_rti import StageRTI
            self._solvers["rti", steps] = StageRTI(self.problem, self.source, steps)
        if ("rti", steps) not in self._solvers:
            jac_fg, hess_lag, _ = sqp_functions(self.problem, self.source)
            self._solvers["rti", steps] = ca.nlpsol(f"dcc_rti_{steps}", "sqpmethod", self.source, {
                "jac_fg": jac_fg, "hess_lag": hess_lag, "qpsol": "piqp", "convexify_strategy": "regularize",
                "max_iter": steps, "max_iter_ls": 0, "print_header": False,
                "print_iteration": False, "print_status": False, "print_time": False, "calc_lam_p": False,
                "error_on_fail": False, "qpsol_options": {"error_on_fail": False, "piqp": {"verbose": False}}})
        return self._solvers["rti", steps]

    def ipopt_options(self, warm: bool, budget: bool, mu: float | None = None) -> dict:
        """nlpsol's options of the Ipopt solver `nlp_solver` builds."""
        s, opts = self.settings.solver, self._opts
        ipopt = dict(opts["ipopt"])
        if warm:
            push = s.warm_start_push
            ipopt.update({"warm_start_init_point": "yes", "warm_start_bound_push": push,
                          "warm_start_mult_bound_push": push, "warm_start_slack_bound_push": push,
                          "warm_start_bound_frac": push, "warm_start_slack_bound_frac": push,
                          "mu_init": s.warm_start_mu if mu is None else mu})
        if budget:
            ipopt["max_cpu_time"] = s.warm_max_cpu_time
        return {**opts, "ipopt": ipopt}

    def run(self, args: dict, warm: bool = False, budget: bool = False, rti: bool = False,
            accept=None, mu: float | None = None) -> Solution:
        """One solve with nlpsol's arguments `args` (x0 and, warm, the multipliers lam_x0, lam_g0).

        With `accept` (a function of an iterate's Plan), Ipopt stops at the first iterate that meets
        every constraint and bound within ``solver.constraint_tolerance`` and that `accept` passes:
        status ``Solved_To_Plan_Checks``, an inexact but feasible plan. Stopped by ``abort`` the status is
        Ipopt's ``User_Requested_Stop``; by the deadline, ``Cycle_Budget_Exceeded``. The bounded cycle
        (`rti`) succeeds when its plan is feasible, converged or not."""
        P = self.problem
        solver = self.rti_solver() if rti else self.nlp_solver(warm, budget, mu)
        tolerance = self.settings.solver.constraint_tolerance
        if accept is not None and not rti:
            def watch(w: np.ndarray, g: np.ndarray) -> bool:
                return (max(bound_violation(g, args["lbg"], args["ubg"]), bound_violation(w, args["lbx"], args["ubx"]))
                        <= tolerance and bool(accept(P.unpack(w))))
            self.iterate_watch = watch
        self.stopped_early = False
        t0 = time.perf_counter()
        try:
            res = solver(**args)
        finally:
            self.iterate_watch = None
        dt = time.perf_counter() - t0
        stats = solver.stats()
        w = np.asarray(res["x"]).ravel()
        g = np.asarray(res["g"]).ravel()
        viol = bound_violation(g, args["lbg"], args["ubg"])
        success = bool(stats.get("success", False))
        status = str(stats.get("return_status", ""))
        if status == "User_Requested_Stop" and self.stopped_early:
            status, success = "Solved_To_Plan_Checks", True
        elif status == "User_Requested_Stop" and not (self.abort is not None and self.abort.is_set()):
            status = "Cycle_Budget_Exceeded"
        if rti:
            viol = max(viol, bound_violation(w, args["lbx"], args["ubx"]))
            success = bool(np.all(np.isfinite(w)) and viol <= tolerance)
        report = SolveReport(
            # the compiled functions' share of the solve; the rest is Ipopt, mostly MUMPS
            function_time_s=float(sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))),
            # iterations whose KKT matrix had the wrong inertia: factorised again with a Hessian
            # perturbation (the rank-deficient contact rows)
            inertia_corrections=int(sum(r > 0 for r in stats.get("iterations", {}).get("regularization_size", []))),
            # where the solve started: a retry starts there again, without the multipliers
            start=np.asarray(args["x0"]))
        return Solution(plan=P.unpack(w), lam_g=np.asarray(res["lam_g"]).ravel(),
                        lam_x=np.asarray(res["lam_x"]).ravel(), success=success, status=status,
                        iterations=int(stats.get("iter_count", -1)), solve_time_s=dt, cost=float(res["f"]),
                        constraint_violation=viol, report=report)
