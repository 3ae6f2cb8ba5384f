"""The planner's state from an estimate (planner_state.state_from_estimate): a loaded sole that the
estimate has sunk into the ground and rolled, as a compliant ground does, is put back on it by the
least change of the base's height and the joints, and the state stays consistent with them."""

import numpy as np

from dcc_planner_ros.core.planning.planner_state import ON_GROUND, standing_state, state_from_estimate


def test_a_sunk_and_rolled_loaded_sole_is_put_flat_on_the_ground(icub_problem):
    P = icub_problem
    robot, X = P.robot, P.X
    chi0 = standing_state(P)
    p_B, rho, s = X.get_np(chi0, "p_B"), X.get_np(chi0, "rho"), X.get_np(chi0, "s")
    forces = X.get_np(chi0, "f")
    # the estimate: 0.3 mm lower, the right ankle rolled and pitched by 2 mrad (its sole's edges
    # 0.1-0.2 mm above and below the ground), the left sole sunk flat
    s_est = s.copy()
    s_est[robot.joint_names.index("r_ankle_roll")] += 2e-3
    s_est[robot.joint_names.index("r_ankle_pitch")] -= 2e-3
    p_est = p_B - np.array([0.0, 0.0, 3e-4])
    zeros = np.zeros(3)
    chi = state_from_estimate(P, p_est, rho, s_est, zeros, zeros, np.zeros(robot.n_joints), forces)
    p, f = P.points(chi), X.get_np(chi, "f")
    right, left = P.feet_index["right"], P.feet_index["left"]
    raw = np.asarray(P.sym.contact_positions(p_est, rho, s_est))
    assert np.abs(raw[2, right]).max() > 0.1e-3 and raw[2, right].min() < 0.0, "the estimate is not sunk"
    assert raw[2, left].max() < -0.2e-3
    # both loaded soles are flat on the ground, with their forces
    assert np.abs(p[2]).max() < 1e-3 * ON_GROUND
    assert np.array_equal(f, forces)
    # by a small change: the base's orientation and x, y kept, joints within a few milliradians
    s_new = X.get_np(chi, "s")
    assert np.array_equal(X.get_np(chi, "rho"), rho)
    assert np.array_equal(X.get_np(chi, "p_B")[:2], p_est[:2])
    assert np.abs(s_new - s_est).max() < 5e-3
    # and the state is the kinematics of its joints (45)
    q = robot.pin_configuration(X.get_np(chi, "p_B"), rho, s_new)
    assert np.abs(X.get_np(chi, "com") - robot.com(q)).max() < 1e-12


def test_an_estimate_on_the_ground_is_the_state_unchanged(icub_problem):
    P = icub_problem
    X = P.X
    chi0 = standing_state(P)
    zeros = np.zeros(3)
    chi = state_from_estimate(P, X.get_np(chi0, "p_B"), X.get_np(chi0, "rho"), X.get_np(chi0, "s"), zeros, zeros,
                              np.zeros(P.robot.n_joints), X.get_np(chi0, "f"))
    assert np.array_equal(chi, chi0)
