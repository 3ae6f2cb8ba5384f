"""The planner's data at its boundary: the estimated state it plans from and the plan it returns.

Plain numpy data, no ROS: ``msg_conversion/`` converts between these and the standard messages,
and the planner (``planning_core``, ``plan_output``) reads and fills them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class JointSample:
    """Joint positions [rad] and velocities [rad/s] in the planner's joint order."""

    positions: np.ndarray
    velocities: np.ndarray
    stamp_ns: int


@dataclass(frozen=True)
class BaseSample:
    """Floating-base pose and twist: position (world), quaternion (w, x, y, z), velocities in the base frame."""

    position: np.ndarray
    quaternion: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray
    frame_id: str
    child_frame_id: str
    stamp_ns: int


@dataclass
class PlanData:
    """A plan over knots t_0 (now) .. t_N, in the world frame unless said otherwise."""

    stamp_ns: int                    # the state's time the plan starts from [ns]
    frame_id: str                    # world frame of positions and forces
    t: np.ndarray                    # (K,) knot times from now [s]
    joint_names: list
    joint_positions: np.ndarray      # (K, n) [rad]
    joint_velocities: np.ndarray     # (K, n) [rad/s]
    contact_names: list
    contact_positions: np.ndarray    # (K, nc, 3) [m]
    contact_velocities: np.ndarray   # (K, nc, 3) [m/s]
    contact_forces: np.ndarray       # (K, nc, 3) [N], ground on robot
    com: np.ndarray                  # (K, 3) [m]
    footsteps: list = field(default_factory=list)  # [(foot, x, y, yaw)] planned touchdowns
    base_positions: np.ndarray | None = None        # (K, 3) floating base, world [m]
    base_quaternions: np.ndarray | None = None      # (K, 4) (w, x, y, z)
    base_linear_velocities: np.ndarray | None = None   # (K, 3) base frame [m/s]
    base_angular_velocities: np.ndarray | None = None  # (K, 3) base frame [rad/s]
    momentum: np.ndarray | None = None              # (K, 6) centroidal momentum h, linear then
                                                    # angular about the CoM, world [kg m/s, kg m^2/s]
