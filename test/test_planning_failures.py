"""Failed solves (real Ipopt): the previous plan shifted by the time elapsed, then after
node.max_consecutive_failures the safe standing reference; never a non-finite value."""

import numpy as np
import pytest

from dcc_planner_ros.core.planning.planning_core import PlanningCore
from dcc_planner_ros.core.planning.references import Goal
from msg_conversion.state import BaseSample, JointSample

SEC = 1_000_000_000


def _samples(robot, stamp, omega=(0.0, 0.0, 0.0)):
    p_B, rho, s = robot.planner_state(robot.standing_configuration())
    return (JointSample(np.array(s), np.zeros(robot.n_joints), stamp),
            BaseSample(np.array(p_B), np.array(rho), np.zeros(3), np.array(omega, float), "world", "root_link", stamp))


def _finite(plan):
    return all(np.isfinite(getattr(plan, k)).all() for k in (
        "joint_positions", "joint_velocities", "contact_positions", "contact_velocities", "contact_forces", "com",
        "base_positions", "base_quaternions", "base_linear_velocities", "base_angular_velocities"))


def test_failed_solves_fall_back_to_the_shifted_plan_then_to_standing(icub_settings):
    settings = icub_settings.replace(**{"solver.warm_max_cpu_time": 4.0, "node.max_consecutive_failures": 3})
    core = PlanningCore(settings)
    robot, m_g = core.problem.robot, core.problem.robot.mass * 9.81
    goal = Goal(1.0, 0.0, 0.0)
    first = core.cycle(*_samples(robot, SEC), goal, SEC)
    assert first.info["mode"] == "planning" and first.info["success"] and _finite(first.plan)
    # a base spinning at 20 rad/s: angular momentum far beyond M_hw (eq. 56), no feasible plan
    modes = []
    for k in (1, 2, 3):
        stamp = SEC + k * 200_000_000
        r = core.cycle(*_samples(robot, stamp, omega=(0, 0, 20.0)), goal, stamp)
        modes.append(r.info["mode"])
        assert not r.info["success"] and r.info["consecutive_failures"] == k and r.info["status"]
        assert _finite(r.plan) and r.plan.stamp_ns == stamp
        if k < 3:   # the warm start shifted by the knots since the converged plan, each cycle's counted once
            assert core.planner.knots_since == 2 * k
        if r.info["mode"] == "previous-plan":
            # the last converged plan, shifted by the knots elapsed since it was made
            assert np.allclose(r.plan.joint_positions, np.concatenate(
                [first.plan.joint_positions[2 * k:], np.repeat(first.plan.joint_positions[-1:], 2 * k, axis=0)]))
    assert modes == ["previous-plan", "previous-plan", "standing"]
    standing = r.plan
    assert np.abs(standing.joint_velocities).max() == 0.0 and np.abs(standing.base_linear_velocities).max() == 0.0
    f = standing.contact_forces[0]
    assert f[:, 2].sum() == pytest.approx(m_g, rel=1e-9) and np.abs(f[:, :2].sum(axis=0)).max() < 1e-9
    assert core.planner.previous is None, "the warm start is reset"
