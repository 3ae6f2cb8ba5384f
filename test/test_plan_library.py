"""The shipped first plans (plan_library): they belong to the shipped configs, a changed problem never
uses them, and the first plan warm-started from one is a converged, physical plan that steps."""

import numpy as np
import pytest

from dcc_planner_ros.core.planning.mirror import M
from dcc_planner_ros.core.model.robot_model import GRAVITY
from dcc_planner_ros.core.problem.ocp import DCCProblem
from dcc_planner_ros.core.model.contact_state import point_load_threshold
from dcc_planner_ros.core.planning.plan_library import PLANS_DIR, Entry, PlanLibrary, problem_fingerprint
from dcc_planner_ros.core.planning.planner_state import standing_state
from dcc_planner_ros.core.planning.references import Goal
from dcc_planner_ros.core.planning.receding_horizon import RecedingHorizonPlanner
from dcc_planner_ros.core.model.robot_model import RobotModel
from dcc_planner_ros.core.settings import load_robot_settings

REBUILD = "rebuild them with `dcc-planner plans --robot {robot}` (the problem changed)"


@pytest.mark.parametrize("robot", ["icub", "talos"])
def test_every_shipped_plan_belongs_to_its_robots_config_and_starts_standing(robot, request):
    """Each file of config/plans is a plan of its robot's shipped problem (none stale), starting from
    the standing state with the forces carrying the weight, and unloading a foot within the horizon."""
    if robot == "icub":
        problem = request.getfixturevalue("icub_problem")
    else:       # the fingerprint is the problem's, not the solver's: CasADi's own derivatives, no compiling
        settings = load_robot_settings(robot).replace(**{"solver.derivatives": "casadi"})
        problem = DCCProblem(RobotModel(settings.robot), settings)
    files = sorted(PLANS_DIR.glob(f"{robot}-*.npz"))
    assert "ahead" in {Entry.load(p).name for p in files}
    fingerprint = problem_fingerprint(problem)
    stale = [p.name for p in files if Entry.load(p).fingerprint != fingerprint]
    assert not stale, f"{stale} do not match config/{robot}.yaml's problem: " + REBUILD.format(robot=robot)
    library = PlanLibrary(problem, PLANS_DIR)
    assert sorted(e.name for e in library.entries) == sorted(Entry.load(p).name for p in files)
    weight = problem.robot.mass * np.linalg.norm(GRAVITY)
    standing = standing_state(problem)
    per_foot = len(problem.feet_index["left"])
    for entry in library.entries:
        X = problem.unpack(entry.w).X
        np.testing.assert_array_equal(X[0], entry.chi)
        forces = problem.X.get_np(X, "f")                         # (N + 1, 3, n_c)
        assert abs(forces[0, 2].sum() - weight) < 0.02 * weight, entry.name
        # the standing posture, moved under the entry's centroid: joints and forces as at rest
        np.testing.assert_allclose(problem.X.get_np(entry.chi, "s"), problem.X.get_np(standing, "s"), atol=1e-6)
        threshold = point_load_threshold(problem.robot.mass, per_foot)
        unloaded = [foot for foot, idx in problem.feet_index.items()
                    if np.any(forces[:, 2, idx].max(axis=1) < threshold)]
        assert unloaded, f"{entry.name}: no foot leaves the ground in the shipped first plan"


def test_the_fingerprint_changes_with_the_problem_and_not_with_the_solver(icub, icub_settings, icub_symbolic):
    # the whole-horizon CasADi graph, two knots: nothing to compile
    small = icub_settings.replace(**{"horizon.knots": 2, "solver.derivatives": "casadi"})
    base = problem_fingerprint(DCCProblem(icub, small, icub_symbolic))
    for change in ({"weights.swing": 2 * small.weights.swing}, {"contact.friction_coefficient": 0.5},
                   {"limits.max_joint_velocity": 1.5}, {"horizon.dt": 0.05}):
        other = problem_fingerprint(DCCProblem(icub, small.replace(**change), icub_symbolic))
        assert other != base, f"{change} left the fingerprint unchanged"
    same = small.replace(**{"solver.tolerance": 1e-6, "solver.warm_start_mu": 1e-2, "walk.max_cycles": 3})
    assert problem_fingerprint(DCCProblem(icub, same, icub_symbolic)) == base


def test_a_state_far_from_standing_or_another_heading_finds_no_plan(icub_problem):
    library = PlanLibrary(icub_problem, PLANS_DIR)
    planner = RecedingHorizonPlanner(icub_problem)
    goal = Goal(1.0, 0.0, 0.0)
    crouched = standing_state(icub_problem)
    s = icub_problem.X.slices["s"]
    crouched[s] += 0.2
    turned = standing_state(icub_problem, yaw=0.5)
    for chi in (crouched, turned):
        assert library.match(chi, planner.references(chi, goal), planner.centroid(chi)) is None


