"""The lift-off continuation's parts (ModeSearch.lift_off): which foot of a plan it lifts
and from which knot, and the bound it solves with. Its solves are measured in walks (docs/design.md,
"TALOS's first step"); here, the rules that pick them."""

import numpy as np
import pytest

from dcc_planner_ros.core.model.contact_state import GROUND_HEIGHT
from dcc_planner_ros.core.planning.horizon_solve import HorizonSolver
from dcc_planner_ros.core.solvers.solution import Solution
from dcc_planner_ros.core.planning.planner_state import standing_state
from dcc_planner_ros.core.planning.mode_search import LIFT_OFF_SHARE
from dcc_planner_ros.core.planning.receding_horizon import RecedingHorizonPlanner
from dcc_planner_ros.core.model.robot_model import GRAVITY


def plan_with_loads(P, left_share):
    """A standing plan whose left foot carries left_share[k] of the weight at knot k (the right the
    rest), each foot's load spread evenly over its points."""
    chi = standing_state(P)
    weight = -P.robot.mass * GRAVITY[2]
    X = np.repeat(chi[None, :], P.N + 1, axis=0)
    for k, share in enumerate(left_share):
        f = np.zeros((3, P.nc))
        for foot, part in (("left", share), ("right", 1.0 - share)):
            idx = P.feet_index[foot]
            f[2, idx] = part * weight / len(idx)
        P.X.set_np(X[k], "f", f)
    U = np.zeros((P.N, P.nu))
    return chi, Solution.unsolved(P.plan(X, U), np.zeros(P.lbg.shape), np.zeros(P.n_w), "test plan")


def test_the_foot_a_plan_unloads_on_the_ground_is_lifted_from_where_its_load_falls_under_the_share(icub_problem):
    P = icub_problem
    planner = RecedingHorizonPlanner(P)
    shares = np.linspace(0.5, 0.02, P.N + 1)          # the left foot unloading along the horizon
    _, sol = plan_with_loads(P, shares)
    foot, first = planner.mode_search.lift_off_foot(sol)
    assert foot == "left"
    assert shares[first] < LIFT_OFF_SHARE <= shares[first - 1]
    # a foot that keeps more than the share is not a lift-off the plan began
    _, sol = plan_with_loads(P, np.full(P.N + 1, 0.5))
    assert planner.mode_search.lift_off_foot(sol) is None


def test_a_plan_that_takes_no_step_has_both_feet_grounded_whatever_their_loads(icub_problem):
    # `dcc-planner plans --lift-off-grounded` tries the lift-off of each grounded foot of a plan that
    # takes no step (TALOS's `left` plan keeps a fifth of its weight or more on each foot)
    P = icub_problem
    planner = RecedingHorizonPlanner(P)
    weight = -P.robot.mass * GRAVITY[2]
    _, sol = plan_with_loads(P, np.full(P.N + 1, 0.3))
    grounded = sorted(planner.mode_search.grounded_feet(sol))
    assert [foot for _, foot, _ in grounded] == ["left", "right"]
    assert grounded[0][0] == pytest.approx(0.3 * weight, rel=1e-2) and grounded[0][2] == 1
    assert grounded[1][0] == pytest.approx(0.7 * weight, rel=1e-2)
    assert planner.mode_search.grounded_feet(sol, LIFT_OFF_SHARE) == []     # neither is a lift-off the plan began
    assert planner.mode_search.lift_off_foot(sol) is None
    chi, _ = plan_with_loads(P, np.full(P.N + 1, 0.3))
    with pytest.raises(ValueError, match="left foot"):      # a chosen foot needs its first knot
        planner.mode_search.lift_off(chi, None, sol, budget=False, foot="left")


