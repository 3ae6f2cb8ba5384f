"""The receding-horizon core: references towards the goal, the kinematic robot, the walk summary."""

import json

import numpy as np
import pytest

from dcc_planner_ros.apps.walk import (WalkLogError, WalkRobot, both_feet_down, run_walk, state_from_walk_log,
                                       walk_touchdowns)
from dcc_planner_ros.core.model.contact_state import foot_down, touchdowns
from dcc_planner_ros.core.problem.ocp import DCCProblem
from dcc_planner_ros.core.planning.planner_state import standing_state
from dcc_planner_ros.core.planning.references import Goal, wrap_angle
from dcc_planner_ros.core.planning.receding_horizon import RecedingHorizonPlanner


@pytest.fixture(scope="module")
def problem(icub, icub_settings, icub_symbolic):
    return DCCProblem(icub, icub_settings, icub_symbolic)


def test_target_moves_a_bounded_step_towards_the_goal(problem, icub_settings):
    planner = RecedingHorizonPlanner(problem)
    chi = standing_state(problem)
    c = planner.centroid(chi)
    step = icub_settings.targets.target_step
    for goal in (Goal(1.0, 0.0, 0.0), Goal(0.0, 0.5, 0.0), Goal(-2.0, 3.0, 1.0)):
        refs = planner.references(chi, goal)
        d = np.array([goal.x, goal.y]) - c
        assert np.linalg.norm(refs.centroid_target - c) == pytest.approx(step)
        assert np.cross(np.append(refs.centroid_target - c, 0), np.append(d, 0))[2] == pytest.approx(0, abs=1e-12)
        assert np.linalg.norm(refs.com_velocity) == pytest.approx(icub_settings.targets.com_speed)
        # the yaw target a bounded step from the feet's yaw (0 standing) towards the goal yaw
        assert refs.foot_yaw == pytest.approx(np.clip(goal.yaw, -icub_settings.targets.yaw_step,
                                                      icub_settings.targets.yaw_step), abs=1e-9)
        R = refs.frame_rotation
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
    # a goal inside the support: the target is the goal itself and the robot is asked to stand
    near = Goal(c[0] + 0.01, c[1], 0.0)
    refs = planner.references(chi, near)
    assert np.allclose(refs.centroid_target, [near.x, near.y])
    assert np.linalg.norm(refs.com_velocity) < 0.1 * icub_settings.targets.com_speed


@pytest.mark.parametrize("axes", ["travel", "heading"])
def test_the_com_velocity_axes_follow_the_travel_or_the_heading(icub, icub_settings, icub_symbolic, axes):
    """(58)'s W_v axes: along the direction to the goal, or along the feet's yaw target; the first
    plan's are the direction of travel's either way (the shipped first plans were solved so)."""
    settings = icub_settings.replace(**{"targets.com_velocity_axes": axes})
    planner = RecedingHorizonPlanner(DCCProblem(icub, settings, icub_symbolic))
    chi = standing_state(planner.problem)
    goal = Goal(0.0, 0.3, 0.5)          # to the left, turning
    refs = planner.references(chi, goal)
    c = planner.centroid(chi)
    travel = np.arctan2(goal.y - c[1], goal.x - c[0])
    assert refs.travel_yaw == pytest.approx(travel if axes == "travel" else refs.foot_yaw, abs=1e-12)
    assert refs.foot_yaw == pytest.approx(settings.targets.yaw_step, abs=1e-6)
    first = planner.references(chi, goal, first=True)
    assert first.travel_yaw == pytest.approx(travel, abs=1e-12)
    # the first plan keeps the feet's yaw, and the chest frame's at standing
    assert first.foot_yaw == planner.reference_policy.feet_yaw(chi)
    assert np.allclose(first.frame_rotation, planner.reference_policy.frame_standing, atol=1e-9)
    # the desired velocity points at the goal whatever the axes it is weighted in
    v = refs.com_velocity
    assert np.arctan2(v[1], v[0]) == pytest.approx(travel, abs=1e-12)


