"""The MuJoCo physics model (sim/physics_model.py) against the planner's Pinocchio model: the same
robot, up to the bound on principal inertias that MuJoCo needs (iCub's right leg has none)."""

import numpy as np
import pinocchio as pin
import pytest

from dcc_planner_ros.core.model.robot_model import RobotModel
from dcc_planner_ros.core.settings import load_robot_settings
from dcc_planner_ros.sim.physics_model import MIN_INERTIA, PhysicsModel, bounded_inertias


@pytest.fixture(scope="module", params=["icub", "talos"])
def robot(request):
    return RobotModel(load_robot_settings(request.param, None).robot)


def random_states(model, n, seed=0):
    rng = np.random.default_rng(seed)
    lo = np.maximum(model.lowerPositionLimit, -3.0)
    hi = np.minimum(model.upperPositionLimit, 3.0)
    for _ in range(n):
        yield pin.randomConfiguration(model, lo, hi), rng.normal(size=model.nv)


def test_mass_com_and_centroidal_momentum_matrix_match_pinocchio(robot):
    """Total mass and CoM exactly; the CMM (h = A_G(q) v, every column, MuJoCo's from its bodies'
    velocities and inertias) equal to Pinocchio's on the model with the same inertia bound, and
    within that bound of the planner's own model."""
    sim = PhysicsModel(robot)
    model = robot.model
    bounded = bounded_inertias(model)
    data, data_b = model.createData(), bounded.createData()
    assert sim.total_mass() == pytest.approx(robot.mass, rel=1e-14)
    for q, v in random_states(model, 20):
        sim.set_state(q, v)
        assert np.abs(sim.com() - pin.centerOfMass(model, data, q)).max() < 1e-12
        A = pin.computeCentroidalMap(model, data, q).copy()
        A_b = pin.computeCentroidalMap(bounded, data_b, q)
        A_sim = np.zeros_like(A)
        for j in range(model.nv):
            e = np.zeros(model.nv)
            e[j] = 1.0
            sim.set_state(q, e)
            A_sim[:, j] = sim.centroidal_momentum()
        assert np.abs(A_sim - A_b).max() < 1e-11
        assert np.abs(A_sim[:3] - A[:3]).max() < 1e-11           # linear momentum: masses only
        bounded_bodies = sum(not np.allclose(bounded.inertias[i].inertia, model.inertias[i].inertia)
                             for i in range(1, model.njoints))
        assert np.abs(A_sim[3:] - A[3:]).max() <= 2 * bounded_bodies * MIN_INERTIA + 1e-11
        sim.set_state(q, v)
        q2, v2 = sim.state()
        assert np.abs(q2 - q).max() < 1e-14 and np.abs(v2 - v).max() < 1e-14


def test_the_sole_boxes_bottom_corners_are_the_planner_contact_points(robot):
    """Standing, each sole box's bottom corners are the planner's contact points (44), on the
    ground; 1 mm lower, MuJoCo's contacts are those 8 corners, 1 mm deep."""
    sim = PhysicsModel(robot)
    q = robot.standing_configuration()
    sim.set_state(q)
    points = robot.contact_positions(q)
    corners = sim.sole_corners()
    for foot, idx in (("left", [0, 1, 2, 3]), ("right", [4, 5, 6, 7])):
        assert np.abs(corners[foot] - points[idx]).max() < 1e-12
    q[2] -= 0.001
    sim.set_state(q)
    assert sim.data.ncon == 8
    assert all(abs(sim.data.contact[i].dist + 0.001) < 1e-9 for i in range(8))
    contacts = np.array([sim.data.contact[i].pos for i in range(8)])
    lowered = points - [0.0, 0.0, 0.001]
    assert all(np.abs(lowered - c).max(axis=1).min() < 1e-3 for c in contacts)