def test_the_late_lift_off_is_the_foot_less_loaded_at_the_horizons_end_when_none_unloads_under_the_share(
        icub_problem):
    # mode_search.late_lift_off: the straight walk's stall with both feet down, the trailing foot's
    # load falling from 160 to 65 N (docs/design.md, "The trailing foot's last step")
    late = icub_problem
    planner = RecedingHorizonPlanner(late)
    planner.mode_search.settings = planner.mode_search.settings.replace(**{"mode_search.late_lift_off": 0})
    assert planner.mode_search.late_lift_off_foot(plan_with_loads(late, np.full(late.N + 1, 0.5))[1]) is None  # off
    # the rule reads the planner's settings only (no problem is rebuilt for an option of the search)
    planner.mode_search.settings = planner.mode_search.settings.replace(**{"mode_search.late_lift_off": 4})
    _, sol = plan_with_loads(late, np.linspace(0.4, 0.7, late.N + 1))    # the right foot unloading to 0.3
    assert planner.mode_search.lift_off_foot(sol) is None
    assert planner.mode_search.late_lift_off_foot(sol) == ("right", late.N - 4)
    # a lift-off the plan began comes first (lift_off_foot); so does a foot the plan lifts
    _, sol = plan_with_loads(late, np.linspace(0.5, 0.02, late.N + 1))
    assert planner.mode_search.late_lift_off_foot(sol) is None
    X = sol.X.copy()
    p_B = late.X.get_np(X[5], "p_B").copy()
    late.X.set_np(X[5], "p_B", p_B + [0.0, 0.0, 2 * GROUND_HEIGHT])
    lifted = Solution.unsolved(late.plan(X, sol.U), sol.lam_g, sol.lam_x, "test plan")
    assert planner.mode_search.late_lift_off_foot(lifted) is None


def test_a_foot_that_leaves_the_ground_in_the_plan_is_not_lifted_again(icub_problem):
    P = icub_problem
    planner = RecedingHorizonPlanner(P)
    _, sol = plan_with_loads(P, np.linspace(0.5, 0.02, P.N + 1))
    X = sol.X.copy()
    p_B = P.X.get_np(X[5], "p_B").copy()
    P.X.set_np(X[5], "p_B", p_B + [0.0, 0.0, 2 * GROUND_HEIGHT])     # both feet up at one knot
    assert P.points(X)[5, 2].min() >= GROUND_HEIGHT
    lifted = Solution.unsolved(P.plan(X, sol.U), sol.lam_g, sol.lam_x, "test plan")
    assert planner.mode_search.lift_off_foot(lifted) is None


def test_the_continuation_bounds_only_that_foots_normal_forces_from_its_knot(icub_problem, standing_references):
    P = icub_problem
    chi = standing_state(P)
    refs = standing_references(P, chi)
    solver = HorizonSolver(P)
    free, _ = solver.arguments(chi, refs)
    bounded, _ = solver.arguments(chi, refs, unloaded={"left": 4})
    step = P.nx + P.nu
    f = P.X.slices["f"]
    fz = [f.start + 3 * i + 2 for i in range(P.nc)]
    left = [fz[i] for i in P.feet_index["left"]]
    right = [fz[i] for i in P.feet_index["right"]]
    for k in range(P.N + 1):
        at = k * step
        assert np.array_equal(bounded["ubx"][at + np.array(right)], free["ubx"][at + np.array(right)])
        assert np.all(bounded["ubx"][at + np.array(left)] == (0.0 if k >= 4 else free["ubx"][at + np.array(left)]))
    changed = np.nonzero(bounded["ubx"] != free["ubx"])[0]
    assert len(changed) == len(left) * (P.N + 1 - 4)
    assert np.array_equal(bounded["lbx"], free["lbx"])
    # the first knot (76) stays fixed to the state, whatever the knot asked
    at_zero, _ = solver.arguments(chi, refs, unloaded={"left": 0})
    assert np.array_equal(at_zero["ubx"][:P.nx], free["ubx"][:P.nx])
    assert at_zero["ubx"][step + left[0]] == pytest.approx(0.0)


