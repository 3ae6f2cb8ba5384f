"""What a solve returns: the plan, its multipliers, and a typed report of the solve."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..problem.plan import Plan

STOPPED = ("User_Requested_Stop", "Cycle_Budget_Exceeded")
"""Statuses after which a cycle tries no more: the node is stopping, or the cycle's budget is spent."""


@dataclass
class TailCost:
    """What the feasible tail of a warm start cost (planning.warm_start.WarmStart.feasible_tail)."""

    time_s: float = 0.0
    iterations: int = 0
    held: int = 0                    # the tail's pieces held, their solve worse than holding
    violation: float = 0.0           # the largest constraint violation of the tail's pieces


@dataclass
class ModeSearchRecord:
    """A cycle's mode search (planning.mode_search): each seed's cost against the cycle's plan's."""

    cost: float                      # the cycle's own plan's
    found_cost: dict                 # seed -> its plan's cost, None where it failed
    kept: str | None                 # the seed whose plan was kept, None if the cycle's plan was
    iterations: int
    time_s: float
    same_mode: bool = False          # a cheaper plan, passing the checks, not kept: no new contact mode

    def as_dict(self) -> dict:
        return {"cost": self.cost, "found_cost": dict(self.found_cost), "kept": self.kept,
                "iterations": self.iterations, "time_s": self.time_s, "same_mode": self.same_mode}


@dataclass
class SolveReport:
    """How a solve went, besides its status: where its time went, where it started, and what the
    planner's policies did around it."""

    function_time_s: float = float("nan")   # the compiled functions' share; the rest is Ipopt, mostly MUMPS
    inertia_corrections: int = 0     # iterations whose KKT matrix had the wrong inertia, factorised again
    start: np.ndarray | None = None  # where the solve started (the shifted plan, its feasible tail included)
    tail: TailCost | None = None     # the feasible tail of the warm start, when one was solved
    references: object = None        # the cycle's References (planning sets it)
    attempts: list = field(default_factory=list)       # each attempt's status, in order
    mode_search: ModeSearchRecord | None = None
    library_entry: str | None = None  # the shipped first plan it started from


@dataclass
class Solution:
    """A solved horizon: the plan, its multipliers, and the solver's word."""

    plan: Plan
    lam_g: np.ndarray
    lam_x: np.ndarray
    success: bool
    status: str
    iterations: int
    solve_time_s: float
    cost: float
    constraint_violation: float
    report: SolveReport = field(default_factory=SolveReport)

    @property
    def X(self) -> np.ndarray:
        """The plan's states (N+1, nx)."""
        return self.plan.X

    @property
    def U(self) -> np.ndarray:
        """The plan's controls (N, nu)."""
        return self.plan.U

    @property
    def w(self) -> np.ndarray:
        """The decision vector of the plan."""
        return self.plan.vector()

    @classmethod
    def unsolved(cls, plan: Plan, lam_g: np.ndarray, lam_x: np.ndarray, status: str,
                 constraint_violation: float = 0.0) -> "Solution":
        """A plan no solver returned (a guess, a shifted or held plan), as a solve's starting point."""
        return cls(plan=plan, lam_g=lam_g, lam_x=lam_x, success=False, status=status, iterations=0,
                   solve_time_s=0.0, cost=0.0, constraint_violation=constraint_violation)
