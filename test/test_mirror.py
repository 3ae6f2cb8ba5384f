"""The mirror image of a plan in the sagittal plane (core/mirror.py): the reflection of a state is the
robot's reflected kinematics, and the image of a shipped plan is a plan of the same problem."""

import numpy as np
import pytest

from dcc_planner_ros.core.planning.mirror import M, Mirror
from dcc_planner_ros.core.problem.ocp import DCCProblem
from dcc_planner_ros.core.planning.plan_library import PLANS_DIR, PlanLibrary
from dcc_planner_ros.core.planning.planner_state import standing_state, state_from_configuration
from dcc_planner_ros.core.planning.references import Goal
from dcc_planner_ros.core.planning.receding_horizon import RecedingHorizonPlanner
from dcc_planner_ros.core.model.robot_model import RobotModel
from dcc_planner_ros.core.settings import load_robot_settings


@pytest.mark.parametrize("robot", ["icub", "talos"])
def test_the_reflected_state_is_the_reflected_robot(robot):
    """Joints, base and momentum reflected: the CoM and contact points from the reflected joints are the
    reflections of the original's, at a posture far from standing (each joint moved 0.1-0.2 rad). To
    the URDFs' asymmetry: iCub's is a micrometre; TALOS's CoM there is 2.5 mm off its image (its
    masses are not symmetric), so a TALOS image is a guess that the solver corrects, as any."""
    s = load_robot_settings(robot, None).replace(**{"horizon.knots": 2, "solver.derivatives": "casadi"})
    P = DCCProblem(RobotModel(s.robot), s)
    mirror = Mirror(P)
    chi = standing_state(P)
    # standing is its own image, to what the URDFs' asymmetry moves it: TALOS stands with its base 1.6 mm
    # to the side of its feet's centre and its forces 0.25 N apart
    f = P.X.slices["f"]
    image = mirror.state(chi)
    icub = robot == "icub"
    assert np.delete(image, np.r_[f]) == pytest.approx(np.delete(chi, np.r_[f]), abs=1e-4 if icub else 5e-3)
    assert image[f] == pytest.approx(chi[f], abs=1e-3 * P.robot.mass * 9.81)
    rng = np.random.default_rng(3)
    X = P.X
    p_B, rho, joints = (X.get_np(chi, k) for k in ("p_B", "rho", "s"))
    joints = np.clip(joints + rng.uniform(0.1, 0.2, joints.size) * rng.choice([-1, 1], joints.size),
                     P.robot.joint_lower, P.robot.joint_upper)
    p_B = p_B + np.array([0.1, 0.05, 0.0])
    moved = state_from_configuration(P, p_B, rho, joints)
    image = mirror.state(moved)
    q = P.robot.pin_configuration(*(X.get_np(image, k) for k in ("p_B", "rho", "s")))
    tol = 1e-5 if robot == "icub" else 5e-3
    assert P.robot.com(q) == pytest.approx(M @ X.get_np(moved, "com"), abs=tol)
    points = np.asarray(P.robot.contact_positions(P.robot.pin_configuration(p_B, rho, joints))).T
    image_points = np.asarray(P.robot.contact_positions(q)).T
    assert image_points[:, mirror.point_perm] == pytest.approx(M @ points, abs=tol)


def test_the_image_of_the_shipped_left_plan_is_a_plan_towards_the_right(icub_problem):
    """The shipped `left` plan reflected, with the reflected references: no constraint of the NLP more
    violated than in the plan itself, the same cost, and the right foot steps where the left one did."""
    P = icub_problem
    mirror = Mirror(P)
    planner = RecedingHorizonPlanner(P)
    entry = next(e for e in PlanLibrary(P, PLANS_DIR).entries if e.name == "left")
    chi = standing_state(P)
    refs = planner.references(chi, Goal(0.0, 1.0, 0.0), first=True)
    assert refs.vector()[:9] == pytest.approx(entry.references[:9], abs=1e-9)
    plan = P.unpack(entry.w)
    X, U = plan.X, plan.U
    image = P.unpack(mirror.plan(entry.w))
    Xm, Um = image.X, image.U
    refs_m = mirror.references(refs)

    def cost(X, U, refs):
        return sum(float(np.sum(P.cost_terms(X[k], U[k], X[k + 1], refs.vector(), P.knot_weights[k])))
                   for k in range(P.N))

    # every row holds to 2e-3 (the plan itself: 1.6e-9; DCC's h n^T f rows read the URDF's micrometre
    # asymmetry under 100 N) but the angular momentum's (46), to 0.05 kg m^2/s in the swing: iCub's URDF
    # gives its legs' links inertias that are not quite mirror images
    angular = P.rows.of("centroidal_momentum")
    for k in range(P.N):
        g = np.asarray(P.interval(Xm[k], Um[k], Xm[k + 1], refs_m.vector(), P.knot_weights[k])[0]).ravel()
        over = np.maximum(P.g_block_lb - g, 0) + np.maximum(g - P.g_block_ub, 0)
        assert np.delete(over, angular).max() <= 2e-3, f"knot {k}"
        assert over[angular].max() <= 0.05, f"knot {k}"
    assert cost(Xm, Um, refs_m) == pytest.approx(cost(X, U, refs), rel=1e-2)
    L, R = P.feet_index["left"], P.feet_index["right"]
    heights = np.array([P.points(x)[2] for x in X]), np.array([P.points(x)[2] for x in Xm])
    assert heights[1][:, R].max() == pytest.approx(heights[0][:, L].max(), abs=1e-4)
    assert heights[0][:, L].max() > 0.01