def test_with_foot_yaw_from_other_each_foots_heading_target_is_a_step_ahead_of_the_other_foot(
        problem, icub_symbolic):
    """targets.foot_yaw_from: other. With the left foot turned 0.3 rad towards a goal yaw of 1.57, the
    right foot's (61) target is a step past the left foot's heading and the left's a step past the
    right's; the foot nearer the goal than a step is asked for the goal yaw; the chest frame's (62)
    target is the mean's still. The residual of (61) is zero with each sole at its own target, and the
    mirror image swaps the feet's targets and negates them."""
    from dcc_planner_ros.core.problem import costs
    from dcc_planner_ros.core.planning.mirror import Mirror
    # the references read the planner's settings only: one problem serves both options
    planner, mean = RecedingHorizonPlanner(problem), RecedingHorizonPlanner(problem)
    planner.reference_policy.settings = settings = planner.settings.replace(**{"targets.foot_yaw_from": "other"})
    mean.reference_policy.settings = mean.settings.replace(**{"targets.foot_yaw_from": "mean"})
    X = problem.X
    chi = standing_state(problem)
    s = X.get_np(chi, "s").copy()
    s[settings.robot.joints.index("l_hip_yaw")] += 0.3
    X.set_np(chi, "s", s)
    left, right = planner.reference_policy.foot_yaws(chi)
    assert left - right == pytest.approx(0.3, abs=0.05)
    step = settings.targets.yaw_step
    refs = planner.references(chi, Goal(0.0, 0.0, 1.57))
    assert refs.yaws() == pytest.approx((right + step, left + step), abs=1e-9)
    mean_yaw = planner.reference_policy.feet_yaw(chi) + step
    assert np.allclose(refs.frame_rotation @ planner.reference_policy.frame_standing.T,
                       [[np.cos(mean_yaw), -np.sin(mean_yaw), 0], [np.sin(mean_yaw), np.cos(mean_yaw), 0], [0, 0, 1]],
                       atol=1e-9)
    near = planner.references(chi, Goal(0.0, 0.0, left + 0.05))
    assert near.yaws() == pytest.approx((right + step, left + 0.05), abs=1e-9)
    feet = icub_symbolic.feet(X.get_np(chi, "p_B"), X.get_np(chi, "rho"), s)
    R_left, R_right = np.asarray(feet[1]), np.asarray(feet[3])
    own = costs.foot_yaw_residual(R_left, R_right, [np.cos(left), np.sin(left)], [np.cos(right), np.sin(right)])
    shared = costs.foot_yaw_residual(R_left, R_right, [np.cos(left), np.sin(left)])
    # the turned sole's y axis tilts out of the ground's plane by a milliradian (hip pitch 0.3 rad)
    assert np.abs(np.asarray(own)).max() < 2e-3 and np.abs(np.asarray(shared)).max() > 0.25
    image = Mirror(problem).references(refs)
    assert image.yaws() == pytest.approx((-(left + step), -(right + step)), abs=1e-12)
    # with foot_yaw_from: mean, the mean's target for both feet
    shared = mean.references(chi, Goal(0.0, 0.0, 1.57))
    assert shared.foot_yaw_right is None and shared.yaws() == pytest.approx((mean_yaw, mean_yaw), abs=1e-9)


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_the_capture_point_leads_by_the_asked_velocity_in_the_headings_com_velocity_axes(heading):
    """The last knot's capture point leads the CoP by x'*/omega along the feet's heading, and by (58)'s
    share across it (W_v 0.1 against 10): a walk ahead ends walking on, one to the side nearly at rest."""
    from dcc_planner_ros.core.planning.references import capture_velocity
    e_along, e_across = np.array([np.cos(heading), np.sin(heading)]), np.array([-np.sin(heading), np.cos(heading)])
    v = np.append(0.12 * e_along + 0.05 * e_across, 0.0)
    lead = capture_velocity(1.0, [10.0, 0.1, 1.0], v, heading)
    np.testing.assert_allclose(lead, 0.12 * e_along + 0.0005 * e_across, atol=1e-12)
    np.testing.assert_allclose(capture_velocity(0.5, [10.0, 0.1, 1.0], v, heading), lead / 2, atol=1e-12)


