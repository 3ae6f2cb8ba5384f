"""One solve of the horizon from a state: the solver's arguments, then the solver.

The arguments are the problem's bounds with the initial state fixed (76), the knot inequalities
widened where an estimate violates them (planner_state.knot_bounds_at), a foot's forces bounded to
zero for a continuation (the mode search's lift-off), the references, and the start: a guess, the
previous plan shifted (warm_start.WarmStart), or the state held at every knot.
"""

from __future__ import annotations

import numpy as np

from ..problem.layout import References
from ..problem.ocp import DCCProblem
from ..solvers.ipopt import IpoptSolver
from ..solvers.solution import Solution, TailCost
from .planner_state import knot_bounds_at


class HorizonSolver:
    """Solves the problem's horizon with Ipopt (solvers.ipopt) from a state and references.

    `warm_start` (a warm_start.WarmStart) shifts a previous plan for a warm solve; without one a solve
    starts from its guess as given. The Ipopt solver (and the compiled NLP it loads) is built at the
    first solve, or when ``ipopt`` is first asked for."""

    def __init__(self, problem: DCCProblem, ipopt: IpoptSolver | None = None, warm_start=None):
        self.problem = problem
        self._ipopt = ipopt
        self.warm_start = warm_start

    @property
    def ipopt(self) -> IpoptSolver:
        """The problem's Ipopt solver, built once."""
        if self._ipopt is None:
            self._ipopt = IpoptSolver(self.problem)
        return self._ipopt

    @property
    def abort(self):
        """A threading.Event: set, it stops the solve in progress (node shutdown)."""
        return self.ipopt.abort

    @abort.setter
    def abort(self, event) -> None:
        self.ipopt.abort = event

    @property
    def deadline(self) -> float | None:
        """The time.thread_time() after which a solve stops (a warm cycle's CPU budget), or None."""
        return self.ipopt.deadline

    @deadline.setter
    def deadline(self, t: float | None) -> None:
        self.ipopt.deadline = t

    def arguments(self, chi0: np.ndarray, refs: References, guess: Solution | None = None,
                  shift_knots: int = 0, unloaded: dict[str, int] | None = None) -> tuple[dict, TailCost | None]:
        """The solver's arguments and what the warm start's feasible tail cost (None without one):
        bounds with the initial state chi0 fixed (76), references, and the start: `guess` shifted by
        `shift_knots` with its multipliers, or chi0 at every knot. `unloaded` maps a foot to a knot
        from which its points' normal forces are bounded to zero (a continuation's step,
        mode_search.ModeSearch.lift_off; with (48)-(49) every force of the foot is then zero)."""
        P = self.problem
        lbx, ubx = P.bounds(chi0)
        lbg, ubg = knot_bounds_at(P, chi0, refs)
        for foot, first in (unloaded or {}).items():
            ub = np.full(P.nx, np.inf)
            f_ub = np.full((3, P.nc), np.inf)
            f_ub[2, P.feet_index[foot]] = 0.0
            P.X.set_np(ub, "f", f_ub)
            step = P.nx + P.nu
            for k in range(max(first, 1), P.N + 1):
                ubx[k * step:k * step + P.nx] = np.minimum(ubx[k * step:k * step + P.nx], ub)
        args = {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg, "p": refs.vector()}
        tail = None
        if guess is not None:
            if shift_knots:
                if self.warm_start is None:
                    raise ValueError("a shifted start needs the solver's warm start")
                w0, lam_x, lam_g, tail = self.warm_start.shift(guess, shift_knots, refs, run_control=self)
            else:
                w0, lam_x, lam_g = guess.w, guess.lam_x, guess.lam_g
            w0 = w0.copy()
            w0[:P.nx] = chi0
            args.update(x0=w0, lam_x0=lam_x, lam_g0=lam_g)
        else:
            X0 = np.repeat(chi0[None, :], P.N + 1, axis=0)
            U0 = np.zeros((P.N, P.nu))
            args["x0"] = P.pack(X0, U0)
        return args, tail

    def solve(self, chi0: np.ndarray, refs: References, guess: Solution | None = None,
              shift_knots: int = 0, warm: bool = True, budget: bool = False, rti: bool = False,
              unloaded: dict[str, int] | None = None, accept=None, mu: float | None = None) -> Solution:
        """Solve from initial state chi0, from `guess` shifted by `shift_knots`.

        With `accept` (a function of an iterate's Plan), Ipopt stops at the first feasible iterate
        it passes (IpoptSolver.run). With ``warm`` (and ``solver.warm_start``) Ipopt starts from the
        guess's multipliers too, with small pushes and barrier; without, it starts from the guess's
        primal only, as cold. Warm solves, and cold ones with ``budget``, stop at
        ``solver.warm_max_cpu_time``; `rti` is the bounded cycle (``solver.mode: rti``), from a guess;
        `mu` the warm solve's first barrier instead of ``solver.warm_start_mu``.
        """
        args, tail = self.arguments(chi0, refs, guess, shift_knots, unloaded)
        sol = self.ipopt.run(args, warm=warm and guess is not None, budget=budget,
                             rti=rti and guess is not None, accept=accept, mu=mu)
        if tail is not None:          # the feasible tail's solve is part of the cycle's time
            sol.solve_time_s += tail.time_s
            sol.report.tail = tail
        return sol
