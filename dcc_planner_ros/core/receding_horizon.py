"""The receding-horizon loop's core: references that move towards the goal, warm starts, checks.

Used by ``dcc-planner walk`` (with a kinematic robot), and by the node and the
replay tool. Each cycle: build the references from the current state and the
goal, solve warm-started from the previous solution shifted by the knots
advanced, and check the plan independently (numeric Pinocchio for the CoM and
the contact points at every knot, the complementarity and friction residuals).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from .complementarity import ComplementarityParameters, interval_normal_residual
from .contact_state import GROUND_HEIGHT, point_load_threshold
from .goal_monitor import within_tolerance
from .ocp import STOPPED, DCCProblem, References, Solution
from .plan_library import PLANS_DIR, PlanLibrary
from .planner_state import standing_state
from .robot_model import STANDARD_GRAVITY, quat_from_yaw, rotation_from_quat


@dataclass(frozen=True)
class Goal:
    """Where the mean contact point should end, and the feet's final yaw (world frame)."""

    x: float
    y: float
    yaw: float


def wrap_angle(a: float) -> float:
    """a in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def yaw_of(R: np.ndarray) -> float:
    """Heading of a rotation's x axis seen from above."""
    return math.atan2(R[1, 0], R[0, 0])


CHECK_SUBSTEPS = 8      # samples per interval of the between-knots check (RecedingHorizonPlanner.between_knots)
# what a plan may have at most, at and between knots (the walk's physics checks)
MAX_LOADED_SLIP_SPEED = 0.01   # a loaded contact point's planar speed [m/s]
MAX_CONTACT_PRODUCT = 0.02     # h n^T f [N m]: 2 N at 1 cm
MAX_COM_ERROR = 1e-4           # the CoM state off the joints' CoM (numeric Pinocchio) [m]


@dataclass
class PlanCheck:
    """Independent checks of one solve (every knot)."""

    max_complementarity_residual: float
    max_com_consistency_error: float
    max_contact_point_error: float
    max_friction_violation: float
    max_loaded_slip_speed: float     # planar speed of a loaded contact point (contact_state), at and between knots [m/s]
    max_contact_product: float       # h n^T f (eq. 8) after the initial (measured) state, at and between knots [N m]
    max_loaded_sway: float = 0.0     # a loaded point's forward kinematics off its line between knots [m]


@dataclass(frozen=True)
class _Plan:
    """States and controls alone, as RecedingHorizonPlanner.check reads a plan (an Ipopt iterate)."""

    X: np.ndarray
    U: np.ndarray


def _after(spent: Solution | None, sol: Solution) -> Solution:
    """`sol`, the attempt that followed `spent`, with what `spent` took added to its time and iterations."""
    if spent is not None:
        sol.solve_time_s += spent.solve_time_s
        sol.iterations += spent.iterations
    return sol


def mode_search_text(search: dict) -> str:
    """One line of a cycle's mode search (a Solution's extra["mode_search"], _kept): each seed's cost
    against the cycle's plan's, and which plan was kept."""
    found = ", ".join(f"{seed} {'failed' if c is None else f'{c:.1f}'}" for seed, c in search["found_cost"].items())
    return f"mode search: {found} against {search['cost']:.1f}, " + \
        (f"kept the plan from the {search['kept']}" if search["kept"] else "not kept")


LIFT_OFF_SHARE = 0.1
"""A foot a plan unloads to less than this share of the weight m|g| while keeping it on the ground is
a lift-off the plan began and did not make (RecedingHorizonPlanner.lift_off): twice the loaded
threshold (contact_state.LOAD_FRACTION), since DCC's invariant band lets a foot 0.1-0.2 mm up carry
about that (TALOS's first plan: 33-48 N of 886 N)."""

STANDING_FIRST_TOLERANCES = 2.0
"""Within this many ``walk.goal_tolerance`` of the goal, and ``walk.yaw_tolerance`` of its yaw, a failed
warm solve tries the standing guess's continuation before its retries from the shifted plan
(RecedingHorizonPlanner._warm_cycle): the walk ends standing there anyway."""