def test_the_shipped_plans_end_at_rest(problem):
    """targets.capture_lead is off in the shipped config: the capture point over the CoP at the last knot."""
    planner = RecedingHorizonPlanner(problem)
    chi = standing_state(problem)
    for first in (True, False):
        refs = planner.references(chi, Goal(2.0, 1.0, 0.0), first=first)
        assert np.linalg.norm(refs.com_velocity) > 0.1
        np.testing.assert_array_equal(refs.capture_velocity, 0.0)


def test_the_settle_costs_fade_in_near_the_goal_position_and_yaw_both(problem):
    """ground_contact and support_centre (the reference 'settle') fade in within settle_distance of
    the goal and within settle_yaw of its yaw, both: a turn in place, at its goal's position from
    the start, is not asked to stand. The horizon-end costs fade in so too, within finish_distance.
    Without targets.settle_stance, which the next test adds."""
    planner = RecedingHorizonPlanner(problem)
    planner.reference_policy.settings = planner.settings.replace(**{"targets.settle_stance": 0.0})
    tgt = problem.settings.targets
    chi = standing_state(problem)
    c = planner.centroid(chi)
    yaw = planner.reference_policy.feet_yaw(chi)
    assert planner.references(chi, Goal(c[0], c[1], yaw)).settle == pytest.approx(1.0)
    assert planner.references(chi, Goal(c[0], c[1], yaw + 1.57)).settle == 0.0
    assert planner.references(chi, Goal(c[0] + 1.0, c[1], yaw)).settle == 0.0
    half = planner.references(chi, Goal(c[0] + tgt.settle_distance / 4, c[1], yaw + tgt.settle_yaw / 2))
    assert half.settle == pytest.approx(0.5, abs=1e-9)
    # the horizon-end costs (the reference 'finish': weights.terminal_com, terminal_support) likewise,
    # within finish_distance of the goal and settle_yaw of its yaw, whatever the stance
    assert planner.references(chi, Goal(c[0], c[1], yaw)).finish == pytest.approx(1.0)
    assert planner.references(chi, Goal(c[0] + tgt.finish_distance / 2, c[1], yaw)).finish == pytest.approx(0.5)
    assert planner.references(chi, Goal(c[0], c[1] - 2 * tgt.finish_distance, yaw)).finish == 0.0
    assert planner.references(chi, Goal(c[0], c[1], yaw + tgt.settle_yaw / 4)).finish == pytest.approx(0.75, abs=1e-6)


