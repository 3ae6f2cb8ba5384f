"""``dcc-planner plans``: the shipped first plans (plan_library) solved by the cold start, one per direction.

With ``--from FOLDER`` each entry is solved instead from the same direction's entry in FOLDER (its
primal, and its multipliers where the constraints have the same size): after a change of the NLP
the old plans are a better start than the cold start's guesses, which do not converge for every
direction within the solver's limits.

Each entry is the cold start from the robot standing at the origin towards a goal
``plan_library.GOAL_DISTANCES`` away in its direction (the next distance if one fails), kept only if Ipopt converged and the plan
passes the walk's checks at every knot (complementarity, CoM from the joints, friction).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..core.planning.mirror import Mirror
from ..core.problem.ocp import DCCProblem
from ..core.solvers.solution import Solution
from ..core.planning.plan_library import (DIRECTIONS, GOAL_DISTANCES, PLANS_DIR, Entry, mirrored_direction,
                                 problem_fingerprint)
from ..core.planning.planner_state import standing_state
from ..core.planning.receding_horizon import RecedingHorizonPlanner
from ..core.planning.references import Goal
from ..core.model.robot_model import RobotModel
from ..core.settings import Settings, WalkSettings

# what a shipped plan must meet at every knot besides the walk's CoM check (walk.max_com_error)
MAX_COMPLEMENTARITY_RESIDUAL = 1e-3
LIFT_OFF_EVERY = 2     # the lift-off continuations' first knots: every second one [knots]


def build_plan_library(settings: Settings, names: list[str] | None = None, folder: Path = PLANS_DIR,
                       progress=print, guesses: Path | None = None, mirror: bool = False,
                       lift_off_grounded: bool = False, guess_direction: str | None = None,
                       distances: list[float] | None = None) -> list[dict]:
    """Solve and write one entry per direction name (default: all of plan_library.DIRECTIONS) to
    ``folder/<robot>-<direction>.npz``, each by the cold start or from the same direction's entry in
    `guesses`; with `mirror`, a direction that has a mirror image (right for left) from that image's
    entry reflected (core.mirror), in `guesses` or else in `folder`; with `lift_off_grounded`, a plan
    that takes no step has each foot's lift-off continuation tried (_lifted_off); with
    `guess_direction`, every direction from that direction's entry in `guesses` (a plan of the same
    problem is a feasible start whatever its goal: TALOS's `ahead` plan at 0.14 s knots, measured,
    came from its `left` one and not from its own at 0.1 s); returns one record per direction. With
    `distances`, every one of them is solved and recorded (a record per direction and distance: the
    cold start's table), the entry kept from the first that passes; else the first of GOAL_DISTANCES
    that passes is kept and recorded, after the lift-off continuations (_lifted_off), which the
    table's cold starts do without."""
    settings = settings.replace(**{"solver.plan_library": ""})     # each one a cold start
    problem = DCCProblem(RobotModel(settings.robot), settings)
    fingerprint = problem_fingerprint(problem)
    folder.mkdir(parents=True, exist_ok=True)
    chi = standing_state(problem)
    planner = RecedingHorizonPlanner(problem)
    _ = planner.solver.ipopt          # compiled (or loaded) before the first solve is timed
    records = []
    for name in names or list(DIRECTIONS):
        angle = DIRECTIONS[name]
        t0 = time.perf_counter()
        kept = None
        for distance in distances or GOAL_DISTANCES:
            if distances:
                t0 = time.perf_counter()
            planner.reset()              # each one a first plan
            c = planner.centroid(chi)
            # the goal as a user gives it, from the origin, with exact zeros: the cold start is sensitive
            # to its references (cold_start.ColdStart.cold_start), and a plan solved towards (1, 1e-17)
            # differs from the one towards (1, 0)
            x, y = (round(distance * f(angle), 12) + 0.0 for f in (math.cos, math.sin))
            if mirror and mirrored_direction(name) != name:
                sol = _from_entry(planner, chi, Goal(x, y, 0.0),
                                  (guesses or folder) / f"{settings.robot.name}-{mirrored_direction(name)}.npz", mirror=True)
            elif guesses is not None:
                sol = _from_entry(planner, chi, Goal(x, y, 0.0),
                                  guesses / f"{settings.robot.name}-{guess_direction or name}.npz")
            else:
                sol = planner.plan(chi, Goal(x, y, 0.0))
            check = planner.check(sol) if sol.success else None
            ok = _passes(check, settings.walk)
            if ok and kept is None and not distances:
                sol, check = _lifted_off(planner, chi, sol, check, progress, f"{settings.robot.name} {name}",
                                         grounded=lift_off_grounded)
            record = {"direction": name, "goal_distance_m": distance, "success": sol.success, "status": sol.status,
                      "iterations": sol.iterations, "solve_time_s": round(time.perf_counter() - t0, 2), "kept": ok,
                      "lifted": planner.checker.lifted_feet(sol) if sol.success else [],
                      "attempts": list(sol.report.attempts), "fingerprint": fingerprint}
            progress(f"plans: {settings.robot.name} {name} ({distance} m): {sol.status}, {sol.iterations} iterations, "
                     f"{record['solve_time_s']} s, " + (f"lifts {', '.join(record['lifted'])}" if record["lifted"]
                                          else "stands") + ("" if ok else " -- not kept" +
                                                      (f" (checks {check})" if check is not None else "")))
            if ok and kept is None:
                kept = (sol, c, record)
            if distances:
                records.append(record)
            elif ok:
                break
        if not distances:
            records.append(record)
        path = folder / f"{settings.robot.name}-{name}.npz"
        if kept is not None:
            sol, c, record = kept
            Entry(name=name, fingerprint=fingerprint, chi=chi, references=sol.report.references.vector(),
                  centroid=c, w=sol.w, lam_g=sol.lam_g, lam_x=sol.lam_x, iterations=sol.iterations,
                  solve_time_s=sol.solve_time_s).save(path)
            record["path"] = str(path)
        elif path.exists():
            path.unlink()           # a stale entry of this direction is not kept
    return records


def _lifted_off(planner: RecedingHorizonPlanner, chi, sol: Solution, check, progress, label: str,
                grounded: bool = False):
    """A plan that unloads a foot and keeps it on the ground (ModeSearch.lift_off_foot;
    TALOS's `ahead` plan): its lift-off continuation from every LIFT_OFF_EVERY-th knot, the cheapest
    plan that passes the checks and lifts that foot kept if it costs less than the plan; returns
    (plan, its check). Which knot the continuation starts from changes the plan found (TALOS's
    `ahead` plan, measured: from knot 10 a step at 9020.8 against 11999.4, from knot 14 a plan at
    11449.1), so the build, which has the time, tries them all; the mode search tries the plan's
    own knot. With `grounded`,
    a plan that takes no step has the continuation of each of its feet, whatever their loads
    (TALOS's `left` plan keeps a fifth of its weight or more on each foot; docs/design.md, "TALOS to
    the side")."""
    search = planner.mode_search
    unloaded = search.lift_off_foot(sol)
    feet = [unloaded[0]] if unloaded is not None else []
    if grounded:
        on_ground = [foot for _, foot, _ in sorted(search.grounded_feet(sol))]
        if len(on_ground) == len(planner.problem.feet_index):
            feet = on_ground
    if not feet:
        return sol, check
    refs = sol.report.references
    best, best_check = sol, check
    for foot in feet:
        for first in range(LIFT_OFF_EVERY, planner.problem.N - LIFT_OFF_EVERY + 1, LIFT_OFF_EVERY):
            tried, seed, _, _ = search.lift_off(chi, refs, sol, budget=False, first=first, foot=foot)
            tried_check = planner.check(tried) if tried.success else None
            # a continuation that leaves the foot down is no lift-off: measured with --lift-off-grounded,
            # TALOS's `left` plan at 0.14 s knots, the right foot from knot 18, unloaded at the last knot
            # and never up, 11907.6 against the left foot's step from knot 6, 11992.6
            lifted = tried.success and foot not in [f for _, f, _ in search.grounded_feet(tried)]
            cost = f"{tried.cost:.1f}" if tried.success else tried.status
            progress(f"plans: {label}: {seed}: {cost} against {sol.cost:.1f}" + ("" if lifted or not tried.success
                                                                                 else ", the foot never lifted"))
            if lifted and _passes(tried_check, planner.settings.walk) and tried.cost < best.cost:
                best, best_check = tried, tried_check
    best.report.references = refs
    return best, best_check


def _passes(check, walk: WalkSettings) -> bool:
    """Whether a plan's checks (None: it did not converge) meet a shipped plan's bounds: the walk's CoM
    check, and tighter complementarity and friction ones."""
    return check is not None and check.max_complementarity_residual <= MAX_COMPLEMENTARITY_RESIDUAL \
        and check.max_com_consistency_error <= walk.max_com_error and check.max_friction_violation <= 1e-6


def _from_entry(planner: RecedingHorizonPlanner, chi, goal: Goal, path: Path, mirror: bool = False) -> Solution:
    """The first plan towards `goal` solved from the entry at `path` (any problem's with the same
    variables), or with `mirror` from its mirror image (core.mirror; its multipliers dropped, they are
    not reflected), without the cycle's CPU budget."""
    P = planner.problem
    refs = planner.references(chi, goal, first=True)
    entry = Entry.load(path) if path.exists() else None
    if entry is None or entry.w.shape != (P.n_w,):
        sol = Solution.unsolved(P.unpack(np.zeros(P.n_w)), None, None, f"no entry {path.name} with these variables")
    else:
        w = Mirror(P).plan(entry.w) if mirror else entry.w
        lam_g = entry.lam_g if entry.lam_g.shape == P.lbg.shape and not mirror else np.zeros(P.lbg.shape)
        lam_x = np.zeros(P.n_w) if mirror else entry.lam_x
        guess = Solution.unsolved(P.unpack(w), lam_g, lam_x, f"{'mirrored ' if mirror else ''}entry {path.name}")
        sol = planner.solver.solve(chi, refs, guess=guess, warm=not mirror)
    sol.report.references = refs
    return sol
