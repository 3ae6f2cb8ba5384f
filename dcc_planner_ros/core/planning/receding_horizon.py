"""The receding-horizon loop: one plan per cycle from the current state, towards a goal.

Used by ``dcc-planner walk`` (with a kinematic robot), and by the node and the replay tool through
planning_core. Each cycle: the references from the state and the goal (references), then the first
plan cold (cold_start) or the warm solve from the previous plan shifted by the knots advanced
(warm_start) with its retries, the mode search when the walk stalls (mode_search), and the plan
checked independently (plan_checks). The policies are apart; this loop only composes them.
"""

from __future__ import annotations

import time

import numpy as np

from ..problem.layout import References
from ..problem.ocp import DCCProblem
from ..problem.plan import Plan
from ..solvers.solution import STOPPED, Solution
from .cold_start import ColdStart
from .horizon_solve import HorizonSolver
from .mode_search import ModeSearch
from .plan_checks import PlanCheck, PlanChecker
from .plan_library import PlanLibrary
from .references import Goal, Pace, ReferencePolicy
from .warm_start import WarmStart


def _after(spent: Solution | None, sol: Solution) -> Solution:
    """`sol`, the attempt that followed `spent`, with what `spent` took added to its time and iterations."""
    if spent is not None:
        sol.solve_time_s += spent.solve_time_s
        sol.iterations += spent.iterations
    return sol


STANDING_FIRST_TOLERANCES = 2.0
"""Within this many ``walk.goal_tolerance`` of the goal, and ``walk.yaw_tolerance`` of its yaw, a failed
warm solve tries the standing guess's continuation before its retries from the shifted plan
(RecedingHorizonPlanner.warm_cycle): the walk ends standing there anyway."""


