"""The stage form's NLP in fatrop's order, on the compiled interval functions.

fatrop (Vanroye et al., a Riccati-based interior point for optimal control) factorises the KKT
system stage by stage; CasADi's interface to it needs the decision vector as
(x_0, u_0, x_1, ..., x_N) -- the problem's own order -- and the constraints as, per stage k, the
gap-closing rows x_{k+1} - F(x_k, u_k) first, then the stage's other rows, which read (x_k, u_k)
only. That is the stage form (``horizon.interval_end: prediction``): each interval's rows other than
the dynamics defect read x_k and u_k, and the knot rows of x_{k+1} belong to stage k + 1. The
initial state, which the problem fixes by bounds on x_0, is fixed here by rows x_0 - chi0 of stage 0
(fatrop takes no bound equal on both sides), with chi0 a parameter after the references.

The functions fatrop calls (``nlp_f``, ``nlp_g``, ``nlp_grad_f``, ``nlp_jac_g``, ``nlp_hess_l``)
are built from the interval derivatives of structured_nlp.py -- generated once, mapped over the
horizon -- with the rows permuted into fatrop's order, and compiled into one library: no CasADi
virtual machine in fatrop's loop, as in the Ipopt path.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .codegen import compile_functions
from .structured_nlp import build_nlp_functions


@dataclass(frozen=True)
class StageOrder:
    """Where each of fatrop's constraint rows comes from, and fatrop's stage sizes."""

    origin: np.ndarray          # per fatrop row: the problem's row, or -1 for an initial-state row
    ng: list[int]               # the stages' non-dynamic rows, length N + 1

    def take(self, problem_rows: np.ndarray) -> np.ndarray:
        """A vector over the problem's rows (bounds, multipliers) in fatrop's order; the initial-state
        rows get 0 (their bounds: x_0 - chi0 = 0)."""
        out = np.zeros(len(self.origin))
        known = self.origin >= 0
        out[known] = np.asarray(problem_rows)[self.origin[known]]
        return out

    def stacked(self) -> list[int]:
        """Fatrop's row i as an index into the problem's rows with the initial-state rows stacked
        after them (g, then x_0 - chi0)."""
        pick = self.origin.copy()
        initial = np.flatnonzero(pick < 0)
        pick[initial] = int(self.origin.max()) + 1 + np.arange(len(initial))
        return pick.tolist()

    def positions(self) -> list[int]:
        """Per problem row, its row in fatrop's order."""
        known = np.flatnonzero(self.origin >= 0)
        where = np.zeros(int(self.origin.max()) + 1, dtype=int)
        where[self.origin[known]] = known
        return where.tolist()

    def back(self, fatrop_rows: np.ndarray) -> np.ndarray:
        """A vector over fatrop's rows back in the problem's order (the initial-state rows dropped)."""
        return np.asarray(fatrop_rows)[self.positions()]


def stage_order(problem) -> StageOrder:
    """Per stage k: the defect of interval k (x_{k+1}), then the initial-state rows (k = 0) or the
    knot rows of x_k read at the end of interval k - 1 (k >= 1), then the interval rows of (x_k, u_k)."""
    N, nx, n_block = problem.N, problem.nx, problem.n_g_block
    defect, knot, interval = problem.rows.stage_split()
    origin: list[int] = []
    for k in range(N + 1):
        if k < N:
            origin += list(k * n_block + defect)
        origin += [-1] * nx if k == 0 else list((k - 1) * n_block + knot)
        if k < N:
            origin += list(k * n_block + interval)
    ng = [nx + len(interval)] + [len(knot) + len(interval)] * (N - 1) + [len(knot)]
    return StageOrder(np.array(origin), ng)


def horizon_expressions(problem) -> tuple[ca.Function, StageOrder]:
    """The fatrop-order NLP as one SX function ``nlp`` (x, p) -> (f, g) of the whole horizon, for
    CasADi to differentiate itself (its virtual machine evaluates the derivatives)."""
    _stage_form(problem)
    order = stage_order(problem)
    N, nx, nu, step = problem.N, problem.nx, problem.nu, problem.nx + problem.nu
    n_ref = problem.interval.size1_in(3)
    w, par = ca.SX.sym("x", problem.n_w), ca.SX.sym("p", n_ref + nx)
    refs, chi0 = par[:n_ref], par[n_ref:]
    rows, costs = [], []
    for k in range(N):
        o = k * step
        g_k, c_k = problem.interval(w[o:o + nx], w[o + nx:o + step], w[o + step:o + step + nx], refs,
                                    problem.knot_weights[k])
        rows.append(g_k)
        costs.append(c_k)
    g = ca.vertcat(*rows, w[:nx] - chi0)[order.stacked()]
    return ca.Function("nlp", [w, par], [sum(costs), g], ["x", "p"], ["f", "g"]), order