def test_a_stalls_first_search_is_the_lift_off_then_the_seeds_in_turn(icub, icub_settings, icub_symbolic):
    """The mode search's order (ModeSearch.search) on a plan whose left foot unloads on
    the ground: the lift-off first, then the sliding gates; on a plan with both feet loaded, the
    sliding gates at once, or the late lift-off first when it is on (the default). Real Ipopt
    solves, each stopped by a budget of a tenth of a second, so neither plan is kept: what is tested
    is which seed each search solves."""
    from dcc_planner_ros.core.problem.ocp import DCCProblem
    settings = icub_settings.replace(**{"solver.warm_max_cpu_time": 0.1, "solver.plan_library": "",
                                        "mode_search.library_seed": False, "mode_search.late_lift_off": 0})
    P = DCCProblem(icub, settings, icub_symbolic)
    planner = RecedingHorizonPlanner(P)
    chi, sol = plan_with_loads(P, np.linspace(0.5, 0.02, P.N + 1))
    refs = planner.references(chi, planner_goal(planner, chi))
    first, second = [], []
    kept = planner.mode_search.search(chi, refs, sol, first)
    assert first[0].startswith("mode search, left foot lift-off from knot") and kept is sol
    assert kept.report.mode_search.kept is None
    planner.mode_search.search(chi, refs, sol, second)
    assert second[0].startswith("mode search, ") and "lift-off" not in second[0] and "foot" in second[0]
    # both feet loaded: no lift-off, the sliding gate of the less loaded foot at once
    planner.reset()
    chi, standing = plan_with_loads(P, np.full(P.N + 1, 0.5))
    attempts = []
    planner.mode_search.search(chi, refs, standing, attempts)
    assert "lift-off" not in attempts[0] and attempts[0].startswith("mode search, ")
    # with the late lift-off on, a stall with both feet loaded first lifts the foot less loaded at the
    # horizon's end (equal here: the left) from late_lift_off knots before it
    planner.reset()
    planner.mode_search.settings = planner.mode_search.settings.replace(**{"mode_search.late_lift_off": 4})
    attempts = []
    planner.mode_search.search(chi, refs, standing, attempts)
    assert attempts[0].startswith(f"mode search, left foot lift-off from knot {P.N - 4}")


def planner_goal(planner, chi):
    """A goal 0.3 m to the left of the robot's feet."""
    from dcc_planner_ros.core.planning.references import Goal
    c = planner.reference_policy.centroid(chi)
    return Goal(c[0], c[1] + 0.3, 0.0)


def test_the_cold_starts_last_rung_steps_from_the_standing_plan(icub, icub_settings, icub_symbolic):
    """ColdStart.step_from_standing: from standing towards 0.5 m ahead with no shipped plan, the
    standing guess's plan (every row met at the start) converges, and it steps, or the lift-off
    continuation from the horizon's middle knot makes of it a plan that steps: converged, one foot off
    the ground at some knots while the other carries the weight, and the plan checks passed."""
    from dcc_planner_ros.core.problem.ocp import DCCProblem
    from dcc_planner_ros.core.planning.references import Goal
    settings = icub_settings.replace(**{"solver.plan_library": ""})
    P = DCCProblem(icub, settings, icub_symbolic)
    planner = RecedingHorizonPlanner(P)
    chi = standing_state(P)
    refs = planner.references(chi, Goal(0.5, 0.0, 0.0), first=True)
    attempts = []
    sol = planner.cold.step_from_standing(chi, refs, attempts)
    assert attempts[0] in ("standing guess: Solve_Succeeded", "standing guess: Solved_To_Acceptable_Level"), attempts
    # the standing guess's plan steps as it is, or the lift-off continuation of a foot makes it step
    assert sol.success and (attempts[-1] == "standing guess: steps" or "lift-off from knot 10" in attempts[-1]), attempts
    check = planner.check(sol)
    assert planner.passes(check), check
    heights = P.points(sol.X)[:, 2, :]
    F = sol.plan.state("f")[:, 2, :]
    up = [foot for foot, idx in P.feet_index.items() if np.any(np.all(heights[:, idx] >= GROUND_HEIGHT, axis=1))]
    assert len(up) == 1, up                            # one foot steps, the other stands
    weight = -P.robot.mass * GRAVITY[2]
    assert F[0].sum() == pytest.approx(weight, rel=1e-3)
    swing = np.all(heights[:, P.feet_index[up[0]]] >= GROUND_HEIGHT, axis=1)
    stance = [i for foot, idx in P.feet_index.items() if foot != up[0] for i in idx]
    assert np.all(F[swing][:, stance].sum(axis=1) >= 0.99 * F[swing].sum(axis=1))   # the stance foot carries it
    assert np.all(F.sum(axis=1) > 0.5 * weight)                                     # and nobody flies
    assert sol.iterations > 0 and sol.solve_time_s > 0


