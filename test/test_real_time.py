"""A robot that does not wait for its planner (core.real_time, walk --real-time): while a cycle
solves, the robot goes on with the plan it has, for the solve's wall time; the new plan is taken up
at its knot of then; a plan used up leaves the robot holding still, and that time is reported."""

import json

import numpy as np
import pytest

from dcc_planner_ros.apps.walk import executed_state, run_walk
from dcc_planner_ros.core.problem.ocp import DCCProblem
from dcc_planner_ros.core.planning.plan_data import PlanData
from dcc_planner_ros.core.planning.planner_state import standing_state
from dcc_planner_ros.core.planning.real_time import PlanFollower, RealTimeRecord, knots_spanned
from dcc_planner_ros.core.planning.references import Goal
from dcc_planner_ros.core.model.robot_model import STANDARD_GRAVITY


def straight_plan(n_joints: int, knots: int, dt: float, speed: float, forces: np.ndarray) -> PlanData:
    """References of a base moving ahead at `speed` with joint 0 turning at 0.1 rad/s, forces ramping."""
    K = knots + 1
    t = np.arange(K) * dt
    return PlanData(stamp_ns=0, frame_id="world", t=t, joint_names=[f"j{i}" for i in range(n_joints)],
                    joint_positions=np.zeros((K, n_joints)),
                    joint_velocities=np.tile(np.r_[0.1, np.zeros(n_joints - 1)], (K, 1)),
                    contact_names=["c0"], contact_positions=np.zeros((K, 1, 3)),
                    contact_velocities=np.zeros((K, 1, 3)), contact_forces=forces, com=np.zeros((K, 3)),
                    base_positions=np.zeros((K, 3)), base_quaternions=np.tile([1.0, 0, 0, 0], (K, 1)),
                    base_linear_velocities=np.tile([speed, 0.0, 0.0], (K, 1)),
                    base_angular_velocities=np.zeros((K, 3)))


def test_knots_spanned_round_up_to_the_next_knot_and_never_under_the_planning_period():
    assert knots_spanned(0.01, 0.1, 2) == 2
    assert knots_spanned(0.2, 0.1, 2) == 2
    assert knots_spanned(0.2001, 0.1, 2) == 3
    assert knots_spanned(4.66, 0.1, 2) == 47


def test_the_follower_moves_on_the_plan_from_its_knot_of_now_and_holds_still_past_its_horizon():
    dt, N = 0.1, 20
    forces = np.zeros((N + 1, 1, 3))
    forces[:, 0, 2] = np.linspace(100.0, 300.0, N + 1)
    robot = PlanFollower(np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), dt)
    assert robot.advance(3) == 3 and np.allclose(robot.kinematic.p_B, 0.0)    # no plan yet: still
    plan = straight_plan(3, N, dt, 0.5, forces)
    robot.take_up(plan, t0=robot.t - 0.5)          # planned 0.5 s ago: its knot 5 is now
    assert robot.knot() == 5
    assert robot.forces()[2, 0] == pytest.approx(150.0)
    assert robot.advance(10) == 0
    assert robot.kinematic.p_B[0] == pytest.approx(0.5 * 10 * dt)              # (41), 1 s of 0.5 m/s
    assert robot.kinematic.s[0] == pytest.approx(0.1 * 10 * dt)                # (43)
    joints, base = robot.samples(123)
    assert base.linear_velocity[0] == 0.5 and joints.velocities[0] == 0.1 and joints.stamp_ns == 123
    # five intervals left of the horizon, then the last knot held: still, its forces kept
    assert robot.advance(8) == 3
    assert robot.kinematic.p_B[0] == pytest.approx(0.5 * 15 * dt)
    assert robot.knot() is None and robot.forces()[2, 0] == pytest.approx(300.0)
    joints, base = robot.samples(0)
    assert np.all(base.linear_velocity == 0.0) and np.all(joints.velocities == 0.0)