def test_the_settle_costs_wait_for_the_feet_to_come_to_their_places_at_the_goal(problem, icub_settings):
    """With targets.settle_stance, settle fades in only as the foot farther from its place in the
    standing stance at the goal (the goal's position and yaw) comes within it: a stance wider than
    standing near the goal still has its last step to take."""
    planner = RecedingHorizonPlanner(problem)
    assert planner.settings.targets.settle_stance == pytest.approx(0.1)     # the shipped config's
    chi = standing_state(planner.problem)
    c = planner.centroid(chi)
    assert planner.reference_policy.stance_error(chi, Goal(c[0], c[1], 0.0)) == pytest.approx(0.0, abs=1e-9)
    assert planner.references(chi, Goal(c[0], c[1], 0.0)).settle == pytest.approx(1.0)
    # both feet 0.05 m from their places: half of settle_stance, and more than the centroid's share
    aside = Goal(c[0], c[1] + 0.05, 0.0)
    assert planner.reference_policy.stance_error(chi, aside) == pytest.approx(0.05, abs=1e-9)
    assert planner.references(chi, aside).settle == pytest.approx(0.5, abs=1e-9)
    # the goal's yaw turns the places about the goal: each foot's is its distance from the centroid
    # times 2 sin(yaw / 2) away
    feet = planner.problem.points(chi)[:2]
    half_width = max(np.linalg.norm(feet[:, idx].mean(axis=1) - c) for idx in planner.problem.feet_index.values())
    turned = Goal(c[0], c[1], 0.3)
    assert planner.reference_policy.stance_error(chi, turned) == pytest.approx(2 * half_width * np.sin(0.15), rel=1e-6)
    assert planner.references(chi, Goal(c[0], c[1] + 0.2, 0.0)).settle == 0.0
    # without it (0) the stance does not count
    planner.reference_policy.settings = planner.settings.replace(**{"targets.settle_stance": 0.0})
    assert planner.references(chi, aside).settle == pytest.approx(1.0 - 0.05 / icub_settings.targets.settle_distance,
                                                                  abs=1e-9)


def test_goal_errors_at_the_standing_start(problem):
    planner = RecedingHorizonPlanner(problem)
    chi = standing_state(problem)
    c = planner.centroid(chi)
    d, yaw = planner.goal_errors(chi, Goal(c[0] + 1.0, c[1], 0.5))
    assert d == pytest.approx(1.0) and yaw == pytest.approx(0.5, abs=1e-6)
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi)


def test_kinematic_robot_follows_the_plan_consistently_with_its_kinematics(problem, icub):
    """Integrating a solved plan's first intervals gives the plan's state, consistent with the joints."""
    chi = standing_state(problem)
    planner = RecedingHorizonPlanner(problem)
    c = planner.reference_policy.centroid(chi)
    sol = planner.solver.solve(chi, planner.references(chi, Goal(c[0], c[1], 0.0)))
    assert sol.success, sol.status
    new = WalkRobot(problem, chi).follow(sol.U, 2)
    X = problem.X
    assert np.abs(new - sol.X[2]).max() < 1e-3
    q = icub.pin_configuration(X.get_np(new, "p_B"), X.get_np(new, "rho"), X.get_np(new, "s"))
    assert np.abs(problem.points(new).T - icub.contact_positions(q)).max() < 1e-4    # (44)
    assert np.abs(X.get_np(new, "com") - icub.com(q)).max() < 1e-4                   # (45)
    assert np.linalg.norm(X.get_np(new, "rho")) == pytest.approx(1.0)


def test_a_touchdown_is_a_foot_coming_down_after_leaving_the_ground(problem):
    """Standing, the left foot lifted 3 cm and 0.1 m ahead unloaded, then down there with its load;
    unloaded without leaving the ground, it has not touched down."""
    chi = standing_state(problem)
    standing_points, standing_forces = problem.points(chi), problem.X.get_np(chi, "f")
    lifted_points, lifted_forces = standing_points.copy(), standing_forces.copy()
    lifted_forces[:, :4] = 0.0
    lifted_points[2, :4] = 0.03
    lifted_points[0, :4] += 0.1
    landed_points = lifted_points.copy()
    landed_points[2, :4] = 0.0
    P = np.array([standing_points, lifted_points, landed_points])
    F = np.array([standing_forces, lifted_forces, standing_forces])
    threshold = 0.05 * problem.robot.mass * 9.81
    left = problem.feet_index["left"]
    assert both_feet_down(problem, chi)
    assert list(foot_down(P, F, left, threshold)) == [True, False, True]
    tds = touchdowns([0.0, 0.1, 0.2], P, F, problem.feet_index, threshold)
    assert len(tds) == 1 and tds[0]["foot"] == "left" and tds[0]["t"] == 0.2
    assert tds[0]["x"] == pytest.approx(landed_points[0, :4].mean())
    # the same from the planner's states: a standing walk touches nothing down
    assert walk_touchdowns(problem, [0.0, 0.1], [chi, chi]) == []
    # a foot unloaded on the ground and loaded again has not stepped
    unloaded = standing_forces.copy()
    unloaded[:, :4] = 0.0
    P = np.array([standing_points, standing_points, standing_points])
    F = np.array([standing_forces, unloaded, standing_forces])
    assert list(foot_down(P, F, left, threshold)) == [True, False, True]
    assert touchdowns([0.0, 0.1, 0.2], P, F, problem.feet_index, threshold) == []


