"""The symbolic model against Pinocchio at random configurations (``dcc-planner model-check``)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..core.model.robot_model import RobotModel
from ..core.model.symbolic_model import SymbolicModel


def random_configuration(robot: RobotModel, rng: np.random.Generator) -> np.ndarray:
    """Pinocchio q: joints uniform within their limits, a random base position and orientation."""
    m = robot.model
    q = np.empty(m.nq)
    q[0:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(m.lowerPositionLimit[7:], m.upperPositionLimit[7:])
    return q


def model_check(robot: RobotModel, samples: int = 100, seed: int = 0,
                symbolic: SymbolicModel | None = None, progress=None) -> dict:
    """Max absolute errors of CoM, CMM and feet placements between CasADi and Pinocchio."""
    sym = symbolic or SymbolicModel(robot)
    rng = np.random.default_rng(seed)
    m, d = robot.model, robot.data
    errors = {"com": 0.0, "cmm": 0.0, "feet_position": 0.0, "feet_rotation": 0.0}
    # columns of Pinocchio's map in config order: base 6, then joints
    cols = np.concatenate([np.arange(6), 6 + robot.joint_index])
    foot_ids = [m.getFrameId(robot.foot_frames[f]) for f in ("left", "right")]
    for k in range(samples):
        q = random_configuration(robot, rng)
        p_B, rho_B, s = robot.planner_state(q)
        com_pin = pin.centerOfMass(m, d, q)
        cmm_pin = pin.computeCentroidalMap(m, d, q)[:, cols]
        pin.framesForwardKinematics(m, d, q)
        errors["com"] = max(errors["com"], float(np.abs(sym.com(p_B, rho_B, s).full().ravel() - com_pin).max()))
        errors["cmm"] = max(errors["cmm"], float(np.abs(sym.cmm(p_B, rho_B, s).full() - cmm_pin).max()))
        feet = sym.feet(p_B, rho_B, s)
        for (p_sym, R_sym), fid in zip(((feet[0], feet[1]), (feet[2], feet[3])), foot_ids):
            oMf = d.oMf[fid]
            errors["feet_position"] = max(errors["feet_position"],
                                          float(np.abs(p_sym.full().ravel() - oMf.translation).max()))
            errors["feet_rotation"] = max(errors["feet_rotation"],
                                          float(np.abs(R_sym.full() - oMf.rotation).max()))
        if progress is not None:
            progress(k + 1, samples)
    return {"robot": robot.settings.name, "n_joints": robot.n_joints, "samples": samples,
            "max_error": errors}
