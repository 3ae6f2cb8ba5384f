"""The controller's reference from a plan (sim/plan_reference.py) and the touch-down in physics
(sim/closed_loop.SimulatedRobot.touch_down), on the shipped first plan 1 m ahead: a swinging sole's
velocity is the slope of its placement, so that it is fed forward and the foot does not lag; a foot
that the plan puts down before it touches the ground keeps descending, with no force, until the
ground pushes it."""

import numpy as np
import pinocchio as pin
import pytest

from dcc_planner_ros.core.planning.plan_library import PLANS_DIR, PlanLibrary
from dcc_planner_ros.core.planning.plan_output import plan_data
from dcc_planner_ros.core.model.robot_model import STANDARD_GRAVITY
from dcc_planner_ros.sim.closed_loop import LATE_TOUCHDOWN_DEPTH, TOUCH_LOAD, SimulatedRobot


@pytest.fixture(scope="module")
def ahead(icub_problem):
    P = icub_problem
    entry = next(e for e in PlanLibrary(P, PLANS_DIR).entries if e.name == "ahead")
    plan = P.unpack(entry.w)
    X, U = plan.X, plan.U
    return plan_data(P, X, U, 0, "world")


def test_a_swinging_soles_velocity_is_the_slope_of_its_placement(icub_problem, ahead):
    body = SimulatedRobot(icub_problem.robot, icub_problem.dt)
    reference, dt = body.reference, icub_problem.dt
    swings = 0
    for k in range(len(ahead.t) - 1):
        t = (k + 0.5) * dt
        ref = reference.at(ahead, t)
        for foot in ("left", "right"):
            if ref.stance[foot]:
                continue
            swings += 1
            delta = 1e-4
            before, after = reference.at(ahead, t - delta), reference.at(ahead, t + delta)
            a, b = before.foot_placement[foot], after.foot_placement[foot]
            linear = (b.translation - a.translation) / (2 * delta)
            angular = a.rotation @ pin.log3(a.rotation.T @ b.rotation) / (2 * delta)
            v = ref.foot_velocity[foot]
            # the placement is the kinematics of joints on their line, so its slope is nearly constant
            # over the interval: the velocity fed forward is its mean, within a few per cent of its size
            assert np.linalg.norm(v[:3] - linear) < 0.05 * max(np.linalg.norm(linear), 0.01)
            assert np.linalg.norm(v[3:] - angular) < 0.05 * max(np.linalg.norm(angular), 0.1)
    assert swings > 0, "the plan swings no foot"


def test_a_foot_put_down_before_it_touches_keeps_descending_until_the_ground_pushes_it(icub_problem, ahead):
    robot = icub_problem.robot
    body = SimulatedRobot(robot, icub_problem.dt)
    weight = robot.mass * STANDARD_GRAVITY
    feet = body.wbc.feet_index
    none = {foot: np.zeros(3) for foot in feet}
    touching = {"left": np.zeros(3), "right": np.array([0.0, 0.0, weight])}
    k = next(k for k in range(len(ahead.t)) if not body.reference.at(ahead, k * icub_problem.dt).stance["left"])
    t_swing = k * icub_problem.dt
    t_down = next(t for t in np.arange(t_swing, ahead.t[-1], icub_problem.dt)
                  if body.reference.at(ahead, t).stance["left"])
    ref = body.touch_down(body.reference.at(ahead, t_swing), touching)       # the plan lifts the foot
    assert not ref.stance["left"] and not body.contact["left"]
    planned = body.reference.at(ahead, t_down)
    assert planned.stance["left"] and planned.forces[2, feet["left"]].sum() > 0.0
    # down in the plan, but not yet on the ground: still swinging, lower, with no force
    ref = body.touch_down(body.reference.at(ahead, t_down), touching)
    assert not ref.stance["left"] and np.all(ref.forces[:, feet["left"]] == 0.0)
    assert ref.foot_placement["left"].translation[2] == pytest.approx(
        planned.foot_placement["left"].translation[2] - LATE_TOUCHDOWN_DEPTH, abs=1e-12)
    assert ref.foot_velocity["left"][2] < 0.0
    # a touch below TOUCH_LOAD of the weight is not the touch-down; one above it is
    graze = dict(touching, left=np.array([0.0, 0.0, 0.5 * TOUCH_LOAD * weight]))
    assert not body.touch_down(body.reference.at(ahead, t_down), graze).stance["left"]
    pushed = dict(touching, left=np.array([0.0, 0.0, 2.0 * TOUCH_LOAD * weight]))
    ref = body.touch_down(body.reference.at(ahead, t_down), pushed)
    assert ref.stance["left"] and np.array_equal(ref.forces, planned.forces)
    # and it stays down while the plan keeps it there, whatever the force reads
    assert body.touch_down(body.reference.at(ahead, t_down), none).stance["left"]