SUMMARY_FIELDS = ["robot", "complementarity", "goal", "reached", "final_goal_error_m", "final_yaw_error_rad",
                  "sim_time_s", "cycles", "advance_s", "solve_time_s", "real_time_factor", "iterations_median",
                  "iterations_total", "failed_solves", "touchdowns", "max_complementarity_residual",
                  "max_com_consistency_error", "log", "reached_at_s", "longest_stance_without_step_s",
                  "middle_third_speed_m_s", "com_speed_median_m_s"]


def test_walk_writes_summary_and_figure(problem, icub_settings, tmp_path):
    """Two closed-loop cycles: every summary field the walk documents, and the figure."""
    settings = icub_settings.replace(**{"walk.max_cycles": 2, "solver.max_iterations": 1, "solver.plan_library": ""})
    problem = DCCProblem(problem.robot, settings, problem.sym)
    summary, rec = run_walk(settings, Goal(1.0, 0.0, 0.0), out=tmp_path, progress=lambda s: None,
                            problem=problem)
    doc = json.loads((tmp_path / "summary.json").read_text())
    for key in SUMMARY_FIELDS:
        assert key in doc, key
    assert set(doc["solve_time_s"]) == {"median", "p95", "max"}
    assert doc["cycles"] == 2 and doc["advance_s"] == pytest.approx(0.2) and doc["sim_time_s"] == pytest.approx(0.4)
    assert doc["real_time_factor"] == pytest.approx(doc["solve_time_s"]["median"] / 0.2)
    assert (tmp_path / "walk.png").stat().st_size > 20_000
    # the executed states carry the weight: the kinematic robot keeps the plan's forces
    for chi in rec.states:
        assert abs(problem.X.get_np(chi, "f")[2].sum() - problem.robot.mass * 9.81) < 0.1 * problem.robot.mass * 9.81
    # walk.mcap: each cycle's state and every output, read back by rosbags and the indexed mcap reader
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    log = tmp_path / "walk.mcap"
    assert doc["log"] == str(log)
    with AnyReader([log]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        js = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(
            connections=[c for c in reader.connections if c.topic == "joint_states"])]
    assert counts["joint_states"] == counts["odom"] == counts["dcc_planner/joint_trajectory"] == 2
    assert counts["goal_pose"] == 1
    assert np.allclose(js[1].position, problem.X.get_np(rec.states[1], "s"))
    with open(log, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == sum(counts.values())
    # the state read back from the log, as the node would estimate it from those messages, is the
    # walk's own: the robot held its standing state (both cold solves stopped after one iteration), so
    # its logged velocities are zero and h = CMM nu = 0 (eq. 46), and its forces carry the weight
    assert not any(rec.success)
    chi1, cycle = state_from_walk_log(problem, log, None)
    assert cycle == 1
    for name in ("p_B", "rho", "s", "p", "com", "h", "f"):
        if name not in problem.X.slices:     # contact points of the joints (contact.points: kinematic)
            continue
        assert np.allclose(problem.X.get_np(chi1, name), problem.X.get_np(rec.states[1], name), atol=1e-9), name
    assert problem.X.get_np(chi1, "f")[2].sum() == pytest.approx(problem.robot.mass * 9.81, rel=1e-6)
    with pytest.raises(WalkLogError, match="no cycle 2"):
        state_from_walk_log(problem, log, 2)


def test_a_walk_stopped_with_ctrl_c_keeps_the_cycles_it_walked(problem, icub_settings, tmp_path):
    """Ctrl-C in the third cycle: the two cycles before it are summarised, plotted and logged (a
    real MCAP file, read back by rosbags), the one under way is dropped."""
    from rosbags.highlevel import AnyReader
    settings = icub_settings.replace(**{"walk.max_cycles": 5, "solver.max_iterations": 1, "solver.plan_library": ""})
    problem = DCCProblem(problem.robot, settings, problem.sym)
    lines = []

    def progress(line):
        lines.append(line)
        if len(lines) == 3:
            raise KeyboardInterrupt

    summary, rec = run_walk(settings, Goal(1.0, 0.0, 0.0), out=tmp_path, progress=progress, problem=problem)
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert doc["interrupted"] and not doc["reached"]
    assert doc["cycles"] == 2 and doc["sim_time_s"] == pytest.approx(0.4)
    assert len(rec.states) == len(rec.t) == 3 and len(rec.distance) == len(rec.iterations) == 2
    assert "interrupted after 2 cycles (0.4 s)" in lines[-1]
    assert (tmp_path / "walk.png").stat().st_size > 20_000
    with AnyReader([tmp_path / "walk.mcap"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["joint_states"] == counts["dcc_planner/joint_trajectory"] == 3     # logged before the Ctrl-C
    # the weight is carried in every state kept
    for chi in rec.states:
        assert problem.X.get_np(chi, "f")[2].sum() == pytest.approx(problem.robot.mass * 9.81, rel=1e-3)


def test_an_unreadable_walk_log_is_named(problem, tmp_path):
    """A file that is no MCAP (a killed writer's, before recover) is a WalkLogError naming the file."""
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\0" * 64)
    with pytest.raises(WalkLogError, match="cut.mcap cannot be read"):
        state_from_walk_log(problem, bad, 0)


def test_after_a_failed_solve_the_log_holds_the_plan_the_robot_follows(problem, icub_settings, tmp_path):
    """The cold plan converges; the next two solves are stopped by a 0.01 s budget, so the robot goes
    on with the cold plan. The log's state is the robot's, read back as the node would read it."""
    settings = icub_settings.replace(**{"walk.max_cycles": 3, "solver.warm_max_cpu_time": 0.01,
                                        "solver.recovery": "none"})
    problem = DCCProblem(problem.robot, settings, problem.sym)
    summary, rec = run_walk(settings, Goal(1.0, 0.0, 0.0), out=tmp_path, progress=lambda s: None, problem=problem)
    assert rec.success == [True, False, False]
    # the summary names each failed cycle with its solves' statuses in turn
    assert [c["cycle"] for c in summary["failed_cycles"]] == [1, 2]
    assert all(c["attempts"] == rec.attempts[c["cycle"]] and c["attempts"] for c in summary["failed_cycles"])
    X = problem.X
    for k in (1, 2):
        chi, _ = state_from_walk_log(problem, tmp_path / "walk.mcap", k)
        for name in ("p_B", "rho", "s"):
            assert np.allclose(X.get_np(chi, name), X.get_np(rec.states[k], name), atol=1e-9), (k, name)
        # the logged velocities are those the robot executes from there: their angular momentum
        # CMM nu is the robot's, to the solver's tolerance on (46) in the plan it follows (it would be
        # the plan's first knot's, 2k knots behind, were the plan logged unshifted)
        assert np.allclose(X.get_np(chi, "h")[3:6], X.get_np(rec.states[k], "h")[3:6], atol=1e-3), \
            (k, X.get_np(chi, "h")[3:6], X.get_np(rec.states[k], "h")[3:6])


def test_a_walk_resumed_from_a_saved_cycle_solves_that_cycle_as_the_walk_did(problem, icub_settings, tmp_path):
    """walk --save-cycles, then --resume: the cycle solved again from its saved start (state, warm
    start, mode-search record) is the walk's own, to the solver's determinism; a saved cycle of
    another problem's size, or one past the walk's last cycle, is refused with a message naming
    both."""
    import pickle

    from dcc_planner_ros.apps.walk import load_cycle
    settings = icub_settings.replace(**{"walk.max_cycles": 2})
    problem = DCCProblem(problem.robot, settings, problem.sym)
    saved = tmp_path / "cycles"
    _, rec = run_walk(settings, Goal(1.0, 0.0, 0.0), progress=lambda s: None, problem=problem, log=False,
                      save_cycles=saved)
    assert sorted(p.name for p in saved.iterdir()) == ["cycle_000.pkl", "cycle_001.pkl"]
    assert all(rec.success)
    summary, again = run_walk(settings, Goal(1.0, 0.0, 0.0), progress=lambda s: None, problem=problem, log=False,
                              resume=saved / "cycle_001.pkl")
    assert summary["start"] == {"saved_cycle": str(saved / "cycle_001.pkl"), "cycle": 1}
    assert summary["cycles"] == 1 and again.t[0] == pytest.approx(rec.t[1])
    assert np.allclose(again.states[0], rec.states[1])
    assert again.iterations == rec.iterations[1:]
    assert np.allclose(again.plans[0], rec.plans[1], atol=1e-9)
    # walk.max_cycles counts from the walk's start: a saved cycle at or past it is refused by name
    with pytest.raises(WalkLogError, match=r"cycle_001.pkl is the start of cycle 1, .* \(1\) .* more than 1"):
        run_walk(settings.replace(**{"walk.max_cycles": 1}), Goal(1.0, 0.0, 0.0), progress=lambda s: None,
                 problem=problem, log=False, resume=saved / "cycle_001.pkl")
    other = pickle.loads((saved / "cycle_001.pkl").read_bytes())
    other["n_w"] += 1
    (tmp_path / "other.pkl").write_bytes(pickle.dumps(other))
    with pytest.raises(WalkLogError, match=f"{problem.n_w + 1} variables; this one has {problem.n_w}"):
        load_cycle(tmp_path / "other.pkl", problem)


def test_walk_gives_up_after_the_configured_failed_cycles_in_a_row(problem, icub_settings):
    """Every solve stopped after one iteration fails: the walk stops after node.max_consecutive_failures,
    the failure policy of the node's loop (planning_core)."""
    settings = icub_settings.replace(**{"walk.max_cycles": 6, "node.max_consecutive_failures": 2,
                                        "solver.max_iterations": 1, "solver.plan_library": ""})
    lines = []
    summary, rec = run_walk(settings, Goal(1.0, 0.0, 0.0), progress=lines.append,
                            problem=DCCProblem(problem.robot, settings, problem.sym), log=False)
    assert summary["cycles"] == 2 and summary["failed_solves"] == 2 and not summary["reached"]
    assert lines[-1] == "giving up: 2 failed cycles in a row"
    assert summary["converged_plans"] == {}
    # no converged plan to follow: the robot held its standing state, the weight on its feet
    assert np.allclose(rec.states[-1], rec.states[0])


def test_the_goal_counts_as_reached_after_settle_cycles_within_tolerance_on_both_feet(icub_settings):
    from dcc_planner_ros.core.planning.goal_monitor import GoalMonitor
    w = icub_settings.walk
    monitor = GoalMonitor(w)
    near, off = 0.5 * w.goal_tolerance, 2 * w.goal_tolerance
    updates = [(near, 0.0, True)] * (w.settle_cycles - 1) + [(near, 0.0, False)]      # a foot in the air
    updates += [(off, 0.0, True), (near, 2 * w.yaw_tolerance, True)]                 # too far, turned
    assert not any(monitor.update(*u) for u in updates)
    assert [monitor.update(near, 0.0, True) for _ in range(w.settle_cycles)][-2:] == [False, True]
    assert monitor.update(off, 0.0, True), "reached stays reached"


def test_the_mode_search_runs_after_the_configured_cycles_without_progress(problem, icub_settings):
    """The stall rule (ModeSearch.stalled): a cycle counts as progress when the distance to the
    goal or the yaw error has fallen by mode_search.progress / progress_yaw from the best so far; after
    stall_cycles cycles without, the search runs, and the count starts again once it has; never at the
    goal."""
    planner = RecedingHorizonPlanner(problem)
    chi = standing_state(problem)
    ms = icub_settings.mode_search
    goal = Goal(0.0, 0.3, 0.0)
    stalled = [planner.mode_search.stalled(chi, goal) for _ in range(ms.stall_cycles + 1)]
    assert stalled == [False] * ms.stall_cycles + [True], "the first call sets the best; then stall_cycles more"
    planner.mode_search.stalled_cycles = 0                      # what a search does
    assert not planner.mode_search.stalled(chi, goal)
    # progress: the robot nearer the goal by more than mode_search.progress
    moved = chi.copy()
    X = problem.X
    for key in ("p_B", "com"):
        v = X.get_np(moved, key).copy()
        v[1] += 2 * ms.progress
        X.set_np(moved, key, v)
    planner.mode_search.stalled_cycles = ms.stall_cycles
    assert not planner.mode_search.stalled(moved, goal) and planner.mode_search.stalled_cycles == 0
    # at the goal itself the walk is not stalled, however long it stands
    at_goal = Goal(*planner.centroid(chi), 0.0)
    planner.reset()
    assert not any(planner.mode_search.stalled(chi, at_goal) for _ in range(2 * ms.stall_cycles))


def test_the_pace_leads_the_horizon_end_target_by_the_coms_lag_behind_the_asked_speed(problem, icub_settings):
    """references.Pace (targets.pace_lead): the lag is |x'*| dt less the CoM's approach to the goal,
    summed over the cycles and kept within [0, pace_lead]; the horizon-end CoM target is put that much
    farther towards the goal, capped there."""
    from dcc_planner_ros.core.planning.references import Pace, ReferencePolicy
    v = icub_settings.targets.com_speed
    off = Pace(icub_settings)
    assert [off.lead(2.0, 0.2), off.lead(2.0, 0.2)] == [0.0, 0.0]            # pace_lead 0: not used
    pace = Pace(icub_settings.replace(**{"targets.pace_lead": 0.1}))
    assert pace.lead(2.0, 0.0) == 0.0                                          # the walk's start
    assert pace.lead(2.0, 0.2) == pytest.approx(v * 0.2)                       # standing still: behind
    assert pace.lead(2.0 - 0.5 * v * 0.2, 0.2) == pytest.approx(1.5 * v * 0.2)  # at half the speed
    assert pace.lead(2.0 - 0.5 * v * 0.2, 0.4) == pytest.approx(0.1)           # within pace_lead
    assert pace.lead(2.0 - 0.5 * v * 0.2 - 0.5, 0.2) == 0.0                    # ahead of the pace: none
    policy = ReferencePolicy(problem)
    chi = standing_state(problem)
    com = problem.X.get_np(chi, "com")[:2]
    goal = Goal(com[0] + 2.0, com[1], 0.0)
    reach = v * problem.N * problem.dt
    plain, led = policy.references(chi, goal), policy.references(chi, goal, lead=0.1)
    assert plain.com_target[0] - com[0] == pytest.approx(reach)
    assert led.com_target[0] - com[0] == pytest.approx(reach + 0.1)
    near = Goal(com[0] + reach + 0.05, com[1], 0.0)
    assert policy.references(chi, near, lead=0.1).com_target[0] == pytest.approx(near.x)   # not past the goal