class RecedingHorizonPlanner:
    """Plans one horizon per cycle from the current state, towards a goal.

    Its parts, each a policy of its own module: ``solver`` (the horizon's solve, with ``warm_start``),
    ``reference_policy``, ``cold``, ``mode_search`` and ``checker``."""

    def __init__(self, problem: DCCProblem):
        self.problem = problem
        self.settings = problem.settings
        self.robot = problem.robot
        self.solver = HorizonSolver(problem)
        self.warm_start = WarmStart(problem)
        self.solver.warm_start = self.warm_start
        self.reference_policy = ReferencePolicy(problem)
        self.pace = Pace(self.settings)   # (58) over the walk (targets.pace_lead)
        self.checker = PlanChecker(problem)
        self.cold = ColdStart(self.solver, self.reference_policy, self.checker,
                              lift_off=lambda *args, **kwargs: self.mode_search.lift_off(*args, **kwargs))
        self.mode_search = ModeSearch(self.solver, self.checker, self.reference_policy, lambda: self.cold.library)
        self.previous: Solution | None = None
        self.knots_since = 0  # knots elapsed since the start of the last converged plan

    # ------------------------------------------------------------------ the policies' answers
    def references(self, chi: np.ndarray, goal: Goal, first: bool = False):
        """The cycle's references (ReferencePolicy.references)."""
        return self.reference_policy.references(chi, goal, first)

    def centroid(self, chi: np.ndarray) -> np.ndarray:
        """Mean of all contact points (x, y)."""
        return self.reference_policy.centroid(chi)

    def goal_errors(self, chi: np.ndarray, goal: Goal) -> tuple[float, float]:
        """(distance of the mean contact point to the goal, |feet yaw - goal yaw|)."""
        return self.reference_policy.goal_errors(chi, goal)

    def check(self, plan: Plan | Solution) -> PlanCheck:
        """The plan checks at and between knots (PlanChecker.check)."""
        return self.checker.check(plan)

    def passes(self, check: PlanCheck) -> bool:
        """Whether checks meet the ``walk.max_*`` thresholds (PlanChecker.passes)."""
        return self.checker.passes(check)

    def iterate_passes(self, plan: Plan) -> bool:
        """Whether an iterate's plan passes the walk's checks (solver.mode checked stops there)."""
        return self.checker.passes(self.checker.check(plan))

    @property
    def library(self) -> PlanLibrary | None:
        """The plan library of ``solver.plan_library`` for this problem (None without one)."""
        return self.cold.library

    # ------------------------------------------------------------------ what a cycle carries to the next
    def memory(self) -> dict:
        """What the next cycle starts from besides its state: the last converged plan, the knots
        since it, and the mode search's record of progress (``walk --save-cycles``)."""
        return {"previous": self.previous, "knots_since": self.knots_since,
                **{name: getattr(self.mode_search, name) for name in ModeSearch.MEMORY},
                **{f"pace_{name}": getattr(self.pace, name) for name in Pace.MEMORY}}

    def restore(self, memory: dict) -> None:
        """Start the next cycle from a memory() (``walk --resume``)."""
        unknown = set(memory) - {"previous", "knots_since", *ModeSearch.MEMORY, *(f"pace_{n}" for n in Pace.MEMORY)}
        if unknown:
            raise ValueError(f"a planner memory with unknown fields {sorted(unknown)}")
        self.previous = memory.get("previous", self.previous)
        self.knots_since = memory.get("knots_since", self.knots_since)
        for name in ModeSearch.MEMORY:
            if name in memory:
                setattr(self.mode_search, name, memory[name])
        for name in Pace.MEMORY:
            if f"pace_{name}" in memory:
                setattr(self.pace, name, memory[f"pace_{name}"])

    def reset(self) -> None:
        """Forget the warm start: the next plan is a cold start."""
        self.previous = None
        self.knots_since = 0
        self.mode_search.reset()
        self.pace.reset()

    # ------------------------------------------------------------------ one cycle
    def plan(self, chi: np.ndarray, goal: Goal, shift_knots: int | None = None) -> Solution:
        """One cycle's solve from the state `chi`, `shift_knots` after the previous cycle's.

        Warm-started from the last converged plan shifted by the knots elapsed since it was
        made. A failed warm solve is retried from the shifted plan without its multipliers,
        then (``solver.recovery``) by the cold start's continuation from it, and within
        ``targets.settle_distance`` of the goal from the standing guess (first of them within twice
        ``walk.goal_tolerance`` and ``walk.yaw_tolerance``); after those the
        plan is reported failed and the next cycle tries again from the last converged plan.
        """
        advance = self.settings.walk.advance_knots if shift_knots is None else shift_knots
        lead = self.pace.lead(self.reference_policy.com_distance(chi, goal),
                              0.0 if self.previous is None else advance * self.problem.dt)
        refs = self.reference_policy.references(chi, goal, first=self.previous is None, lead=lead)
        if self.previous is not None:
            # a plan used up (a cycle slower than the horizon, in real time) leaves the robot holding its
            # last knot: the solve warm-starts from that knot held rather than cold (600 iterations and
            # more, measured beside the mock robot in real time, where every cycle after a long one was cold)
            self.knots_since = min(self.knots_since + advance, self.problem.N)
        attempts = []
        if self.previous is None:
            sol = self.cold.from_library(chi, refs, attempts)
            if sol is None or (not sol.success and sol.status not in STOPPED):
                near = self.reference_policy.goal_errors(chi, goal)[0] < self.settings.targets.settle_distance
                sol = _after(sol, self.cold.cold_start(chi, refs, attempts, near))
        else:
            # the warm solve, its retries and the recovery share one budget of the planning thread's CPU
            # time, so that a cycle ends (with the previous plan or the standing reference if it failed)
            # within it, and the same on a loaded machine as on a quiet one
            self.solver.deadline = time.thread_time() + self.settings.solver.warm_max_cpu_time
            try:
                sol = self.warm_cycle(chi, refs, attempts, *self.reference_policy.goal_errors(chi, goal))
                if self.mode_search.stalled(chi, goal) and sol.success:
                    sol = self.mode_search.search(chi, refs, sol, attempts)
            finally:
                self.solver.deadline = None
        sol.report.references = refs
        sol.report.attempts = attempts
        if sol.success:
            self.previous = sol
            self.knots_since = 0
        return sol

    def warm_cycle(self, chi: np.ndarray, refs: References, attempts: list, distance: float = np.inf,
                   yaw_error: float = np.inf) -> Solution:
        """The warm-started solve from the previous plan shifted, and its retries (see plan); at
        `distance` from the goal within ``targets.settle_distance``, also the continuation from the
        standing guess: first within STANDING_FIRST_TOLERANCES of ``walk.goal_tolerance`` and of
        ``walk.yaw_tolerance`` (`yaw_error`), else last."""
        shift = self.knots_since
        mode = self.settings.solver.mode
        accept = self.iterate_passes if mode == "checked" else None
        sol = self.solver.solve(chi, refs, guess=self.previous, shift_knots=shift, budget=True,
                                 rti=mode == "rti", accept=accept)
        attempts.append(sol.status)
        w0 = sol.report.start      # the shifted plan (and feasible tail) the retries start from
        if not sol.success and sol.status not in STOPPED and mode == "rti":
            # the bounded cycle left it infeasible: Ipopt from the same shifted plan
            sol = _after(sol, self.solver.solve(chi, refs, guess=self.previous, shift_knots=shift, budget=True))
            attempts.append(sol.status)
        recovery = self.settings.solver.recovery == "cold-continuation"
        # settling at the goal, where a standing plan is one the robot can follow: measured on the
        # diagonal and turning walks with the set of options (docs/design.md, "Each foot's heading"),
        # a cycle 5-9 cm from the goal failed every attempt from the shifted plan, in restoration,
        # identically in each run of the walk, and the standing guess's continuation converged after
        # them; the turning walk's had no budget left for it. Tried first at 0.22 m, it kept a
        # standing plan where the retry from the shifted plan had kept a step
        standing = recovery and distance < self.settings.targets.settle_distance
        # a turn in place is at its goal's position all along: only near its yaw too (measured: with the
        # distance alone its walk ended with the right foot twice and a point sliding at 13.4 mm/s)
        first = standing and distance < STANDING_FIRST_TOLERANCES * self.settings.walk.goal_tolerance \
            and yaw_error < STANDING_FIRST_TOLERANCES * self.settings.walk.yaw_tolerance

        def from_standing(sol: Solution) -> Solution:
            sol = _after(sol, self.cold.continuation(chi, refs, self.cold.first_guess(chi, "standing"), warm=True,
                                                     budget=True))
            attempts.append(f"standing guess: {sol.status}")
            return sol

        if not sol.success and sol.status not in STOPPED and first:
            sol = from_standing(sol)
        if not sol.success and sol.status not in STOPPED:
            shifted = Solution.unsolved(self.problem.unpack(w0), np.zeros_like(self.previous.lam_g),
                                        np.zeros_like(self.previous.lam_x), "shifted")
            sol = _after(sol, self.solver.solve(chi, refs, guess=shifted, warm=False, budget=True))
            attempts.append(sol.status)
            if not sol.success and sol.status not in STOPPED and recovery:
                sol = _after(sol, self.cold.continuation(chi, refs, shifted, warm=False, budget=True))
                attempts.append(sol.status)
            if not sol.success and sol.status not in STOPPED and standing and not first:
                sol = from_standing(sol)
        return sol