class RecedingHorizonPlanner:
    """Plans one horizon per cycle from the current state, towards a goal."""

    def __init__(self, problem: DCCProblem):
        self.problem = problem
        self.settings = problem.settings
        self.robot = problem.robot
        q = self.robot.standing_configuration()
        # the orientation task's frame, relative to the feet's heading at the standing posture (eq. 62)
        self._frame_standing = self.robot.frame_placement(q, self.robot.settings.orientation_frame).rotation
        # each foot's place (x, y) in the standing stance, relative to the mean contact point, at yaw 0
        points = self.problem.points(standing_state(self.problem))[:2]
        self._stance = {foot: points[:, idx].mean(axis=1) - points.mean(axis=1)
                        for foot, idx in self.problem.feet_index.items()}
        self.previous: Solution | None = None
        self._since = 0       # knots elapsed since the start of the last converged plan
        self.prm = ComplementarityParameters.from_settings(self.settings.contact)
        self._seed: RecedingHorizonPlanner | None = None   # the cold start's seed variant (_seed_plan)
        self._library: PlanLibrary | None = None           # the shipped first plans (plan_library), loaded once
        self._best: np.ndarray | None = None               # the least errors to the goal so far (_stalled)
        self._stalled_cycles = 0                           # cycles since either last fell by the progress
        self._searches = 0                                 # mode searches since the last progress
        self._lift_off_tried = False                       # the lift-off continuation since then

    # ------------------------------------------------------------------ references
    def foot_yaws(self, chi: np.ndarray) -> tuple[float, float]:
        """The heading of each foot (left, right)."""
        sym, X = self.problem.sym, self.problem.X
        feet = sym.feet(X.get_np(chi, "p_B"), X.get_np(chi, "rho"), X.get_np(chi, "s"))
        return yaw_of(np.asarray(feet[1])), yaw_of(np.asarray(feet[3]))

    def feet_yaw(self, chi: np.ndarray) -> float:
        """Mean heading of the two feet."""
        yl, yr = self.foot_yaws(chi)
        return math.atan2(math.sin(yl) + math.sin(yr), math.cos(yl) + math.cos(yr))

    def centroid(self, chi: np.ndarray) -> np.ndarray:
        """Mean of all contact points (x, y)."""
        return self.problem.points(chi)[:2].mean(axis=1)

    def goal_errors(self, chi: np.ndarray, goal: Goal) -> tuple[float, float]:
        """(distance of the mean contact point to the goal, |feet yaw - goal yaw|)."""
        d = float(np.linalg.norm(self.centroid(chi) - [goal.x, goal.y]))
        return d, abs(wrap_angle(self.feet_yaw(chi) - goal.yaw))

    def stance_error(self, chi: np.ndarray, goal: Goal) -> float:
        """How far the foot farthest from its place in the standing stance at the goal is from it (x, y)."""
        points = self.problem.points(chi)[:2]
        Rz = rotation_from_quat(quat_from_yaw(goal.yaw))[:2, :2]
        return max(float(np.linalg.norm(points[:, idx].mean(axis=1) - ([goal.x, goal.y] + Rz @ self._stance[foot])))
                   for foot, idx in self.problem.feet_index.items())

    def references(self, chi: np.ndarray, goal: Goal, first: bool = False) -> References:
        """The mean-contact-point target a bounded step ahead towards the goal; CoM velocity; yaw.

        As the authors did, the target of the contact-point centroid (57) moves towards the
        goal progressively: it is put at most ``targets.target_step`` ahead of the current
        centroid. The desired CoM velocity (58) points at the goal and fades within
        ``slow_down_distance``; the feet (61) and the orientation frame (62) turn towards the
        goal yaw, their target at most ``targets.yaw_step`` ahead of the feet's yaw.

        The ``first`` plan keeps the feet's present yaw, and (58)'s axes along the direction of
        travel, as the shipped first plans were solved: the turn starts with the warm cycles
        (measured: a cold start asked to turn 0.2 rad failed in every attempt of the ladder).
        """
        tgt = self.settings.targets
        c = self.centroid(chi)
        d = np.array([goal.x, goal.y]) - c
        dist = float(np.linalg.norm(d))
        direction = d / dist if dist > 1e-9 else np.zeros(2)
        target = c + direction * min(tgt.target_step, dist)
        speed = tgt.com_speed * min(1.0, dist / tgt.slow_down_distance) if tgt.slow_down_distance > 0 else 0.0
        # the yaw targets move towards the goal yaw progressively too: asked at once, a 0.5 rad
        # turn (chest frame (62) and feet (61)) made every warm solve fail (Error_In_Step_Computation)
        def towards_goal(heading: float) -> float:
            """At most yaw_step from `heading` towards the goal's yaw."""
            return heading + max(-tgt.yaw_step, min(tgt.yaw_step, wrap_angle(goal.yaw - heading)))

        now = self.feet_yaw(chi)
        turn = wrap_angle(goal.yaw - now)
        yaw = now if first else towards_goal(now)
        Rz = rotation_from_quat(quat_from_yaw(yaw))
        foot_yaw, foot_yaw_right = yaw, None
        if tgt.foot_yaw_from == "other" and not first:
            # each foot's (61) target a step ahead of the other foot's heading, not of their mean: from
            # the mean, the lagging foot's step lands just past the leading one (measured in the turn in
            # place: the left foot from 0.31 rad behind the right to 0.06 ahead, the target), the feet's
            # errors then differ by little, and the foot that just stepped, the less loaded, stepped
            # again; from the other foot, the foot that just stepped is at its target and the other is
            # the whole step and the feet's difference from its own (docs/design.md, "Turning in place")
            left, right = self.foot_yaws(chi)
            foot_yaw, foot_yaw_right = towards_goal(right), towards_goal(left)
        # (58)'s axes: along the direction to the goal, or along the feet's heading, where a walk to the
        # side sways its CoM across the heading as a forward walk does
        if tgt.com_velocity_axes == "heading" and not first:
            travel_yaw = yaw
        else:
            travel_yaw = math.atan2(direction[1], direction[0]) if dist > 1e-3 else goal.yaw
        # near the goal the feet are asked to land and share the load (the settle costs fade in): a foot hovering
        # over the goal costs (57) no more than one standing there (measured: TALOS 2 cm from its goal
        # held a foot up; the side walk hovered its right foot for 6 s). Near its yaw too: a turn in
        # place is at its goal's position all along, and its feet turn only by stepping. And only as the
        # feet come to their places in the standing stance at the goal (targets.settle_stance): a walk
        # to the side stood 5 cm from its goal on feet 0.27 m apart, where the settle costs made the
        # trailing foot's last step in cost more than standing (docs/design.md, "The last step")
        near_yaw = abs(turn) / tgt.settle_yaw if tgt.settle_yaw > 0 else 0.0
        near = max(dist / tgt.settle_distance if tgt.settle_distance > 0 else 0.0, near_yaw)
        stance = self.stance_error(chi, goal) / tgt.settle_stance if tgt.settle_stance > 0 else 0.0
        settle = max(0.0, 1.0 - max(near, stance))
        # the horizon's end at the goal, standing over the feet (weights.terminal_com, terminal_support),
        # as the goal nears in position and yaw, whatever the stance: measured with them at every
        # distance, the walk ahead failed its solves 0.8 m from the goal
        finish = max(0.0, 1.0 - max(dist / tgt.finish_distance if tgt.finish_distance > 0 else 0.0, near_yaw))
        # where the CoM is to be at the horizon's end: as far towards the goal as the desired speed
        # takes it in the horizon, and no farther than the goal (weights.terminal_com)
        com = self.problem.X.get_np(chi, "com")[:2]
        to_goal = np.array([goal.x, goal.y]) - com
        d_com = float(np.linalg.norm(to_goal))
        reach = tgt.com_speed * self.problem.N * self.problem.dt
        com_target = com + (to_goal * min(1.0, reach / d_com) if d_com > 1e-9 else 0.0)
        return References(centroid_target=target, foot_yaw=foot_yaw, foot_yaw_right=foot_yaw_right,
                          com_velocity=np.array([speed * direction[0], speed * direction[1], 0.0]),
                          travel_yaw=travel_yaw, frame_rotation=Rz @ self._frame_standing, settle=settle,
                          com_target=com_target, finish=finish)

    # ------------------------------------------------------------------ solving
    def _first_guess(self, chi0: np.ndarray, mode: str | None = None) -> Solution:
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
        return Solution.unsolved(P.pack(Xg, Ug), Xg, Ug, np.zeros(P.N * P.n_g_block), np.zeros(P.n_w), "guess")

    def _continuation(self, chi: np.ndarray, refs: References, guess: Solution, warm: bool,
                      budget: bool = False, relaxations: list | None = None) -> Solution:
        """Solved with the relaxations scaled by each of ``solver.cold_start_relaxations`` in turn.

        With ``warm`` the first solve starts with the warm start's small barrier and pushes
        even without multipliers: from the unloaded-foot guess that keeps Ipopt near it, and
        the plan steps (with Ipopt's default barrier, measured, the first plan stood still).
        """
        spent_s, spent_it = 0.0, 0
        relaxations = self.settings.solver.cold_start_relaxations if relaxations is None else relaxations
        for factor in relaxations[:-1]:
            refs.relaxation = factor
            guess = self.problem.solve(chi, refs, guess=guess, warm=warm, budget=budget)
            warm = True
            spent_s += guess.solve_time_s
            spent_it += guess.iterations
        refs.relaxation = 1.0
        sol = self.problem.solve(chi, refs, guess=guess, warm=warm)
        sol.solve_time_s += spent_s
        sol.iterations += spent_it
        return sol

    def _cold_start(self, chi: np.ndarray, refs: References, attempts: list, near: bool = False) -> Solution:
        """The first solve: the continuation from the first guess; if it fails, a longer continuation
        (x10 first), then the mirrored guess (the other foot unloaded), then the continuation of
        ``solver.cold_start_last_relaxations``. Measured: with some references (a desired CoM speed
        of 0.15 m/s) the configured continuation ended in restoration failure, identically every
        cycle; and the ladder is sensitive: a yaw target of 1.8e-21 rad instead of 0 turned its
        success (goal 1 m ahead) into a failure. For a variant other than
        ``solver.cold_start_normal`` the first try continues from that variant's cold plan."""
        mode = self.settings.solver.first_guess
        mirrored = {"unload-left": "unload-right", "unload-right": "unload-left"}.get(mode, mode)
        relax = self.settings.solver.cold_start_relaxations
        tries = [(mode, None), (mode, [10.0, *relax]), (mirrored, None),
                 (mode, self.settings.solver.cold_start_last_relaxations)]
        if self.settings.solver.cold_start_normal != self.settings.contact.normal:
            tries.insert(0, ("seed", None))
        if near:
            # a goal within the settle distance (a turn in place): nothing to step towards yet, so
            # first the standing guess (measured: from it the first plan of a turn in place by 1.57 rad
            # converged in 22 iterations, where the unloaded-foot guess ended in restoration failure)
            tries.insert(0, ("standing", None))
        spent_s, spent_it = 0.0, 0
        for guess_mode, relaxations in tries:
            if guess_mode == "seed":
                guess = self._seed_plan(chi, refs, attempts)
                spent_s, spent_it = spent_s + guess.solve_time_s, spent_it + guess.iterations
                if guess.status in STOPPED:   # stopped (node shutdown, or the budget spent): no more tries
                    sol = guess
                    break
                if not guess.success:
                    continue
            else:
                guess = self._first_guess(chi, guess_mode)
            sol = self._continuation(chi, refs, guess, warm=True, relaxations=relaxations)
            attempts.append(sol.status)
            spent_s, spent_it = spent_s + sol.solve_time_s, spent_it + sol.iterations
            if sol.success or sol.status in STOPPED:
                break
        sol.solve_time_s, sol.iterations = spent_s, spent_it
        return sol

    def _seed_plan(self, chi: np.ndarray, refs: References, attempts: list) -> Solution:
        """The cold plan of the ``solver.cold_start_normal`` variant (DCC by default), from which the
        configured variant's cold start continues (its multipliers too, as measured): a DCC plan keeps
        h n^T f near zero and steps, where the classical and hyperbolic variants' own cold plans stood
        (an interior point keeps a complementarity product's mode; DCC bounds its rate). The seed's
        problem is built at the first cold start (compiled once, cached on disk)."""
        if self._seed is None:
            kind = self.settings.solver.cold_start_normal
            settings = self.settings.replace(**{"contact.normal": kind})
            self._seed = RecedingHorizonPlanner(DCCProblem(self.robot, settings, self.problem.sym))
        self._seed.problem.abort = self.problem.abort
        seed_attempts = []
        # the seed variant's shipped first plan where one matches (DCC's are shipped), else its cold start
        sol = self._seed._from_library(chi, refs, seed_attempts)
        if sol is None or not sol.success:
            sol = self._seed._cold_start(chi, refs, seed_attempts)
        attempts += [f"{self._seed.settings.contact.normal}: {a}" for a in seed_attempts]
        refs.relaxation = 1.0
        # the blocks of constraints agree up to the complementarity rows' end, where DCC has its
        # invariant rows (ocp): their multipliers are dropped, or missing ones start at zero
        N, n_seed, n_own = self.problem.N, self._seed.problem.n_g_block, self.problem.n_g_block
        blocks = sol.lam_g.reshape(N, n_seed)[:, :n_own]
        lam_g = np.concatenate([blocks, np.zeros((N, max(n_own - n_seed, 0)))], axis=1).ravel()
        return dataclasses.replace(sol, lam_g=lam_g)

    @property
    def library(self) -> PlanLibrary | None:
        """The plan library of ``solver.plan_library`` for this problem (None without one)."""
        folder = self.settings.solver.plan_library
        if not folder:
            return None
        if self._library is None:
            self._library = PlanLibrary(self.problem, PLANS_DIR if folder == "shipped" else folder)
        return self._library

    def _from_library(self, chi: np.ndarray, refs: References, attempts: list) -> Solution | None:
        """The first solve warm-started from the nearest shipped plan (plan_library), or None without one."""
        library = self.library
        found = library.match(chi, refs, self.centroid(chi)) if library is not None else None
        if found is None:
            return None
        entry, guess = found
        sol = self.problem.solve(chi, refs, guess=guess, budget=True)
        attempts.append(f"library {entry.name}: {sol.status}")
        sol.extra["library_entry"] = entry.name
        return sol

    # what a cycle carries to the next: the warm start and the mode search's progress (_stalled)
    MEMORY = ("previous", "_since", "_best", "_stalled_cycles", "_searches", "_lift_off_tried")

    def memory(self) -> dict:
        """What the next cycle starts from besides its state: the last converged plan, the knots
        since it, and the mode search's record of progress (``walk --save-cycles``)."""
        return {name: getattr(self, name) for name in self.MEMORY}

    def restore(self, memory: dict) -> None:
        """Start the next cycle from a memory() (``walk --resume``)."""
        unknown = set(memory) - set(self.MEMORY)
        if unknown:
            raise ValueError(f"a planner memory with unknown fields {sorted(unknown)}")
        for name, value in memory.items():
            setattr(self, name, value)

    @property
    def knots_since_plan(self) -> int:
        """The knots from the last converged plan to the last cycle's state (its warm start's shift)."""
        return self._since

    def reset(self) -> None:
        """Forget the warm start: the next plan is a cold start."""
        self.previous = None
        self._since = 0
        self._best, self._stalled_cycles, self._searches, self._lift_off_tried = None, 0, 0, False

    # ------------------------------------------------------------------ the mode search
    def _stalled(self, chi: np.ndarray, goal: Goal) -> bool:
        """Whether the walk has not come nearer its goal for ``mode_search.stall_cycles`` cycles, with
        the goal not reached; each call is one cycle. Nearer: the feet's centroid or the CoM closer by
        ``mode_search.progress``, or the feet's heading by ``progress_yaw``, than they have been. After
        a search the count starts again."""
        ms, X = self.settings.mode_search, self.problem.X
        d, yaw = self.goal_errors(chi, goal)
        # the feet's centroid moves only when a foot steps, so the CoM counts too: a walk between two
        # steps is not stalled (the base's heading does not: a standing iCub's pelvis twists 0.3 rad
        # in 6 s, measured)
        d_com = float(np.linalg.norm(X.get_np(chi, "com")[:2] - [goal.x, goal.y]))
        errors = np.array([d, d_com, yaw])
        thresholds = np.array([ms.progress, ms.progress, ms.progress_yaw])
        if self._best is None or np.any(errors < self._best - thresholds):
            self._best = errors if self._best is None else np.minimum(errors, self._best)
            self._stalled_cycles, self._searches, self._lift_off_tried = 0, 0, False
        else:
            self._stalled_cycles += 1
        return (ms.enabled and self.problem.foot_twist and not within_tolerance(self.settings.walk, d, yaw)
                and self._stalled_cycles >= ms.stall_cycles)

    def _mode_search(self, chi: np.ndarray, refs: References, sol: Solution, attempts: list) -> Solution:
        """The stalled cycle solved again from a seed, one a search. A stall's first search is the
        lift-off continuation (lift_off) if the cycle's plan unloads a foot it keeps on the ground,
        or with ``mode_search.late_lift_off`` that of the foot less loaded at the horizon's end
        (late_lift_off_foot);
        then, in turn: with ``mode_search.library_seed`` first the shipped plan of the goal's direction moved under the
        robot (plan_library.nearest_direction), then its mirror image, the same step with the other
        foot first (plan_library.lateral_image); then from its own plan through the sliding-gate
        continuation of the less loaded foot, then of the other (_sliding_gate).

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
        self._stalled_cycles = 0
        ms = self.settings.mode_search
        if not self._lift_off_tried:     # a stall's first search: the lift-off, if the plan has one
            self._lift_off_tried = True
            found = self.lift_off(chi, refs, sol, budget=True)
            late = self.late_lift_off_foot(sol) if found is None else None
            if late is not None:
                found = self.lift_off(chi, refs, sol, budget=True, foot=late[0], first=late[1])
            if found is not None:
                tried, seed, spent_s, spent_it = found
                return self._kept(sol, tried, seed, spent_s, spent_it, attempts)
        library = self.library if ms.library_seed and self.library is not None and self.library.entries else None
        seeds = (["library", "library image"] if library is not None else []) + ["less loaded", "more loaded"]
        seed = seeds[self._searches % len(seeds)]
        self._searches += 1
        found = None
        if seed.startswith("library"):
            found = library.nearest_direction(refs, self.centroid(chi))
            if seed == "library image":
                found = library.lateral_image(found[0], self.centroid(chi))
            seed = "more loaded" if found is None else f"library {found[0].name}"   # no image: not symmetric
        if found is not None:
            tried = self.problem.solve(chi, refs, guess=found[1], budget=True)
            spent_s, spent_it = tried.solve_time_s, tried.iterations
        else:
            tried, seed, spent_s, spent_it = self._sliding_gate(chi, refs, sol, seed == "less loaded")
        return self._kept(sol, tried, seed, spent_s, spent_it, attempts)

    def _kept(self, sol: Solution, tried: Solution, seed: str, spent_s: float, spent_it: int,
              attempts: list) -> Solution:
        """The cheaper of the cycle's plan and a seed's, the seed's only if it converged and passes the
        plan checks; the cycle's time and iterations are both solves'."""
        attempts.append(f"mode search, {seed}: {tried.status}")
        keep = tried.success and tried.cost < sol.cost and self.passes(self.check(tried))
        best = tried if keep else sol
        best.solve_time_s = sol.solve_time_s + spent_s      # the cycle's time: all of it
        best.iterations = sol.iterations + spent_it
        best.extra["mode_search"] = {"cost": sol.cost, "found_cost": {seed: tried.cost if tried.success else None},
                                     "kept": seed if keep else None, "iterations": spent_it, "time_s": spent_s}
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
        heights = P.points(sol.X)[:, 2, :]
        share = share * self.robot.mass * STANDARD_GRAVITY
        candidates = []
        for foot, idx in P.feet_index.items():
            load = F[1:, idx].sum(axis=1)
            if np.any(np.all(heights[1:, idx] >= GROUND_HEIGHT, axis=1)):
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
        P = self.problem
        tried = P.solve(chi, refs, guess=sol, warm=False, budget=budget, unloaded={foot: first})
        spent_s, spent_it = tried.solve_time_s, tried.iterations
        if tried.status not in STOPPED and tried.success:
            bounded = tried
            tried = P.solve(chi, refs, guess=bounded, budget=budget)
            spent_s, spent_it = spent_s + tried.solve_time_s, spent_it + tried.iterations
            if not tried.success and tried.status not in STOPPED:
                # the bound's multipliers do not fit the free problem: measured on the straight walk's
                # stall, the warm-started free solve ended in restoration failure after 4-5 iterations
                # from three bounded plans, and from their primal alone converged in 53-70
                tried = P.solve(chi, refs, guess=bounded, warm=False, budget=budget)
                spent_s, spent_it = spent_s + tried.solve_time_s, spent_it + tried.iterations
        return tried, f"{foot} foot lift-off from knot {first}", spent_s, spent_it

    def _sliding_gate(self, chi: np.ndarray, refs: References, sol: Solution, less_loaded: bool
                      ) -> tuple[Solution, str, float, int]:
        """The sliding-gate continuation of one foot from the cycle's plan: the less loaded one (the
        one nearer to stepping) or the other."""
        ms = self.settings.mode_search
        weight = self.robot.mass * STANDARD_GRAVITY
        f_z = self.problem.X.get_np(chi, "f")[2]
        feet = sorted(enumerate(self.problem.feet_index.items()), key=lambda item: f_z[item[1][1]].sum())
        j, (foot, _) = feet[0 if less_loaded else 1]
        gate = [0.0, 0.0]     # refs.slide: (left, right), the order of feet_index
        gate[j] = ms.slide
        tried, spent_s, spent_it = sol, 0.0, 0
        for share in ms.slide_loads:
            tried = self.problem.solve(chi, dataclasses.replace(refs, slide=tuple(gate), slide_load=share * weight),
                                       guess=tried, budget=True)
            spent_s, spent_it = spent_s + tried.solve_time_s, spent_it + tried.iterations
            if tried.status in STOPPED:
                break
        if tried.status not in STOPPED:
            tried = self.problem.solve(chi, refs, guess=tried, budget=True)
            spent_s, spent_it = spent_s + tried.solve_time_s, spent_it + tried.iterations
        return tried, f"{foot} foot", spent_s, spent_it

    def passes(self, check: PlanCheck) -> bool:
        """Whether a plan meets the walk's physics: no loaded point slides, none carries force off the
        ground (at and between knots), the CoM is the joints', the forces in their cones."""
        return (check.max_loaded_slip_speed <= MAX_LOADED_SLIP_SPEED
                and check.max_contact_product <= MAX_CONTACT_PRODUCT
                and check.max_com_consistency_error <= MAX_COM_ERROR and check.max_friction_violation <= 1e-3)

    def iterate_passes(self, X: np.ndarray, U: np.ndarray) -> bool:
        """Whether an iterate's plan passes the walk's checks (solver.mode checked stops there)."""
        return self.passes(self.check(_Plan(X, U)))

    def plan(self, chi: np.ndarray, goal: Goal, shift_knots: int | None = None) -> Solution:
        """One cycle's solve from the state `chi`, `shift_knots` after the previous cycle's.

        Warm-started from the last converged plan shifted by the knots elapsed since it was
        made. A failed warm solve is retried from the shifted plan without its multipliers,
        then (``solver.recovery``) by the cold start's continuation from it, and within
        ``targets.settle_distance`` of the goal from the standing guess (first of them within twice
        ``walk.goal_tolerance`` and ``walk.yaw_tolerance``); after those the
        plan is reported failed and the next cycle tries again from the last converged plan.
        """
        refs = self.references(chi, goal, first=self.previous is None)
        advance = self.settings.walk.advance_knots if shift_knots is None else shift_knots
        if self.previous is not None:
            # a plan used up (a cycle slower than the horizon, in real time) leaves the robot holding its
            # last knot: the solve warm-starts from that knot held rather than cold (600 iterations and
            # more, measured beside the mock robot in real time, where every cycle after a long one was cold)
            self._since = min(self._since + advance, self.problem.N)
        attempts = []
        if self.previous is None:
            sol = self._from_library(chi, refs, attempts)
            if sol is None or (not sol.success and sol.status not in STOPPED):
                near = self.goal_errors(chi, goal)[0] < self.settings.targets.settle_distance
                sol = _after(sol, self._cold_start(chi, refs, attempts, near))
        else:
            # the warm solve, its retries and the recovery share one budget of the planning thread's CPU
            # time, so that a cycle ends (with the previous plan or the standing reference if it failed)
            # within it, and the same on a loaded machine as on a quiet one
            self.problem.deadline = time.thread_time() + self.settings.solver.warm_max_cpu_time
            try:
                sol = self._warm_cycle(chi, refs, attempts, *self.goal_errors(chi, goal))
                if self._stalled(chi, goal) and sol.success:
                    sol = self._mode_search(chi, refs, sol, attempts)
            finally:
                self.problem.deadline = None
        sol.extra["references"] = refs
        sol.extra["attempts"] = attempts
        if sol.success:
            self.previous = sol
            self._since = 0
        return sol

    def _warm_cycle(self, chi: np.ndarray, refs: References, attempts: list, distance: float = np.inf,
                    yaw_error: float = np.inf) -> Solution:
        """The warm-started solve from the previous plan shifted, and its retries (see plan); at
        `distance` from the goal within ``targets.settle_distance``, also the continuation from the
        standing guess: first within STANDING_FIRST_TOLERANCES of ``walk.goal_tolerance`` and of
        ``walk.yaw_tolerance`` (`yaw_error`), else last."""
        shift = self._since
        mode = self.settings.solver.mode
        accept = self.iterate_passes if mode == "checked" else None
        sol = self.problem.solve(chi, refs, guess=self.previous, shift_knots=shift, budget=True,
                                 rti=mode == "rti", accept=accept)
        attempts.append(sol.status)
        w0 = sol.extra["start"]      # the shifted plan (and feasible tail) the retries start from
        if not sol.success and sol.status not in STOPPED and mode == "rti":
            # the bounded cycle left it infeasible: Ipopt from the same shifted plan
            sol = _after(sol, self.problem.solve(chi, refs, guess=self.previous, shift_knots=shift, budget=True))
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
            sol = _after(sol, self._continuation(chi, refs, self._first_guess(chi, "standing"), warm=True,
                                                 budget=True))
            attempts.append(f"standing guess: {sol.status}")
            return sol

        if not sol.success and sol.status not in STOPPED and first:
            sol = from_standing(sol)
        if not sol.success and sol.status not in STOPPED:
            shifted = Solution.unsolved(w0, *self.problem.unpack(w0), np.zeros_like(self.previous.lam_g),
                                        np.zeros_like(self.previous.lam_x), "shifted")
            sol = _after(sol, self.problem.solve(chi, refs, guess=shifted, warm=False, budget=True))
            attempts.append(sol.status)
            if not sol.success and sol.status not in STOPPED and recovery:
                sol = _after(sol, self._continuation(chi, refs, shifted, warm=False, budget=True))
                attempts.append(sol.status)
            if not sol.success and sol.status not in STOPPED and standing and not first:
                sol = from_standing(sol)
        return sol

    # ------------------------------------------------------------------ independent checks
    def check(self, sol: Solution) -> PlanCheck:
        """Numeric Pinocchio and residuals at every knot of a plan; the slip and h n^T f between knots too."""
        P, X, U, robot = self.problem, self.problem.X, self.problem.U, self.robot
        com_err = point_err = 0.0
        mu = self.settings.contact.friction_coefficient
        friction = 0.0
        for chi in sol.X:
            q = robot.pin_configuration(X.get_np(chi, "p_B"), X.get_np(chi, "rho") / np.linalg.norm(X.get_np(chi, "rho")),
                                        X.get_np(chi, "s"))
            com_err = max(com_err, float(np.abs(X.get_np(chi, "com") - robot.com(q)).max()))
            point_err = max(point_err, float(np.abs(P.points(chi).T - robot.contact_positions(q)).max()))
            f = X.get_np(chi, "f")
            friction = max(friction, float(np.max(np.hypot(f[0], f[1]) - mu * f[2])))
        comp = 0.0
        points = P.points(sol.X)
        velocities = P.point_velocities(sol.X, sol.U)
        contact = self.settings.contact
        for k in range(P.N):
            p, f, p1, f1 = points[k], X.get_np(sol.X[k], "f"), points[k + 1], X.get_np(sol.X[k + 1], "f")
            r = interval_normal_residual(contact.normal, contact.dcc_discretization, self.prm, P.dt, p[2], f[2],
                                         velocities[k][2], U.get_np(sol.U[k], "u_f")[2], p1[2], f1[2])
            comp = max(comp, float(r.max()))
        slip, product, sway = self.between_knots(sol.X)
        return PlanCheck(comp, com_err, point_err, max(friction, 0.0), slip, max(product, 0.0), sway)

    def between_knots(self, states: np.ndarray, substeps: int = CHECK_SUBSTEPS) -> tuple[float, float, float]:
        """(largest planar speed of a loaded contact point, largest h n^T f, largest sway of a loaded
        point) along a plan's states, at the knots and between them.

        Between two knots the plan is the forward-Euler line of every state from one knot to the
        next (37), the contact points' too (38): the report's points are states, tied to the joints
        by (44) at the knots, and the controller tracks them as the contact-point references. So a
        point may rise while it carries force, or slide while its force grows, between two knots that
        each look right. Each interval is sampled at `substeps` + 1 instants. A point is loaded on a
        piece between two samples where it carries more than its share of contact_state's load at
        either end; its speed there is its displacement over the piece. h n^T f (8) is read at every
        sample after the initial state, the measured one.

        The sway is how far the forward kinematics of the joints' own Euler line (43) takes a loaded
        point from that line of points, at most: the joints' velocity references followed open loop
        move a foot that is at one place at both knots by O(dt^2 |q'|^2) between them
        (docs/design.md, "The plan check between knots")."""
        P, X = self.problem, self.problem.X
        states = np.asarray(states, float)
        sigma = np.arange(substeps) / substeps

        def on_lines(values):       # (K+1, ...) at the knots -> (S, ...) at the samples
            lines = values[:-1, None] + sigma.reshape((1, -1) + (1,) * (values.ndim - 1)) * np.diff(values, axis=0)[:, None]
            return np.concatenate([lines.reshape((-1,) + values.shape[1:]), values[-1:]])

        samples = on_lines(states)
        rho = X.get_np(samples, "rho")
        samples[:, X.slices["rho"]] = rho / np.linalg.norm(rho, axis=-1, keepdims=True)
        points = on_lines(P.points(states))                          # (S, 3, n_c), (38)
        normal = X.get_np(samples, "f")[:, 2, :]                     # (S, n_c), flat ground: n = e3
        product = float(np.max(points[1:, 2, :] * normal[1:])) if len(samples) > 1 else 0.0
        speed = np.hypot(*(np.diff(points[:, :2, :], axis=0) / (P.dt / substeps)).transpose(1, 0, 2))
        threshold = point_load_threshold(P.robot.mass, len(P.feet_index["left"]))
        loaded = np.maximum(normal[:-1], normal[1:]) > threshold
        slip = float(speed[loaded].max()) if loaded.any() else 0.0
        sway = np.linalg.norm(P.points(samples) - points, axis=1)   # (S, n_c)
        sway = float(sway[normal > threshold].max()) if np.any(normal > threshold) else 0.0
        return slip, product, sway
