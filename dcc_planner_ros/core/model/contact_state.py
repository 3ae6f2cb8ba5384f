"""Which feet are on the ground and loaded, and where they touch down (ROS-free).

One predicate for every place that asks (the plan's footsteps, walk's and the demo's
touchdowns and their "reached", the plan checks): a foot is down when all its contact points are
lower than GROUND_HEIGHT and they carry more than LOAD_FRACTION of the robot's weight m |g|
together; a single contact point is loaded when it carries more than its share of that (the
foot's threshold over its points).
"""

from __future__ import annotations

import math

import numpy as np

from .robot_model import STANDARD_GRAVITY

GROUND_HEIGHT = 5e-3     # a contact point lower than this is on the ground [m]
LOAD_FRACTION = 0.05     # a foot carrying more than this share of the weight m |g| is loaded


def load_threshold(mass: float) -> float:
    """The normal force [N] above which a foot of a robot of `mass` [kg] counts as loaded."""
    return LOAD_FRACTION * mass * STANDARD_GRAVITY


def point_load_threshold(mass: float, points_per_foot: int) -> float:
    """The normal force [N] above which one contact point counts as loaded."""
    return load_threshold(mass) / points_per_foot


def foot_down(P: np.ndarray, F: np.ndarray, idx: list, threshold: float) -> np.ndarray:
    """Whether a foot (its points `idx`) carries more than `threshold` [N] with all its points on the
    ground; P, F are the points and forces, (..., 3, nc), at one knot or many."""
    return (F[..., 2, idx].sum(axis=-1) > threshold) & (P[..., 2, idx].max(axis=-1) < GROUND_HEIGHT)


def feet_down(P: np.ndarray, F: np.ndarray, feet_index: dict, threshold: float) -> bool:
    """Whether every foot is down (foot_down) at one knot; P, F are (3, nc)."""
    return all(bool(foot_down(P, F, idx, threshold)) for idx in feet_index.values())


def lift_off_knots(heights: np.ndarray, feet_index: dict) -> dict:
    """The first knot (row of `heights`, the points' heights (knots, nc)) at which each foot that
    steps has all its points off the ground (GROUND_HEIGHT); a foot that stays down has none."""
    out = {}
    for foot, idx in feet_index.items():
        up = np.nonzero(np.all(heights[:, idx] >= GROUND_HEIGHT, axis=1))[0]
        if up.size:
            out[foot] = int(up[0])
    return out


def lifted_feet(heights: np.ndarray, feet_index: dict) -> list[str]:
    """The feet whose points are all off the ground (GROUND_HEIGHT) at some knot: the feet that step.
    `heights` are the points' heights, (knots, nc)."""
    return list(lift_off_knots(heights, feet_index))


def foot_yaw_from_points(points: np.ndarray) -> float:
    """Heading of a foot from its four corner points (3, 4), ordered front-left, front-right, back-left, back-right."""
    front, back = points[:2, :2].mean(axis=1), points[:2, 2:].mean(axis=1)
    d = front - back
    return math.atan2(d[1], d[0])


def touchdowns(times, P: np.ndarray, F: np.ndarray, feet_index: dict, threshold: float) -> list[dict]:
    """Each touch-down of a foot: down (foot_down) at a sample after it was off the ground (a point at
    GROUND_HEIGHT or higher) since it was last down, with where it landed (its points' centroid) and
    its heading; P, F are (T, 3, n_c) at the times (T,). A foot whose load falls under the threshold
    and comes back without leaving the ground has not stepped (measured: a side walk's trailing foot
    went down to 5 N for a cycle on the ground, and counted as a second touch-down in a row)."""
    out = []
    for foot, idx in feet_index.items():
        down = foot_down(P, F, idx, threshold)
        up = P[..., 2, idx].max(axis=-1) >= GROUND_HEIGHT
        airborne = False
        for k in range(len(down)):
            if down[k]:
                if airborne:
                    pts = P[k][:, idx]
                    out.append({"foot": foot, "t": float(times[k]), "x": float(pts[0].mean()),
                                "y": float(pts[1].mean()), "yaw": foot_yaw_from_points(pts)})
                airborne = False
            elif up[k]:
                airborne = True
    return sorted(out, key=lambda d: d["t"])