def _stage_form(problem) -> None:
    if problem.settings.horizon.interval_end != "prediction":
        raise ValueError("fatrop needs the stage form: horizon.interval_end must be prediction")


def fatrop_functions(problem) -> tuple[list[ca.Function], StageOrder]:
    """The named functions fatrop's CasADi interface calls, on x = w and p = (references, chi0)."""
    _stage_form(problem)
    order = stage_order(problem)
    base = {f.name(): f for f in build_nlp_functions(problem, "exact")}
    nx, n_w = problem.nx, problem.n_w
    n_ref = base["nlp"].size1_in(1)
    w, par = ca.MX.sym("x", n_w), ca.MX.sym("p", n_ref + nx)
    refs, chi0 = par[:n_ref], par[n_ref:]
    f, g = base["nlp"](w, refs)
    g_f = ca.vertcat(g, w[:nx] - chi0)[order.stacked()]
    _, jac = base["nlp_jac_g"](w, refs)
    J_f = ca.vertcat(jac, ca.horzcat(ca.MX.eye(nx), ca.MX(nx, n_w - nx)))[order.stacked(), :]
    _, grad_f = base["nlp_grad_f"](w, refs)
    lam_f, lam_gf = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", len(order.origin))
    # the problem's multipliers from fatrop's (the initial rows are linear: nothing in the Hessian)
    lam_g = lam_gf[order.positions()]
    H = ca.triu2symm(base["nlp_hess_l"](w, refs, lam_f, lam_g))
    grad_lag = lam_f * grad_f + J_f.T @ lam_gf
    funcs = [
        ca.Function("nlp", [w, par], [f, g_f], ["x", "p"], ["f", "g"]),
        ca.Function("nlp_f", [w, par], [f], ["x", "p"], ["f"]),
        ca.Function("nlp_g", [w, par], [g_f], ["x", "p"], ["g"]),
        ca.Function("nlp_grad_f", [w, par], [grad_f], ["x", "p"], ["grad_f_x"]),
        ca.Function("nlp_jac_g", [w, par], [g_f, J_f], ["x", "p"], ["g", "jac_g_x"]),
        ca.Function("nlp_grad", [w, par, lam_f, lam_gf], [f, g_f, grad_lag, ca.MX(par.numel(), 1)],
                    ["x", "p", "lam_f", "lam_g"], ["f", "g", "grad_gamma_x", "grad_gamma_p"]),
        ca.Function("nlp_hess_l", [w, par, lam_f, lam_gf], [grad_lag, H],
                    ["x", "p", "lam_f", "lam_g"], ["grad_gamma_x", "hess_gamma_x_x"]),
    ]
    return funcs, order


@dataclass
class FatropSolver:
    """fatrop on the stage form: call with the problem's solver arguments (those of
    ``HorizonSolver.arguments``); returns the result in the problem's order.

    `compiled`: fatrop calls the compiled library of fatrop_functions; without, CasADi differentiates
    the horizon's SX expressions (horizon_expressions) itself, in its virtual machine."""

    problem: object
    options: dict
    compiled: bool = True

    def __post_init__(self):
        P = self.problem
        if self.compiled:
            funcs, self.order = fatrop_functions(P)
            oracle = compile_functions(funcs, "dcc_nlp_fatrop", opt="-O1", return_path=True)
        else:
            oracle, self.order = horizon_expressions(P)
        self.solver = ca.nlpsol("fatrop", "fatrop", oracle, {
            "structure_detection": "manual", "N": P.N, "nx": [P.nx] * (P.N + 1), "nu": [P.nu] * P.N + [0],
            "ng": self.order.ng, "print_time": False, "error_on_fail": False, "calc_lam_p": False,
            "fatrop": self.options})

    def inputs(self, args: dict) -> dict:
        """The problem's solver arguments in fatrop's form: the initial state by rows, not by bounds."""
        P, order = self.problem, self.order
        nx = P.nx
        lbx, ubx = np.array(args["lbx"], dtype=float), np.array(args["ubx"], dtype=float)
        chi0 = lbx[:nx].copy()
        lbx[:nx], ubx[:nx] = P.x_lb, P.x_ub
        inputs = {"x0": args["x0"], "lbx": lbx, "ubx": ubx, "lbg": order.take(args["lbg"]),
                  "ubg": order.take(args["ubg"]), "p": np.r_[args["p"], chi0]}
        if "lam_g0" in args:
            inputs.update(lam_x0=args["lam_x0"], lam_g0=order.take(args["lam_g0"]))
        return inputs

    def __call__(self, args: dict) -> dict:
        res = self.solver(**self.inputs(args))
        stats = self.solver.stats()
        return {"x": np.asarray(res["x"]).ravel(), "f": float(res["f"]),
                "lam_g": self.order.back(np.asarray(res["lam_g"]).ravel()),
                "lam_x": np.asarray(res["lam_x"]).ravel(), "stats": stats}
