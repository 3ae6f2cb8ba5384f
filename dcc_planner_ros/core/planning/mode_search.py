"""The mode search: ways out of a contact mode's local minimum when the walk stalls.

A contact mode is a local minimum of the NLP where the foot that would step is down. When the walk
has not come nearer its goal for ``mode_search.stall_cycles`` cycles (``stepping_stall_cycles`` once
it has stepped), the cycle is solved again from a seed (a lift-off continuation, a shipped plan, its
mirror image, a sliding-gate continuation), and the seed's plan is kept if it converged, passes the
plan checks, costs less and changes the contact mode. Where the foot goes and when it lands stay
the solver's.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model.contact_state import lift_off_knots
from ..model.robot_model import STANDARD_GRAVITY
from ..problem.layout import References
from ..solvers.solution import STOPPED, ModeSearchRecord, Solution
from .goal_monitor import within_tolerance
from .horizon_solve import HorizonSolver
from .plan_checks import PlanChecker
from .references import Goal, ReferencePolicy


def mode_search_text(search: dict) -> str:
    """One line of a cycle's mode search (a solve report's mode_search, ModeSearch.kept, as a dict):
    each seed's cost against the cycle's plan's, and which plan was kept."""
    found = ", ".join(f"{seed} {'failed' if c is None else f'{c:.1f}'}" for seed, c in search["found_cost"].items())
    return f"mode search: {found} against {search['cost']:.1f}, " + \
        (f"kept the plan from the {search['kept']}" if search["kept"] else
         "not kept" + (" (the same contact mode)" if search.get("same_mode") else ""))


LIFT_OFF_SHARE = 0.1
"""A foot a plan unloads to less than this share of the weight m|g| while keeping it on the ground is
a lift-off the plan began and did not make (ModeSearch.lift_off): twice the loaded
threshold (contact_state.LOAD_FRACTION), since DCC's invariant band lets a foot 0.1-0.2 mm up carry
about that (TALOS's first plan: 33-48 N of 886 N)."""


