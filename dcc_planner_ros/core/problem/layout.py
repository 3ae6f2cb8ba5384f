"""Named slices of the problem's flat vectors: a knot's state chi and control U (76), the
references the tasks track (the NLP's parameters), and an interval's knot weights.

Each vector is declared once here, as a :class:`Layout`; every reader finds a block by its name.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


class Layout:
    """Named slices of a flat vector (one knot's state or control, the references)."""

    def __init__(self):
        self.size = 0
        self.slices: dict[str, slice] = {}
        self.shapes: dict[str, tuple] = {}

    def add(self, name: str, rows: int, cols: int = 1) -> None:
        self.slices[name] = slice(self.size, self.size + rows * cols)
        self.shapes[name] = (rows, cols)
        self.size += rows * cols

    def get(self, vec, name):
        """The block, reshaped column-major to its (rows, cols)."""
        rows, cols = self.shapes[name]
        block = vec[self.slices[name]]
        return ca.reshape(block, rows, cols) if cols > 1 else block

    def get_np(self, vec: np.ndarray, name: str) -> np.ndarray:
        rows, cols = self.shapes[name]
        block = np.asarray(vec)[..., self.slices[name]]
        return block.reshape(block.shape[:-1] + (cols, rows)).swapaxes(-1, -2) if cols > 1 else block

    def set_np(self, vec: np.ndarray, name: str, value) -> None:
        rows, cols = self.shapes[name]
        value = np.asarray(value, dtype=float)
        vec[self.slices[name]] = value.T.ravel() if cols > 1 else value.ravel()

    def pick(self, vec: np.ndarray, names) -> np.ndarray:
        """The blocks `names` of a vector, flat, one after the other."""
        vec = np.asarray(vec)
        return np.concatenate([vec[..., self.slices[name]] for name in names], axis=-1)


# ============================================================================ the references
REFERENCE = Layout()
"""The references' places in the NLP's parameter vector (References.vector)."""
REFERENCE.add("centroid_target", 2)
REFERENCE.add("foot_yaw", 2)               # (cos, sin)
REFERENCE.add("com_velocity", 3)
REFERENCE.add("travel_yaw", 2)             # (cos, sin)
REFERENCE.add("frame_rotation", 3, 3)
REFERENCE.add("settle", 1)
REFERENCE.add("relaxation", 1)
REFERENCE.add("slide", 2)                  # left, right
REFERENCE.add("slide_load", 1)
REFERENCE.add("com_target", 2)
REFERENCE.add("finish", 1)
REFERENCE.add("foot_yaw_right", 2)         # (cos, sin); foot_yaw is then the left foot's
REFERENCE.add("capture_velocity", 2)
N_REFERENCE = REFERENCE.size

TRACKED_REFERENCES = ("centroid_target", "foot_yaw", "com_velocity", "travel_yaw", "frame_rotation", "settle")
"""The references that say where a plan goes, without the continuations' parameters (relaxation, the
sliding gate and its load), the horizon-end ones (com_target, finish) and the right foot's own heading
target: what a shipped first plan is matched by (plan_library)."""


@dataclass
class References:
    """What the tasks track in one solve (the NLP's parameters, laid out by REFERENCE)."""

    centroid_target: np.ndarray      # p* (x, y) of the mean contact point, eq. (57) [m]
    foot_yaw: float                  # gamma* of eq. (59)-(61) [rad]: both feet's, or the left's
    com_velocity: np.ndarray         # x'* (3), eq. (58) [m/s]
    travel_yaw: float                # direction of the W_v axes of eq. (58) [rad]
    frame_rotation: np.ndarray       # I R*_frame (3x3), eq. (62)
    relaxation: float = 1.0          # scale of the complementarity relaxations (1 = as configured)
    settle: float = 0.0              # scale (0..1) of the settle costs (ground contact, support
                                     # centre), faded in as the goal nears
    slide: tuple = (0.0, 0.0)        # the left and right feet's sliding gates, the mode search's
                                     # continuation (complementarity.foot_planar_dcc); 0 = (29)-(31)
    slide_load: float = 1.0          # the foot's load [N] over which that gate falls by e
    com_target: np.ndarray = field(default_factory=lambda: np.zeros(2))   # the CoM (x, y) at the
                                     # horizon's last knot (weights.terminal_com) [m]
    finish: float = 1.0              # scale (0..1) of the horizon-end costs (terminal_com,
                                     # terminal_support), faded in as the goal nears (1 = as configured)
    foot_yaw_right: float | None = None   # the right foot's gamma* where it differs (targets.foot_yaw_from)
    capture_velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))   # the velocity whose
                                     # x'/omega the capture point leads the centre of pressure by at the
                                     # last knot (weights.terminal_capture; targets.capture_lead) [m/s]

    def yaws(self) -> tuple[float, float]:
        """The left and right feet's gamma* of eq. (61)."""
        return self.foot_yaw, self.foot_yaw if self.foot_yaw_right is None else self.foot_yaw_right

    def vector(self) -> np.ndarray:
        """The NLP's parameter vector, each reference in its REFERENCE block (angles as cos, sin)."""
        v = np.zeros(N_REFERENCE)
        values = {"centroid_target": np.asarray(self.centroid_target)[:2],
                  "foot_yaw": [np.cos(self.foot_yaw), np.sin(self.foot_yaw)],
                  "com_velocity": self.com_velocity,
                  "travel_yaw": [np.cos(self.travel_yaw), np.sin(self.travel_yaw)],
                  "frame_rotation": self.frame_rotation, "settle": self.settle, "relaxation": self.relaxation,
                  "slide": self.slide, "slide_load": self.slide_load, "com_target": np.asarray(self.com_target)[:2],
                  "finish": self.finish, "foot_yaw_right": [np.cos(self.yaws()[1]), np.sin(self.yaws()[1])],
                  "capture_velocity": np.asarray(self.capture_velocity)[:2]}
        for name, value in values.items():
            REFERENCE.set_np(v, name, value)
        return v


# ============================================================================ the knot weights
KNOT_WEIGHTS = Layout()
"""An interval's weights that change along the horizon: the frame's (62), which grows, and the terminal
ones, nonzero at the last interval only; ``last`` is 1 there, else 0."""
for _name in ("frame", "terminal_capture", "last", "terminal_com", "terminal_support"):
    KNOT_WEIGHTS.add(_name, 1)
