"""The warm start of a cycle: the previous plan shifted by the knots the robot advanced, and the
knots past its end, held or solved (the feasible tail).

A solution (primal and dual) shifts by whole blocks, since the decision vector and the constraints
come in N equal blocks, one per interval (ocp.DCCProblem).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..problem.layout import References
from ..problem.ocp import DCCProblem
from ..solvers.solution import Solution, TailCost
from .horizon_solve import HorizonSolver


class WarmStart:
    """Shifts a solution for the next cycle; with ``solver.shift: feasible`` re-solves its new knots
    on a problem of ``solver.tail_knots`` intervals (built at the first shift, or by :meth:`prepare`)."""

    def __init__(self, problem: DCCProblem):
        self.problem = problem
        self.settings = problem.settings
        self._tail: HorizonSolver | None = None

    def prepare(self) -> None:
        """Build the tail's problem now, not in the first warm cycle (about 100 MB and a second)."""
        if self.settings.solver.shift == "feasible":
            self.tail_solver()

    def tail_solver(self) -> HorizonSolver:
        """The solver of the same problem over ``solver.tail_knots`` intervals (its code is cached on disk)."""
        if self._tail is None:
            s = self.settings.solver
            settings = self.settings.replace(**{"horizon.knots": s.tail_knots, "solver.shift": "hold",
                                                "solver.max_iterations": s.tail_max_iterations})
            self._tail = HorizonSolver(DCCProblem(self.problem.robot, settings, self.problem.sym))
            _ = self._tail.ipopt
        return self._tail

    def shift(self, sol: Solution, knots: int, refs: References | None = None, run_control=None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, TailCost | None]:
        """(w, lam_x, lam_g) of a solution shifted forward by `knots`, and what its tail cost; the tail's
        solves obey the abort and the deadline of `run_control` (the cycle's HorizonSolver).

        The knots past the old horizon's end are new. Held (the last knot and control repeated),
        they break the dynamics, the momentum equality (46) and the DCC rows of those intervals: the
        force-rate rows alone are off by dt u_f. With ``solver.shift: feasible`` and the cycle's
        references `refs`, they are re-solved instead (:meth:`feasible_tail`), so that the warm start
        is feasible wherever the old last knot allows it. The multipliers are shifted and held
        either way (the tail's own ones gave Ipopt steps it could not compute, measured).
        """
        P = self.problem
        shifted = sol.plan.shifted(knots)
        Xs, Us = shifted.X, shifted.U
        tail = None
        if refs is not None and self.settings.solver.shift == "feasible" and 0 < knots < P.N:
            Xs[P.N - knots:], Us[P.N - knots:], tail = self.feasible_tail(sol, knots, refs, run_control)
        step = P.nx + P.nu
        lx = sol.lam_x
        lx_blocks = [lx[k * step:(k + 1) * step] for k in range(P.N)]
        lx_blocks = lx_blocks[knots:] + [lx_blocks[-1]] * knots
        lam_x = np.concatenate(lx_blocks + [lx[P.N * step:]])
        lam_x[:P.nx] = 0.0  # the new initial state's bound multipliers are recomputed
        lg = sol.lam_g.reshape(P.N, P.n_g_block)
        lam_g = np.concatenate([lg[knots:], np.repeat(lg[-1:], knots, axis=0)]).ravel()
        return P.pack(Xs, Us), lam_x, lam_g, tail

    def feasible_tail(self, sol: Solution, knots: int, refs: References, run_control=None
                      ) -> tuple[np.ndarray, np.ndarray, TailCost]:
        """States (knots+1, nx) and controls (knots, nu) after a plan's last knot, solved with the same
        constraints and costs, in pieces of ``solver.tail_knots`` intervals (one compiled problem for
        every shift), each from the last knot before it; a piece is held where its solve does worse.
        And what it cost (TailCost), which the cycle's report carries."""
        T = self.tail_solver()
        TP = T.problem
        if run_control is not None:
            T.abort, T.deadline = run_control.abort, run_control.deadline
        tail_refs = dataclasses.replace(refs, relaxation=1.0)
        X, U = [sol.X[-1]], []
        cost = TailCost()
        while len(U) < knots:
            Xg, Ug = np.repeat(X[-1][None, :], TP.N + 1, axis=0), np.repeat(sol.U[-1:], TP.N, axis=0)
            held = Solution.unsolved(TP.plan(Xg, Ug), np.tile(sol.lam_g[-self.problem.n_g_block:], TP.N),
                                     np.zeros(TP.n_w), "held", TP.violation(Xg, Ug, tail_refs))
            tail = T.solve(X[-1], tail_refs, guess=held, warm=True, budget=True)
            cost.time_s, cost.iterations = cost.time_s + tail.solve_time_s, cost.iterations + tail.iterations
            ok = bool(np.all(np.isfinite(tail.w)) and tail.constraint_violation < held.constraint_violation)
            best = tail if ok else held
            cost.held += not ok
            cost.violation = max(cost.violation, best.constraint_violation)
            X += list(best.X[1:])
            U += list(best.U)
        return np.array(X[:knots + 1]), np.array(U[:knots]), cost