def test_the_record_reports_the_interfaces_figures():
    rec = RealTimeRecord()
    for wall, age, t in ((0.05, 0.2, 0.2), (0.31, 0.4, 0.6), (2.55, 2.6, 3.2)):
        rec.add(wall, age, t)
    rec.without_plan_s = 0.8
    s = rec.summary()
    assert s["plan_age_s"]["median"] == pytest.approx(0.4) and s["plan_age_s"]["max"] == pytest.approx(2.6)
    assert s["publish_interval_s"]["median"] == pytest.approx((0.4 + 2.6) / 2)
    assert s["time_without_plan_s"] == 0.8 and s["wall_time_to_goal_s"] is None


@pytest.fixture(scope="module")
def problem(icub, icub_settings, icub_symbolic):
    return DCCProblem(icub, icub_settings, icub_symbolic)


def test_a_walk_in_wall_clock_time_follows_the_plan_it_has_while_the_next_is_solved(problem, icub_settings,
                                                                                    tmp_path):
    """Two cycles from standing: the robot stands while the first plan (from a shipped plan) is
    solved, follows it while the second cycle solves, and holds its last knot once it is used up. Every figure in summary.json is
    the record's: plan ages are the cycles' wall times rounded up to a knot, the walk's time their
    sum, and the time without plan the knots past the first plan's horizon."""
    settings = icub_settings.replace(**{"walk.max_cycles": 2})
    summary, rec = run_walk(settings, Goal(1.0, 0.0, 0.0), out=tmp_path, progress=lambda s: None,
                            problem=problem, real_time=True)
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert doc["real_time"] is True and doc["cycles"] == 2 and all(rec.success)
    dt, N, period = problem.dt, problem.N, settings.walk.advance_knots
    knots = [knots_spanned(w, dt, period) for w in rec.solve_time_s]
    assert doc["plan_age_s"]["max"] == pytest.approx(max(knots) * dt)
    assert doc["plan_age_s"]["median"] == pytest.approx(np.median(knots) * dt)
    assert doc["publish_interval_s"]["median"] == pytest.approx(knots[1] * dt)
    assert doc["sim_time_s"] == pytest.approx(sum(knots) * dt)
    assert len(rec.states) == sum(knots) + 1
    # the first cycle the robot stood, so the first plan is taken up from its first knot: the
    # robot then moves as the plan does (41)-(43) while the second cycle solves, until it is used up
    first, start = rec.plans[0], knots[0]
    X = problem.X
    assert np.allclose(rec.states[start], rec.states[0])
    for k in range(min(knots[1], N) + 1):
        chi = rec.states[start + k]
        assert np.allclose(X.get_np(chi, "s"), X.get_np(first[k], "s"), atol=1e-9), k
        # the base follows the twist (36) of the plan's quaternion rate, which is tangent to the
        # quaternion only to the solver's tolerance: the same pose to 1e-4
        for name in ("p_B", "rho"):
            assert np.allclose(X.get_np(chi, name), X.get_np(first[k], name), atol=1e-4), (k, name)
    assert doc["time_without_plan_s"] == pytest.approx(max(0, knots[1] - N) * dt)
    # what the robot executed is physics: the forces it was commanded carry its weight at the start,
    # its loaded points did not slide nor carry force off the ground
    weight = problem.robot.mass * STANDARD_GRAVITY
    assert X.get_np(rec.states[0], "f")[2].sum() == pytest.approx(weight, rel=1e-6)
    assert doc["executed"]["max_loaded_slip_speed_m_s"] <= 0.01
    assert doc["executed"]["max_contact_product_N_m"] <= 0.02
    assert doc["reached"] is False and doc["wall_time_to_goal_s"] is None


def test_the_executed_state_is_the_robots_own_kinematics(problem):
    """The CoM and contact points of an executed state are the forward kinematics of the robot's
    configuration (44)-(45), its momentum CMM nu (46) of the velocities it executes."""
    chi = standing_state(problem)
    X = problem.X
    robot = PlanFollower(X.get_np(chi, "p_B"), X.get_np(chi, "rho"), X.get_np(chi, "s"), problem.dt)
    state = executed_state(problem, robot)
    assert np.allclose(X.get_np(state, "com"), X.get_np(chi, "com"), atol=1e-12)
    assert np.allclose(problem.points(state), problem.points(chi), atol=1e-12)
    assert np.allclose(X.get_np(state, "h"), 0.0)
