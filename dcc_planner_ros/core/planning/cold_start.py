"""The cold start: the first plan, with no previous plan to warm-start from.

From the nearest shipped first plan (plan_library) where one matches, else a continuation: the
problem solved with its complementarity relaxations scaled by each of
``solver.cold_start_relaxations`` in turn, from a guess that holds the state at every knot (with one
foot's forces moved to the other foot, or standing on both and then a step from the standing plan);
then longer continuations and the other foot, a ladder.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..problem.layout import References
from ..problem.ocp import DCCProblem
from ..solvers.solution import STOPPED, Solution
from .horizon_solve import HorizonSolver
from .plan_checks import PlanChecker
from .plan_library import PLANS_DIR, PlanLibrary
from .references import ReferencePolicy


class ColdStart:
    """The first plan of a walk, from the state alone (or a shipped plan)."""

    def __init__(self, solver: HorizonSolver, references: ReferencePolicy, checker: PlanChecker | None = None,
                 lift_off=None):
        self.solver = solver
        self.problem = solver.problem
        self.settings = solver.problem.settings
        self.references = references
        # the ladder's last rung (step_from_standing): the plan checks, and the mode search's lift-off
        # continuation (ModeSearch.lift_off); without them the rung is not tried
        self.checker, self.lift_off = checker, lift_off
        self._seed: ColdStart | None = None                # the cold start's seed variant (seed_plan)
        self._library: PlanLibrary | None = None           # the shipped first plans, loaded once

    def first_guess(self, chi0: np.ndarray, mode: str | None = None) -> Solution:
        """The cold start's guess: chi0 at every knot, one foot's forces moved to the other foot."""
        P, X = self.problem, self.problem.X
        g = chi0.copy()
        mode = self.settings.solver.first_guess if mode is None else mode
        if mode != "standing":
            f = X.get_np(g, "f").copy()
            unload = mode.split("-")[1]
            other = "right" if unload == "left" else "left"
            idx_off, idx_on = P.feet_index[unload], P.feet_index[other]
            total = f[:, idx_off].sum(axis=1)
            f[:, idx_on] += total[:, None] / len(idx_on)
            f[:, idx_off] = 0.0
            X.set_np(g, "f", f)
        Xg = np.repeat(g[None, :], P.N + 1, axis=0)
        Ug = np.zeros((P.N, P.nu))
        return Solution.unsolved(P.plan(Xg, Ug), np.zeros(P.N * P.n_g_block), np.zeros(P.n_w), "guess")

    def continuation(self, chi: np.ndarray, refs: References, guess: Solution, warm: bool,
                     budget: bool = False, relaxations: list | None = None, mu: float | None = None) -> Solution:
        """Solved with the relaxations scaled by each of ``solver.cold_start_relaxations`` in turn.

        With ``warm`` the first solve starts with the warm start's small pushes even without
        multipliers, and its barrier (`mu`, else ``solver.warm_start_mu``): from the unloaded-foot
        guess that keeps Ipopt near it, and the plan steps (with Ipopt's default barrier and pushes,
        measured, the first plan stood still).
        """
        spent_s, spent_it = 0.0, 0
        relaxations = self.settings.solver.cold_start_relaxations if relaxations is None else relaxations
        for factor in relaxations[:-1]:
            refs.relaxation = factor
            guess = self.solver.solve(chi, refs, guess=guess, warm=warm, budget=budget, mu=mu)
            warm = True
            spent_s += guess.solve_time_s
            spent_it += guess.iterations
        refs.relaxation = 1.0
        sol = self.solver.solve(chi, refs, guess=guess, warm=warm, mu=mu)
        sol.solve_time_s += spent_s
        sol.iterations += spent_it
        return sol

    def cold_start(self, chi: np.ndarray, refs: References, attempts: list, near: bool = False) -> Solution:
        """The first solve: the continuation from the first guess; if it fails, a longer continuation
        (x10 first), then the mirrored guess (the other foot unloaded), then the continuation of
        ``solver.cold_start_last_relaxations``. Measured: with some references (a desired CoM speed
        of 0.15 m/s) the configured continuation ended in restoration failure, identically every
        cycle; and the ladder is sensitive: a yaw target of 1.8e-21 rad instead of 0 turned its
        success (goal 1 m ahead) into a failure. For a variant other than
        ``solver.cold_start_normal`` the first try continues from that variant's cold plan. With
        ``solver.first_guess: standing`` the first try is :meth:`step_from_standing` (the standing
        guess's plan, then a step from it by the lift-off continuation where it takes none); with an
        unloaded-foot guess that is the last rung, when every other has failed. The continuations
        start at the barrier ``solver.cold_start_mu``."""
        mode = self.settings.solver.first_guess
        mirrored = {"unload-left": "unload-right", "unload-right": "unload-left"}.get(mode, mode)
        relax = self.settings.solver.cold_start_relaxations
        rung = self.lift_off is not None and self.checker is not None
        # the standing guess meets every row: with it, its plan and a step from it come first (measured,
        # iCub from standing 1 m away in 8 directions: docs/history.md, "The cold start from the
        # standing guess")
        first = "step" if mode == "standing" and rung else mode
        mu = self.settings.solver.cold_start_mu
        tries = [(first, None, mu), (mode, [10.0, *relax], mu)]
        tries += [(mirrored, None, mu)] if mirrored != mode else []      # the standing guess has no mirror
        tries += [(mode, self.settings.solver.cold_start_last_relaxations, mu)]
        if self.settings.solver.cold_start_normal != self.settings.contact.normal:
            tries.insert(0, ("seed", None, mu))
        if near:
            # a goal within the settle distance (a turn in place): nothing to step towards yet, so
            # first the standing guess, at the warm start's barrier (measured: from it the first plan of
            # a turn in place by 1.57 rad converged in 22 iterations, where the unloaded-foot guess
            # ended in restoration failure)
            tries.insert(0, ("standing", None, None))
        spent_s, spent_it = 0.0, 0
        sol = None
        for guess_mode, relaxations, barrier in tries:
            if guess_mode == "step":
                sol = self.step_from_standing(chi, refs, attempts)
                spent_s, spent_it = spent_s + sol.solve_time_s, spent_it + sol.iterations
                if sol.success or sol.status in STOPPED:
                    break
                continue
            if guess_mode == "seed":
                guess = self.seed_plan(chi, refs, attempts)
                spent_s, spent_it = spent_s + guess.solve_time_s, spent_it + guess.iterations
                if guess.status in STOPPED:   # stopped (node shutdown, or the budget spent): no more tries
                    sol = guess
                    break
                if not guess.success:
                    continue
            else:
                guess = self.first_guess(chi, guess_mode)
            sol = self.continuation(chi, refs, guess, warm=True, relaxations=relaxations, mu=barrier)
            attempts.append(sol.status)
            spent_s, spent_it = spent_s + sol.solve_time_s, spent_it + sol.iterations
            if sol.success or sol.status in STOPPED:
                break
        if not sol.success and sol.status not in STOPPED and rung and mode != "standing":
            sol = self.step_from_standing(chi, refs, attempts)
            spent_s, spent_it = spent_s + sol.solve_time_s, spent_it + sol.iterations
        sol.solve_time_s, sol.iterations = spent_s, spent_it
        return sol

    def step_from_standing(self, chi: np.ndarray, refs: References, attempts: list) -> Solution:
        """The cold start's last rung: the plan from the standing guess, which meets every row (the
        forces balance the weight, the momentum is constant), then the lift-off continuation of each
        foot from the horizon's middle knot, the foot less loaded at the horizon's end first; the
        first stepping plan that converges and passes the plan checks is kept, else the standing plan
        if it converged.

        Measured from standing towards 0.5 m ahead (iCub, no shipped plan): every rung before this
        one ends in restoration failure within 13 iterations, the unloaded-foot guess violating the
        dynamics by 1.9 (its forces' torque changes the momentum); the standing guess's plan converges
        in 72 iterations (8 s) and stands, and the left foot's lift-off from knot 10 steps, 379
        iterations (21 s), cheaper than standing (2119.9 against 2130.0) and passing the checks."""
        standing = self.continuation(chi, refs, self.first_guess(chi, "standing"), warm=True,
                                     mu=self.settings.solver.cold_start_mu)
        attempts.append(f"standing guess: {standing.status}")
        spent_s, spent_it = standing.solve_time_s, standing.iterations
        best = standing
        steps = standing.success and self.checker.lifted_feet(standing)
        if steps and self.checker.passes(self.checker.check(standing)):
            attempts.append("standing guess: steps")
        elif standing.status not in STOPPED:
            F = standing.plan.state("f")[-1, 2, :]
            feet = sorted(self.problem.feet_index, key=lambda foot: F[self.problem.feet_index[foot]].sum())
            for foot in feet:
                tried, seed, s, it = self.lift_off(chi, refs, standing, budget=False, foot=foot,
                                                   first=self.problem.N // 2)
                spent_s, spent_it = spent_s + s, spent_it + it
                attempts.append(f"{seed}: {tried.status}")
                if tried.status in STOPPED:
                    best = tried
                    break
                # a continuation that leaves the foot down is no step (measured: towards 1 m back, the
                # left foot's lift-off converged and passed the checks with both feet down)
                lifted = tried.success and foot in self.checker.lifted_feet(tried)
                if lifted and self.checker.passes(self.checker.check(tried)):
                    best = tried
                    break
        best.solve_time_s, best.iterations = spent_s, spent_it
        return best

    def seed_plan(self, chi: np.ndarray, refs: References, attempts: list) -> Solution:
        """The cold plan of the ``solver.cold_start_normal`` variant (DCC by default), from which the
        configured variant's cold start continues (its multipliers too, as measured): a DCC plan keeps
        h n^T f near zero and steps, where the classical and hyperbolic variants' own cold plans stood
        (an interior point keeps a complementarity product's mode; DCC bounds its rate). The seed's
        problem is built at the first cold start (compiled once, cached on disk)."""
        if self._seed is None:
            kind = self.settings.solver.cold_start_normal
            settings = self.settings.replace(**{"contact.normal": kind})
            seed = DCCProblem(self.problem.robot, settings, self.problem.sym)
            self._seed = ColdStart(HorizonSolver(seed), ReferencePolicy(seed))
        self._seed.solver.abort = self.solver.abort
        seed_attempts = []
        # the seed variant's shipped first plan where one matches (DCC's are shipped), else its cold start
        sol = self._seed.from_library(chi, refs, seed_attempts)
        if sol is None or not sol.success:
            sol = self._seed.cold_start(chi, refs, seed_attempts)
        attempts += [f"{self._seed.settings.contact.normal}: {a}" for a in seed_attempts]
        refs.relaxation = 1.0
        # each row's multiplier is the seed's row of the same term (rows.py): the variants' normal rows
        # share the name; a term the seed lacks starts at zero, one it has alone (DCC's invariant rows)
        # is dropped
        own, seed = self.problem.rows, self._seed.problem.rows
        blocks = sol.lam_g.reshape(self.problem.N, seed.size)
        lam_g = np.zeros((self.problem.N, own.size))
        for name in own.names():
            if name in seed.terms and len(seed.of(name)) == len(own.of(name)):
                lam_g[:, own.of(name)] = blocks[:, seed.of(name)]
        return dataclasses.replace(sol, lam_g=lam_g.ravel())

    @property
    def library(self) -> PlanLibrary | None:
        """The plan library of ``solver.plan_library`` for this problem (None without one)."""
        folder = self.settings.solver.plan_library
        if not folder:
            return None
        if self._library is None:
            self._library = PlanLibrary(self.problem, PLANS_DIR if folder == "shipped" else folder)
        return self._library

    def from_library(self, chi: np.ndarray, refs: References, attempts: list) -> Solution | None:
        """The first solve warm-started from the nearest shipped plan (plan_library), or None without one."""
        library = self.library
        found = library.match(chi, refs, self.references.centroid(chi)) if library is not None else None
        if found is None:
            return None
        entry, guess = found
        sol = self.solver.solve(chi, refs, guess=guess, budget=True)
        attempts.append(f"library {entry.name}: {sol.status}")
        sol.report.library_entry = entry.name
        return sol
