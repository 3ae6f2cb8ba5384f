"""The CasADi twins against Pinocchio, and the conventions at the model boundary."""

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from dcc_planner_ros.apps.model_check import model_check, random_configuration
from dcc_planner_ros.core.model.robot_model import (RobotModel, quat_from_rotation, quat_rate_map,
                                         quat_wxyz_to_xyzw, quat_xyzw_to_wxyz, robots_folder,
                                         rotation_from_quat)
from dcc_planner_ros.core.settings import load_robot_settings


@pytest.mark.parametrize("robot", ["icub", "talos"])
def test_model_check_cli_json_within_1e9(robot):
    out = subprocess.run([sys.executable, "-m", "dcc_planner_ros.apps.cli", "model-check", "--robot", robot,
                          "--samples", "100", "--json"], capture_output=True, text=True, check=True)
    report = json.loads(out.stdout)
    assert report["robot"] == robot and report["samples"] == 100
    assert set(report["max_error"]) == {"com", "cmm", "feet_position", "feet_rotation"}
    for name, err in report["max_error"].items():
        assert err <= 1e-9, (name, err)
    assert report["n_joints"] == {"icub": 23, "talos": 22}[robot]


def test_urdf_comes_from_the_installed_package(icub):
    assert icub.urdf_path.is_relative_to(robots_folder())
    assert "site-packages" in str(robots_folder()) or "dist-packages" in str(robots_folder())


def test_icub_joint_selection(icub):
    assert icub.n_joints == 23
    names = icub.joint_names
    assert sum(n.startswith("torso") for n in names) == 3
    for side in "lr":
        assert [n for n in names if n.startswith(f"{side}_shoulder") or n == f"{side}_elbow"] == [
            f"{side}_shoulder_pitch", f"{side}_shoulder_roll", f"{side}_shoulder_yaw", f"{side}_elbow"]
        assert sum(n.startswith(f"{side}_") and ("hip" in n or "knee" in n or "ankle" in n) for n in names) == 6
    # the wrists and the neck are locked
    assert icub.model.nq == 7 + 23


def test_quaternion_order_against_pinocchio():
    rng = np.random.default_rng(3)
    for _ in range(20):
        xyzw = rng.normal(size=4)
        xyzw /= np.linalg.norm(xyzw)
        R_pin = pin.Quaternion(xyzw).toRotationMatrix()  # Pinocchio reads (x, y, z, w)
        rho = quat_xyzw_to_wxyz(xyzw)
        assert np.allclose(rotation_from_quat(rho), R_pin, atol=1e-14)
        assert np.allclose(quat_wxyz_to_xyzw(rho), xyzw)
        back = quat_from_rotation(R_pin)
        assert np.allclose(back, rho) or np.allclose(back, -rho)


def test_quaternion_rate_map_gives_body_angular_velocity():
    """omega_B = 2 G(rho) rho' (eq. 36) against a finite difference of R(rho)."""
    rng = np.random.default_rng(4)
    rho = rng.normal(size=4)
    rho /= np.linalg.norm(rho)
    omega = rng.normal(size=3)
    # rho' for a body angular velocity omega: rho' = 1/2 rho (x) (0, omega)
    w, x, y, z = rho
    rho_dot = 0.5 * np.array([-x * omega[0] - y * omega[1] - z * omega[2],
                              w * omega[0] + y * omega[2] - z * omega[1],
                              w * omega[1] + z * omega[0] - x * omega[2],
                              w * omega[2] + x * omega[1] - y * omega[0]])
    assert np.allclose(2 * quat_rate_map(rho) @ rho_dot, omega, atol=1e-12)
    h = 1e-7
    R0, R1 = rotation_from_quat(rho), rotation_from_quat(rho + h * rho_dot)
    assert np.allclose(pin.log3(R0.T @ R1) / h, omega, atol=1e-5)


def test_symbolic_momentum_matches_pinocchio_with_velocity(icub, icub_symbolic):
    rng = np.random.default_rng(5)
    m, d = icub.model, icub.data
    for _ in range(10):
        q = random_configuration(icub, rng)
        v = rng.normal(size=m.nv)
        pin.computeCentroidalMomentum(m, d, q, v)
        h_pin = np.concatenate([d.hg.linear, d.hg.angular])
        p_B, rho_B, s = icub.planner_state(q)
        nu = np.concatenate([v[:6], v[6:][icub.joint_index]])
        h_sym = icub_symbolic.centroidal_momentum(p_B, rho_B, s, nu).full().ravel()
        assert np.allclose(h_sym, h_pin, atol=1e-10)


@pytest.mark.parametrize("robot", ["icub", "talos"])
def test_standing_configuration_is_computed_flat_on_the_ground(robot):
    r = RobotModel(load_robot_settings(robot).robot)
    q = r.standing_configuration(yaw=0.3, xy=(0.5, -0.2))
    p = r.contact_positions(q)
    assert np.abs(p[:, 2]).max() < 1e-9  # every corner on z = 0
    for frame in r.foot_frames.values():
        R = r.frame_placement(q, frame).rotation
        assert np.allclose(R[:, 2], [0, 0, 1], atol=1e-9)
        assert abs(np.arctan2(R[1, 0], R[0, 0]) - 0.3) < 1e-9
    soles = [r.frame_placement(q, f).translation for f in r.foot_frames.values()]
    assert np.allclose(np.mean(soles, axis=0)[:2], [0.5, -0.2], atol=1e-9)
    com = r.com(q)
    assert com[2] > 0.3
    # the CoM is above the support polygon (inside the hull of both feet, seen from above)
    R = pin.rpy.rpyToMatrix(0, 0, 0.3)
    local = (R.T @ (p - p.mean(axis=0)).T).T
    c_local = R.T @ (com - p.mean(axis=0))
    assert local[:, 0].min() < c_local[0] < local[:, 0].max()
    assert local[:, 1].min() < c_local[1] < local[:, 1].max()


def test_model_check_talos_symbolic_in_process():
    r = RobotModel(load_robot_settings("talos").robot)
    rep = model_check(r, samples=5, seed=9)
    assert max(rep["max_error"].values()) < 1e-9