class ModeSearch:
    """Counts the cycles without progress and searches from the seeds; `library` returns the plan
    library (or None)."""

    MEMORY = ("best", "stalled_cycles", "searches", "lift_off_tried", "stepped", "airborne")
    """What a cycle carries to the next (the walk's record of progress)."""

    def __init__(self, solver: HorizonSolver, checker: PlanChecker, references: ReferencePolicy, library):
        self.solver = solver
        self.problem = solver.problem
        self.settings = solver.problem.settings
        self.checker = checker
        self.references = references
        self.library = library
        self.reset()

    def reset(self) -> None:
        """Forget the progress: no best errors yet, no stall, no search."""
        self.best: np.ndarray | None = None                # the least errors to the goal so far (stalled)
        self.stalled_cycles = 0                            # cycles since either last fell by the progress
        #                                                    (negative: a kept plan's cycles to its lift-off)
        self.searches = 0                                  # mode searches since the last progress
        self.lift_off_tried = False                        # the lift-off continuation since then
        self.stepped = False                               # a foot seen off the ground at a cycle's start
        self.round_done = False                            # the last search was its round's last seed
        self.airborne = 0                                  # cycles in a row with a foot in the air

    def stall_length(self) -> int:
        """The cycles without progress that make a stall: ``mode_search.stall_cycles`` before the walk's
        first step, ``stepping_stall_cycles`` once a foot has been off the ground. Measured: a stall of 3
        from standing searched before the first step of the straight walk in MuJoCo, kept a plan
        that needed none, and the robot fell (docs/history.md, "A stall of 3 cycles")."""
        ms = self.settings.mode_search
        return ms.stepping_stall_cycles if self.stepped else ms.stall_cycles

    def stalled(self, chi: np.ndarray, goal: Goal) -> bool:
        """Whether the walk has not come nearer its goal for stall_length() cycles with both feet on the
        ground (or one held up longer than a stall), the goal not reached; each call is one cycle. Nearer: the feet's centroid or the CoM
        closer by ``mode_search.progress``, or the feet's heading by ``progress_yaw``, than they have
        been. After a search the count starts again."""
        ms = self.settings.mode_search
        swinging = bool(lift_off_knots(self.problem.points(chi)[2][None, :], self.problem.feet_index))
        self.stepped = self.stepped or swinging
        self.airborne = self.airborne + 1 if swinging else 0
        d, yaw = self.references.goal_errors(chi, goal)
        # the feet's centroid moves only when a foot steps, so the CoM counts too: a walk between two
        # steps is not stalled (the base's heading does not: a standing iCub's pelvis twists 0.3 rad
        # in 6 s, measured)
        d_com = self.references.com_distance(chi, goal)
        errors = np.array([d, d_com, yaw])
        thresholds = np.array([ms.progress, ms.progress, ms.progress_yaw])
        if self.best is None or np.any(errors < self.best - thresholds):
            self.best = errors if self.best is None else np.minimum(errors, self.best)
            self.stalled_cycles, self.searches, self.lift_off_tried = 0, 0, False
        elif not swinging or self.airborne > ms.stall_cycles:
            # a foot in the air is a step under way, not a stall (measured: with the count running, the
            # walk to the left searched four times while its kept step swung, none of them kept); a
            # foot held up longer than a stall, hovering, is one (a swing takes 0.6-1 s)
            self.stalled_cycles += 1
        return (ms.enabled and self.problem.foot_twist and not within_tolerance(self.settings.walk, d, yaw)
                and self.stalled_cycles >= self.stall_length())

    def search(self, chi: np.ndarray, refs: References, sol: Solution, attempts: list) -> Solution:
        """The stalled cycle solved again from a seed, one a search. A stall's first search is the
        lift-off continuation (lift_off) if the cycle's plan unloads a foot it keeps on the ground,
        or with ``mode_search.late_lift_off`` that of the foot less loaded at the horizon's end
        (late_lift_off_foot);
        then, in turn: with ``mode_search.library_seed`` first the shipped plan of the goal's direction moved under the
        robot (plan_library.nearest_direction), then its mirror image, the same step with the other
        foot first (plan_library.lateral_image); then from its own plan through the sliding-gate
        continuation of the less loaded foot, then of the other (sliding_gate).

        A shipped plan is a converged step of the same problem from standing, whose contact modes
        change along the horizon: the CoM goes over one foot, the other unloads, lifts and lands.
        Measured: from the stance where the walk to the left stood (the CoM between feet 0.13 m
        apart), the solve from the `left` plan lifted the left foot, 163.0 against the warm plan's
        188.7; from where it stood on feet 0.27 m apart, 5 cm from its goal, the solve from the
        `right` plan stepped the trailing right foot in (docs/design.md, "The mode search from a
        shipped plan", "The last step"). The solver still puts the foot where the costs want it.

        A contact mode is a local minimum of the NLP where the foot that would step is down: on the
        ground the planar DCC's gate has no derivative towards lifting while the foot does not move,
        and a loaded foot none towards unloading (docs/design.md, "Walking to the side"). With the
        seeded foot's gate relaxed (refs.slide, complementarity.foot_planar_dcc) it may slide the
        more, the less it carries, so the costs that would move it reach its load; the continuation
        lowers that load scale step by step (``mode_search.slide_loads``), and the configured problem
        then solved from the plan must lift the foot to move it. Which foot steps, where and when it
        lands are the solver's. The cheapest plan found is kept if it converged, passes the plan
        checks and costs less than the cycle's own plan; else the cycle's plan is."""
        self.stalled_cycles = 0
        self.round_done = False
        ms = self.settings.mode_search
        if not self.lift_off_tried:     # a stall's first search: the lift-off, if the plan has one
            self.lift_off_tried = True
            found = self.lift_off(chi, refs, sol, budget=True)
            late = self.late_lift_off_foot(sol) if found is None else None
            if late is not None:
                found = self.lift_off(chi, refs, sol, budget=True, foot=late[0], first=late[1])
            if found is not None:
                tried, seed, spent_s, spent_it = found
                return self.kept(sol, tried, seed, spent_s, spent_it, attempts)
        library = self.library() if ms.library_seed else None
        library = library if library is not None and library.entries else None
        seeds = (["library", "library image"] if library is not None else []) + ["less loaded", "more loaded"]
        seed = seeds[self.searches % len(seeds)]
        self.searches += 1
        self.round_done = self.searches % len(seeds) == 0
        found = None
        if seed.startswith("library"):
            found = library.nearest_direction(refs, self.references.centroid(chi))
            if seed == "library image":
                found = library.lateral_image(found[0], self.references.centroid(chi))
            seed = "more loaded" if found is None else f"library {found[0].name}"   # no image: not symmetric
        if found is not None:
            tried = self.solver.solve(chi, refs, guess=found[1], budget=True)
            spent_s, spent_it = tried.solve_time_s, tried.iterations
        else:
            tried, seed, spent_s, spent_it = self.sliding_gate(chi, refs, sol, seed == "less loaded")
        return self.kept(sol, tried, seed, spent_s, spent_it, attempts)

    def new_mode(self, sol: Solution, tried: Solution) -> bool:
        """Whether a seed's plan changes the cycle's contact mode: it lifts a foot at an earlier knot
        than the cycle's plan does, or one that plan keeps down (PlanChecker.lift_off_knots).

        Measured on the walk to the left's stall (docs/design.md, "The mode search"): of its ten
        searches, five kept a plan under 1 % cheaper (211.0 against 211.5) that took no step, each
        resetting the stall, until the tenth's stepped (160.9)."""
        before, after = self.checker.lift_off_knots(sol), self.checker.lift_off_knots(tried)
        return any(k < before.get(foot, np.inf) for foot, k in after.items())

    def kept(self, sol: Solution, tried: Solution, seed: str, spent_s: float, spent_it: int,
             attempts: list) -> Solution:
        """The cheaper of the cycle's plan and a seed's, the seed's only if it converged, passes the
        plan checks and, with ``mode_search.new_mode``, changes the contact mode (new_mode); the
        cycle's time and iterations are both solves'. A search that keeps no plan has the next seed
        tried after ``mode_search.retry_cycles`` cycles without progress (after a whole stall once each
        seed has been tried), a kept one after a stall (stall_length) counted from the kept plan's
        lift-off."""
        ms = self.settings.mode_search
        attempts.append(f"mode search, {seed}: {tried.status}")
        keep = tried.success and tried.cost < sol.cost and self.checker.passes(self.checker.check(tried))
        same_mode = keep and ms.new_mode and not self.new_mode(sol, tried)
        keep = keep and not same_mode
        if not keep:
            # the next seed soon, until each has been tried once in this stall; then a whole stall
            # (measured: 0.4 m from the goal of the long turning walk, no seed kept in two rounds,
            # each cycle a search of 10-57 s)
            self.stalled_cycles = 0 if self.round_done else max(self.stall_length() - ms.retry_cycles, 0)
        else:
            # a kept plan has the cycles until its own lift-off before the stall counts again (measured:
            # the walk to the left's kept step was searched again 3 cycles later, both feet still down
            # as its plan shifted its weight, and the search found the same mode)
            lift = min(self.checker.lift_off_knots(tried).values(), default=0)
            self.stalled_cycles = -(lift // self.settings.walk.advance_knots)
        best = tried if keep else sol
        best.solve_time_s = sol.solve_time_s + spent_s      # the cycle's time: all of it
        best.iterations = sol.iterations + spent_it
        best.report.mode_search = ModeSearchRecord(
            cost=sol.cost, found_cost={seed: tried.cost if tried.success else None}, kept=seed if keep else None,
            iterations=spent_it, time_s=spent_s, same_mode=same_mode)
        return best

    def lift_off_foot(self, sol: Solution) -> tuple[str, int] | None:
        """The foot a plan unloads but never lifts, and the knot where its load first falls under
        LIFT_OFF_SHARE of m|g|, or None: of the feet that never leave the ground in the plan (a point
        of them on the ground at every knot), the one whose least load is under that share, the
        less loaded if both are."""
        candidates = self.grounded_feet(sol, LIFT_OFF_SHARE)
        return min(candidates)[1:] if candidates else None

    def late_lift_off_foot(self, sol: Solution) -> tuple[str, int] | None:
        """With ``mode_search.late_lift_off`` (L knots), for a plan that keeps both feet on the ground and
        unloads neither under LIFT_OFF_SHARE: the foot less loaded at the horizon's last knot, and the
        knot N - L; else None.

        Measured on the straight walk's stall (the set of options in docs/design.md, "The trailing
        foot's last step"): feet 0.35 m apart, the trailing foot's load falling from 160 to 65 N
        along the horizon and never lifted, cost 411.8. Its lift-off from knot 14, 16 or 18 of 20
        stepped it in, 302.7, 250.7 and 302.3, passing the checks; from knot 10 it cost more (591.8)
        and from 6 and 12 the bounded solve failed. A step put late in the horizon has the weight
        shift before it, and the next cycles move it earlier as the horizon recedes. Where the foot
        lands, and whether it lifts there at all, is the free solve's (lift_off)."""
        late = self.settings.mode_search.late_lift_off
        feet = self.grounded_feet(sol)
        if not late or len(feet) < len(self.problem.feet_index) or self.lift_off_foot(sol) is not None:
            return None
        F = self.problem.X.get_np(sol.X, "f")[-1, 2, :]
        foot = min(self.problem.feet_index, key=lambda name: F[self.problem.feet_index[name]].sum())
        return foot, max(self.problem.N - late, 1)

    def grounded_feet(self, sol: Solution, share: float = np.inf) -> list[tuple[float, str, int]]:
        """(least load [N], foot, first knot under `share` of m|g|) of each foot that never leaves
        the ground in the plan and whose load falls under that share (default: every such foot,
        from the first knot)."""
        P = self.problem
        F = P.X.get_np(sol.X, "f")[:, 2, :]
        share = share * self.problem.robot.mass * STANDARD_GRAVITY
        candidates = []
        lifted = self.checker.lifted_feet(sol)
        for foot, idx in P.feet_index.items():
            load = F[1:, idx].sum(axis=1)
            if foot in lifted:
                continue                     # it leaves the ground in this plan
            under = np.nonzero(load < share)[0]
            if under.size:
                candidates.append((float(load.min()), foot, int(under[0]) + 1))
        return candidates

    def lift_off(self, chi: np.ndarray, refs: References, sol: Solution, budget: bool = True,
                 first: int | None = None, foot: str | None = None) -> tuple[Solution, str, float, int] | None:
        """The lift-off continuation of a plan that unloads a foot but never lifts it, or None.

        Measured on TALOS's first plan from standing (docs/design.md, "TALOS's first step"): the
        left heel rises 80 mm while the toes stay 0.1-0.2 mm up carrying 15-18 N each, in DCC's
        invariant band (h n^T f <= eps / K_bs), the foot's 33-37 N for a second, and the plan
        never steps. The continuation bounds that foot's (lift_off_foot) normal forces to zero from
        knot `first` (default: where the plan itself first brings them under LIFT_OFF_SHARE of
        the weight), solved from the plan's primal; then the configured problem from that plan,
        with no bound. Where the foot goes, when it lands and whether it stays up are the
        solver's; the caller keeps the plan only if it is cheaper and passes the checks. With `foot`,
        that foot's continuation from `first` whatever its load (`dcc-planner plans
        --lift-off-grounded`, which has the time to try each grounded foot from every other knot)."""
        if foot is None:
            found = self.lift_off_foot(sol)
            if found is None:
                return None
            foot, knot = found
            first = knot if first is None else first
        elif first is None:
            raise ValueError(f"the {foot} foot's lift-off needs the knot it starts from")
        tried = self.solver.solve(chi, refs, guess=sol, warm=False, budget=budget, unloaded={foot: first})
        spent_s, spent_it = tried.solve_time_s, tried.iterations
        if tried.status not in STOPPED and tried.success:
            bounded = tried
            tried = self.solver.solve(chi, refs, guess=bounded, budget=budget)
            spent_s, spent_it = spent_s + tried.solve_time_s, spent_it + tried.iterations
            if not tried.success and tried.status not in STOPPED:
                # the bound's multipliers do not fit the free problem: measured on the straight walk's
                # stall, the warm-started free solve ended in restoration failure after 4-5 iterations
                # from three bounded plans, and from their primal alone converged in 53-70
                tried = self.solver.solve(chi, refs, guess=bounded, warm=False, budget=budget)
                spent_s, spent_it = spent_s + tried.solve_time_s, spent_it + tried.iterations
        return tried, f"{foot} foot lift-off from knot {first}", spent_s, spent_it

    def sliding_gate(self, chi: np.ndarray, refs: References, sol: Solution, less_loaded: bool
                     ) -> tuple[Solution, str, float, int]:
        """The sliding-gate continuation of one foot from the cycle's plan: the less loaded one (the
        one nearer to stepping) or the other."""
        ms = self.settings.mode_search
        weight = self.problem.robot.mass * STANDARD_GRAVITY
        f_z = self.problem.X.get_np(chi, "f")[2]
        feet = sorted(enumerate(self.problem.feet_index.items()), key=lambda item: f_z[item[1][1]].sum())
        j, (foot, _) = feet[0 if less_loaded else 1]
        gate = [0.0, 0.0]     # refs.slide: (left, right), the order of feet_index
        gate[j] = ms.slide
        tried, spent_s, spent_it = sol, 0.0, 0
        for share in ms.slide_loads:
            tried = self.solver.solve(chi, dataclasses.replace(refs, slide=tuple(gate), slide_load=share * weight),
                                       guess=tried, budget=True)
            spent_s, spent_it = spent_s + tried.solve_time_s, spent_it + tried.iterations
            if tried.status in STOPPED:
                break
        if tried.status not in STOPPED:
            tried = self.solver.solve(chi, refs, guess=tried, budget=True)
            spent_s, spent_it = spent_s + tried.solve_time_s, spent_it + tried.iterations
        return tried, f"{foot} foot", spent_s, spent_it
