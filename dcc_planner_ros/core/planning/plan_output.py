"""A solved horizon as the references an inner whole-body QP controller takes (PlanData).

From the plan's states and controls (eq. 76): joint positions and velocities
u_s, contact points and their velocities (eq. 38), contact forces, the CoM, the
floating base's pose and twist (eqs. 36, 41), and the planned footsteps: the
touchdowns that come out of the complementarity in the horizon (no footstep is
given to the solver). Also the safe standing reference published after
repeated failures. ROS-free: msg_conversion turns a PlanData into messages.
"""

from __future__ import annotations

import numpy as np

from ..model.contact_state import GROUND_HEIGHT, load_threshold, touchdowns
from ..problem.ocp import DCCProblem
from .plan_data import PlanData
from ..model.robot_model import quat_rate_map


def planned_footsteps(problem: DCCProblem, X: np.ndarray) -> list[tuple[str, float, float, float, float]]:
    """(foot, x, y, yaw, t) of each touchdown in a plan (contact_state.touchdowns at its knots)."""
    F = problem.X.get_np(np.asarray(X), "f")
    steps = touchdowns(problem.dt * np.arange(len(X)), problem.points(X), F, problem.feet_index,
                       load_threshold(problem.robot.mass))
    return [(s["foot"], s["x"], s["y"], s["yaw"], s["t"]) for s in steps]


def plan_data(problem: DCCProblem, X: np.ndarray, U: np.ndarray, stamp_ns: int, frame_id: str) -> PlanData:
    """The references of a plan (states X (N+1, nx), controls U (N, nu)) from its first knot, now."""
    L, Lu = problem.X, problem.U
    K = X.shape[0]
    U_knots = np.concatenate([U, U[-1:]])        # the last knot holds the last interval's controls
    p_dot = problem.point_velocities(X, U)
    p_dot = np.concatenate([p_dot, p_dot[-1:]])   # and the last knot the last interval's
    rho = L.get_np(X, "rho")
    omega = np.array([2 * quat_rate_map(rho[k]) @ Lu.get_np(U_knots[k], "u_rho") for k in range(K)])   # (36)
    steps = planned_footsteps(problem, X)
    return PlanData(
        stamp_ns=int(stamp_ns), frame_id=frame_id, t=np.arange(K) * problem.dt,
        joint_names=list(problem.robot.settings.joints), joint_positions=L.get_np(X, "s"),
        joint_velocities=Lu.get_np(U_knots, "u_s"),
        contact_names=[cp.name for cp in problem.robot.contact_points],
        contact_positions=problem.points(X).swapaxes(1, 2), contact_velocities=p_dot.swapaxes(1, 2),
        contact_forces=L.get_np(X, "f").swapaxes(1, 2), com=L.get_np(X, "com"),
        footsteps=[(foot, x, y, yaw) for foot, x, y, yaw, _ in steps],
        base_positions=L.get_np(X, "p_B"), base_quaternions=rho / np.linalg.norm(rho, axis=1, keepdims=True),
        base_linear_velocities=Lu.get_np(U_knots, "v_B"), base_angular_velocities=omega,
        momentum=L.get_np(X, "h"))


def standing_states(problem: DCCProblem, chi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The safe reference's states (N+1, nx) and controls (N, nu): the current posture held (zero
    velocities) over the horizon, forces at the standing distribution of the points on the ground
    (planner_state.standing_forces)."""
    from .planner_state import standing_forces
    L = problem.X
    x = chi.copy()
    p, com = problem.points(x), L.get_np(x, "com")
    down = p[2] < GROUND_HEIGHT
    f = np.zeros_like(p)
    if down.any():
        f[:, down] = standing_forces(problem, p[:, down], com)
    L.set_np(x, "f", f)
    L.set_np(x, "h", np.zeros(6))
    return np.repeat(x[None, :], problem.N + 1, axis=0), np.zeros((problem.N, problem.nu))


def standing_plan(problem: DCCProblem, chi: np.ndarray, stamp_ns: int, frame_id: str) -> PlanData:
    """The safe reference (standing_states) as the references to publish."""
    return plan_data(problem, *standing_states(problem, chi), stamp_ns, frame_id)