def test_a_seeds_plan_changes_the_contact_mode_only_if_it_lifts_a_foot_earlier(icub_problem):
    """ModeSearch.new_mode: of a stall's seeds, only a plan that lifts a foot sooner than the cycle's
    plan (or one it keeps down) is a new contact mode; after a search that keeps no plan the next
    seed is tried after mode_search.retry_cycles, not a whole stall."""
    P = icub_problem
    planner = RecedingHorizonPlanner(P)
    search = planner.mode_search
    _, down = plan_with_loads(P, np.full(P.N + 1, 0.5))

    def lifted_at(knot):
        X = down.X.copy()
        for k in range(knot, knot + 3):       # both feet up for three knots from `knot`
            P.X.set_np(X[k], "p_B", P.X.get_np(X[k], "p_B") + [0.0, 0.0, 2 * GROUND_HEIGHT])
        return Solution.unsolved(P.plan(X, down.U), down.lam_g, down.lam_x, "test plan")
    at5, at8 = lifted_at(5), lifted_at(8)
    assert planner.checker.lift_off_knots(at5) == {"left": 5, "right": 5}
    assert planner.checker.lift_off_knots(down) == {}
    assert search.new_mode(down, at8) and search.new_mode(at8, at5)
    assert not search.new_mode(at5, at5) and not search.new_mode(at5, at8) and not search.new_mode(at5, down)
    ms = P.settings.mode_search
    search.stalled_cycles = ms.stall_cycles
    kept = search.kept(down, at5, "library left", 0.0, 0, [])        # not converged: not kept
    assert kept is down and kept.report.mode_search.kept is None
    assert search.stalled_cycles == ms.stall_cycles - ms.retry_cycles
    search.round_done = True              # every seed tried once in this stall: a whole stall to the next
    search.kept(down, at5, "more loaded", 0.0, 0, [])
    assert search.stalled_cycles == 0


def test_a_stall_is_counted_with_both_feet_down_and_is_shorter_once_the_walk_has_stepped(icub_problem):
    """ModeSearch.stalled: cycles without progress count only with both feet on the ground (a foot in
    the air is a step under way); a stall is mode_search.stall_cycles long before the walk's first
    step, stepping_stall_cycles after it."""
    from dcc_planner_ros.core.planning.references import Goal
    P = icub_problem
    planner = RecedingHorizonPlanner(P)
    search = planner.mode_search
    ms = P.settings.mode_search
    assert ms.stepping_stall_cycles < ms.stall_cycles
    chi = standing_state(P)
    goal = Goal(1.0, 0.0, 0.0)
    flags = [search.stalled(chi, goal) for _ in range(ms.stall_cycles + 1)]
    assert flags == [False] * ms.stall_cycles + [True] and not search.stepped
    up = chi.copy()
    P.X.set_np(up, "p_B", P.X.get_np(chi, "p_B") + [0.0, 0.0, 2 * GROUND_HEIGHT])   # both feet in the air
    search.reset()
    counts = []
    for _ in range(3):
        search.stalled(up, goal)
        counts.append(search.stalled_cycles)
    assert counts == [0, 0, 0] and search.stepped
    # a foot held up longer than a stall is hovering: the count runs again
    for _ in range(ms.stall_cycles):
        search.stalled(up, goal)
    up_cycles = 3 + ms.stall_cycles
    assert search.stalled_cycles == up_cycles - ms.stall_cycles
    search.stalled_cycles = 0
    assert [search.stalled(chi, goal) for _ in range(ms.stepping_stall_cycles)][-1]


def test_a_kept_plan_has_until_its_lift_off_before_the_stall_counts_again(icub_problem, monkeypatch):
    P = icub_problem
    planner = RecedingHorizonPlanner(P)
    search = planner.mode_search
    _, down = plan_with_loads(P, np.full(P.N + 1, 0.5))
    X = down.X.copy()
    for k in (9, 10, 11):
        P.X.set_np(X[k], "p_B", P.X.get_np(X[k], "p_B") + [0.0, 0.0, 2 * GROUND_HEIGHT])
    step = Solution.unsolved(P.plan(X, down.U), down.lam_g, down.lam_x, "test plan")
    step.success, step.cost, down.cost = True, 1.0, 2.0
    monkeypatch.setattr(search.checker, "passes", lambda check: True)     # the rule, not the plan checks
    kept = search.kept(down, step, "left foot", 0.0, 0, [])
    assert kept is step and kept.report.mode_search.kept == "left foot"
    assert search.stalled_cycles == -(9 // P.settings.walk.advance_knots)
