"""The inner whole-body QP controller (sim/whole_body_qp.py) holding the robot standing in MuJoCo
(sim/physics_model.py), 5 s of simulated time at 1 kHz, with the standing reference."""

import mujoco
import numpy as np
import pytest

from dcc_planner_ros.core.model.robot_model import STANDARD_GRAVITY, RobotModel
from dcc_planner_ros.core.settings import load_robot_settings
from dcc_planner_ros.sim.physics_model import PhysicsModel
from dcc_planner_ros.sim.whole_body_qp import WholeBodyQP

ARMATURE = 0.01


@pytest.mark.parametrize("name", ["icub", "talos"])
def test_the_controller_holds_the_robot_standing_with_the_forces_balancing_its_weight(name):
    """No base drift above 1 cm; in the last second the simulated ground forces on the soles carry
    the weight within 1 % at every step, each foot the share the QP gave it (within 1 % of m|g|);
    every QP solved."""
    robot = RobotModel(load_robot_settings(name).robot)
    sim = PhysicsModel(robot, armature=ARMATURE)
    wbc = WholeBodyQP(robot, armature=ARMATURE)
    q0 = robot.standing_configuration()
    sim.set_state(q0)
    ref = wbc.standing_reference(q0)
    weight = robot.mass * STANDARD_GRAVITY
    steps = int(round(5.0 / sim.model.opt.timestep))
    drift = 0.0
    for k in range(steps):
        q, v = sim.state()
        tau, f = wbc.torques(q, v, ref)
        assert wbc.last_status.endswith("PROXQP_SOLVED"), (k, wbc.last_status)
        sim.data.ctrl[:] = tau
        mujoco.mj_step(sim.model, sim.data)
        drift = max(drift, float(np.linalg.norm(sim.state()[0][:3] - q0[:3])))
        if k >= steps - int(round(1.0 / sim.model.opt.timestep)):
            F = sim.sole_contact_forces()
            assert abs(F["left"][2] + F["right"][2] - weight) < 0.01 * weight
            for foot, idx in wbc.feet_index.items():
                assert abs(F[foot][2] - f[2, idx].sum()) < 0.01 * weight
    assert drift < 0.01