def test_the_first_plan_from_a_shipped_plan_converges_balances_and_steps(icub_problem):
    """From standing 0.4 m aside of where the shipped plans were solved, goal 1 m ahead: the first
    solve starts from the shipped plan moved under the robot, and its plan is physics."""
    P = icub_problem
    planner = RecedingHorizonPlanner(P)
    chi = standing_state(P, xy=(0.4, -0.2))
    c = planner.centroid(chi)
    sol = planner.plan(chi, Goal(c[0] + 1.0, c[1], 0.0))
    assert sol.success, sol.report.attempts
    assert sol.report.attempts[0] == "library ahead: Solve_Succeeded"
    # a warm solve: tens of iterations at most, where the cold start's continuation takes hundreds
    # (an entry's own count is its build's, which from an earlier entry is a few)
    assert sol.iterations < 30, "a warm solve, not a cold start's continuation"
    # the initial state's forces balance gravity (39 at rest), and the plan's checks hold at every knot
    f0 = P.X.get_np(sol.X[0], "f")
    assert f0.sum(axis=1) == pytest.approx(-P.robot.mass * GRAVITY, abs=1e-6 * P.robot.mass * 9.81)
    check = planner.check(sol)
    assert check.max_complementarity_residual <= 1e-3
    assert check.max_com_consistency_error <= 1e-4
    assert check.max_friction_violation <= 1e-6
    assert check.max_loaded_slip_speed <= 0.01
    # it steps: a foot leaves the ground unloaded within the horizon, and the plan moves towards the goal
    heights = P.points(sol.X)[:, 2, :]
    forces = np.stack([P.X.get_np(x, "f")[2] for x in sol.X])
    lifted = heights > 0.01
    assert lifted.any(), "no contact point leaves the ground"
    assert np.all(forces[lifted] <= 1.0), "a point carries force off the ground"
    assert P.X.get_np(sol.X[-1], "com")[0] > P.X.get_np(sol.X[0], "com")[0] + 0.02


@pytest.mark.parametrize("goal_offset, direction", [((0.0, 0.5), "left"), ((-0.6, 0.0), "back"),
                                                     ((0.4, -0.4), "ahead-right")])
def test_the_mode_search_seed_is_the_plan_of_the_goal_direction_moved_under_the_robot(icub_problem, goal_offset,
                                                                                       direction):
    """The mode search's library seed (plan_library.nearest_direction): whatever the stance, the entry
    whose direction of travel is the goal's, with its first knot's feet under the robot's centroid."""
    P = icub_problem
    library = PlanLibrary(P, PLANS_DIR)
    planner = RecedingHorizonPlanner(P)
    chi = standing_state(P, xy=(0.7, 0.3))
    s = P.X.slices["s"]
    chi[s] += 0.1         # a posture no entry matches: the seed is chosen by direction alone
    c = planner.centroid(chi)
    assert library.match(chi, planner.references(chi, Goal(c[0] + 1.0, c[1], 0.0)), c) is None
    refs = planner.references(chi, Goal(c[0] + goal_offset[0], c[1] + goal_offset[1], 0.0))
    entry, guess = library.nearest_direction(refs, c)
    assert entry.name == direction
    first = P.points(guess.X[0])[:2].mean(axis=1)
    assert first == pytest.approx(c, abs=1e-9)


@pytest.mark.parametrize("direction, image_name", [("left", "right"), ("ahead", "ahead mirrored"),
                                                     ("ahead-left", "ahead-left mirrored")])
def test_the_mode_search_second_seed_is_the_goal_direction_plan_reflected(icub_problem, direction, image_name):
    """The seed after the goal direction's (plan_library.lateral_image): its mirror image across the
    heading, a plan of the same problem in which the other foot steps first, under the centroid: the
    shipped entry of the mirrored direction (solved from the reflection), or the reflection itself
    where that entry steps the same foot first (the shipped ahead-right plan is a cold start's)."""
    P = icub_problem
    library = PlanLibrary(P, PLANS_DIR)
    c = np.array([0.7, 0.3])
    entry = next(e for e in library.entries if e.name == direction)
    image, guess = library.lateral_image(entry, c)
    assert image.name == image_name
    assert P.points(guess.X[0])[:2].mean(axis=1) == pytest.approx(c, abs=1e-9)
    X = P.unpack(entry.w).X
    threshold = 0.05 * P.robot.mass * 9.81

    def first_unloaded(states):       # the foot whose load first falls below 5 % of the weight
        knots = {foot: np.flatnonzero([P.X.get_np(x, "f")[2, idx].sum() < threshold for x in states])
                 for foot, idx in P.feet_index.items()}
        return min((k[0], foot) for foot, k in knots.items() if k.size)[1]

    assert first_unloaded(guess.X) != first_unloaded(X)
    # the CoM's path is the entry's reflected, moved under the centroid (the shipped image is the solve
    # from the reflection: 2.1 mm from it at most, measured)
    com, com_image = P.X.get_np(X, "com"), P.X.get_np(guess.X, "com")
    d = c - M[:2, :2] @ entry.centroid
    assert com_image[:, :2] == pytest.approx((com[:, :2] * [1.0, -1.0]) + d, abs=5e-3)
