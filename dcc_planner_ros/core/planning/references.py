"""The references of a cycle (the NLP's parameters): where the tasks (57)-(62) ask the robot to go,
from its state and the goal.

The targets move towards the goal progressively, as the report's authors did: the contact points'
centroid (57) a bounded step ahead, the CoM velocity (58) towards the goal and fading near it, the
feet (61) and the orientation frame (62) turning towards the goal's yaw; the settle and horizon-end
costs fade in as the goal nears.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.robot_model import quat_from_yaw, rotation_from_quat
from ..problem.layout import References
from ..problem.ocp import DCCProblem
from .planner_state import standing_state


@dataclass(frozen=True)
class Goal:
    """Where the mean contact point should end, and the feet's final yaw (world frame)."""

    x: float
    y: float
    yaw: float


def wrap_angle(a: float) -> float:
    """a in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def desired_speed(targets, distance: float) -> float:
    """|x'*| of (58) at `distance` from the goal: targets.com_speed, falling linearly to zero within
    targets.slow_down_distance."""
    if targets.slow_down_distance <= 0:
        return 0.0
    return targets.com_speed * min(1.0, distance / targets.slow_down_distance)


def capture_velocity(lead: float, axes, com_velocity: np.ndarray, heading: float) -> np.ndarray:
    """The velocity whose x'/omega the last knot's capture point leads the centre of pressure by
    (weights.terminal_capture): `lead` (targets.capture_lead) times x'* in the axes of the feet's
    `heading`, each component scaled by (58)'s W_v (`axes`) over the largest (on iCub along the heading
    1, across it 0.01), so that the horizon's end asks little of a walk to the side, as (58) does at
    every knot; in the heading's axes in the first plan too, whose (58) is along the travel. Measured
    (docs/history.md, "The centre of pressure held at the sole's centre, and plans that end walking
    on"): with x'* whole the walk to the side (0.3 m) took 16.0 s against 7.6."""
    c, s = math.cos(heading), math.sin(heading)
    R = np.array([[c, -s], [s, c]])
    w = np.asarray(axes[:2], dtype=float)
    share = w / max(float(np.max(w)), 1e-12)
    return lead * (R @ (share * (R.T @ np.asarray(com_velocity)[:2])))


def yaw_of(R: np.ndarray) -> float:
    """Heading of a rotation's x axis seen from above."""
    return math.atan2(R[1, 0], R[0, 0])


class ReferencePolicy:
    """The references of a cycle from the state and the goal; the robot's place relative to the goal."""

    def __init__(self, problem: DCCProblem):
        self.problem = problem
        self.settings = problem.settings
        robot = problem.robot
        q = robot.standing_configuration()
        # the orientation task's frame, relative to the feet's heading at the standing posture (eq. 62)
        self.frame_standing = robot.frame_placement(q, robot.settings.orientation_frame).rotation
        # each foot's place (x, y) in the standing stance, relative to the mean contact point, at yaw 0
        points = problem.points(standing_state(problem))[:2]
        self.stance = {foot: points[:, idx].mean(axis=1) - points.mean(axis=1)
                       for foot, idx in problem.feet_index.items()}

    def foot_yaws(self, chi: np.ndarray) -> tuple[float, float]:
        """The heading of each foot (left, right)."""
        sym, X = self.problem.sym, self.problem.X
        feet = sym.feet(X.get_np(chi, "p_B"), X.get_np(chi, "rho"), X.get_np(chi, "s"))
        return yaw_of(np.asarray(feet[1])), yaw_of(np.asarray(feet[3]))

    def feet_yaw(self, chi: np.ndarray) -> float:
        """Mean heading of the two feet."""
        yl, yr = self.foot_yaws(chi)
        return math.atan2(math.sin(yl) + math.sin(yr), math.cos(yl) + math.cos(yr))

    def centroid(self, chi: np.ndarray) -> np.ndarray:
        """Mean of all contact points (x, y)."""
        return self.problem.points(chi)[:2].mean(axis=1)

    def com_distance(self, chi: np.ndarray, goal: Goal) -> float:
        """The CoM's planar distance to the goal."""
        return float(np.linalg.norm(self.problem.X.get_np(chi, "com")[:2] - [goal.x, goal.y]))

    def goal_errors(self, chi: np.ndarray, goal: Goal) -> tuple[float, float]:
        """(distance of the mean contact point to the goal, |feet yaw - goal yaw|)."""
        d = float(np.linalg.norm(self.centroid(chi) - [goal.x, goal.y]))
        return d, abs(wrap_angle(self.feet_yaw(chi) - goal.yaw))

    def stance_error(self, chi: np.ndarray, goal: Goal) -> float:
        """How far the foot farthest from its place in the standing stance at the goal is from it (x, y)."""
        points = self.problem.points(chi)[:2]
        Rz = rotation_from_quat(quat_from_yaw(goal.yaw))[:2, :2]
        return max(float(np.linalg.norm(points[:, idx].mean(axis=1) - ([goal.x, goal.y] + Rz @ self.stance[foot])))
                   for foot, idx in self.problem.feet_index.items())

    def references(self, chi: np.ndarray, goal: Goal, first: bool = False, lead: float = 0.0) -> References:
        """The mean-contact-point target a bounded step ahead towards the goal; CoM velocity; yaw.

        As the authors did, the target of the contact-point centroid (57) moves towards the
        goal progressively: it is put at most ``targets.target_step`` ahead of the current
        centroid. The desired CoM velocity (58) points at the goal and fades within
        ``slow_down_distance``; the feet (61) and the orientation frame (62) turn towards the
        goal yaw, their target at most ``targets.yaw_step`` ahead of the feet's yaw.

        The ``first`` plan keeps the feet's present yaw, and (58)'s axes along the direction of
        travel, as the shipped first plans were solved: the turn starts with the warm cycles
        (measured: a cold start asked to turn 0.2 rad failed in every attempt of the ladder).
        `lead` (Pace.lead) puts the horizon-end CoM target that much farther towards the goal.
        """
        tgt = self.settings.targets
        c = self.centroid(chi)
        d = np.array([goal.x, goal.y]) - c
        dist = float(np.linalg.norm(d))
        direction = d / dist if dist > 1e-9 else np.zeros(2)
        target = c + direction * min(tgt.target_step, dist)
        speed = desired_speed(tgt, dist)
        # the yaw targets move towards the goal yaw progressively too: asked at once, a 0.5 rad
        # turn (chest frame (62) and feet (61)) made every warm solve fail (Error_In_Step_Computation)
        def towards_goal(heading: float) -> float:
            """At most yaw_step from `heading` towards the goal's yaw."""
            return heading + max(-tgt.yaw_step, min(tgt.yaw_step, wrap_angle(goal.yaw - heading)))

        now = self.feet_yaw(chi)
        turn = wrap_angle(goal.yaw - now)
        yaw = now if first else towards_goal(now)
        Rz = rotation_from_quat(quat_from_yaw(yaw))
        foot_yaw, foot_yaw_right = yaw, None
        if tgt.foot_yaw_from == "other" and not first:
            # each foot's (61) target a step ahead of the other foot's heading, not of their mean: from
            # the mean, the lagging foot's step lands just past the leading one (measured in the turn in
            # place: the left foot from 0.31 rad behind the right to 0.06 ahead, the target), the feet's
            # errors then differ by little, and the foot that just stepped, the less loaded, stepped
            # again; from the other foot, the foot that just stepped is at its target and the other is
            # the whole step and the feet's difference from its own (docs/design.md, "Turning in place")
            left, right = self.foot_yaws(chi)
            foot_yaw, foot_yaw_right = towards_goal(right), towards_goal(left)
        # (58)'s axes: along the direction to the goal, or along the feet's heading, where a walk to the
        # side sways its CoM across the heading as a forward walk does
        if tgt.com_velocity_axes == "heading" and not first:
            travel_yaw = yaw
        else:
            travel_yaw = math.atan2(direction[1], direction[0]) if dist > 1e-3 else goal.yaw
        # near the goal the feet are asked to land and share the load (the settle costs fade in): a foot hovering
        # over the goal costs (57) no more than one standing there (measured: TALOS 2 cm from its goal
        # held a foot up; the side walk hovered its right foot for 6 s). Near its yaw too: a turn in
        # place is at its goal's position all along, and its feet turn only by stepping. And only as the
        # feet come to their places in the standing stance at the goal (targets.settle_stance): a walk
        # to the side stood 5 cm from its goal on feet 0.27 m apart, where the settle costs made the
        # trailing foot's last step in cost more than standing (docs/design.md, "The last step")
        near_yaw = abs(turn) / tgt.settle_yaw if tgt.settle_yaw > 0 else 0.0
        near = max(dist / tgt.settle_distance if tgt.settle_distance > 0 else 0.0, near_yaw)
        stance = self.stance_error(chi, goal) / tgt.settle_stance if tgt.settle_stance > 0 else 0.0
        settle = max(0.0, 1.0 - max(near, stance))
        # the horizon's end at the goal, standing over the feet (weights.terminal_com, terminal_support),
        # as the goal nears in position and yaw, whatever the stance: measured with them at every
        # distance, the walk ahead failed its solves 0.8 m from the goal
        finish = max(0.0, 1.0 - max(dist / tgt.finish_distance if tgt.finish_distance > 0 else 0.0, near_yaw))
        # where the CoM is to be at the horizon's end: as far towards the goal as the desired speed
        # takes it in the horizon, and no farther than the goal (weights.terminal_com)
        com = self.problem.X.get_np(chi, "com")[:2]
        to_goal = np.array([goal.x, goal.y]) - com
        d_com = float(np.linalg.norm(to_goal))
        reach = tgt.com_speed * self.problem.N * self.problem.dt + lead
        com_target = com + (to_goal * min(1.0, reach / d_com) if d_com > 1e-9 else 0.0)
        com_velocity = np.array([speed * direction[0], speed * direction[1], 0.0])   # (58)
        return References(centroid_target=target, foot_yaw=foot_yaw, foot_yaw_right=foot_yaw_right,
                          com_velocity=com_velocity,
                          capture_velocity=capture_velocity(tgt.capture_lead, self.settings.weights.com_velocity_axes,
                                                            com_velocity, yaw),
                          travel_yaw=travel_yaw, frame_rotation=Rz @ self.frame_standing, settle=settle,
                          com_target=com_target, finish=finish)


class Pace:
    """(58) over the walk: how far the CoM has fallen behind the asked speed |x'*| since the walk's
    start, towards the goal (targets.pace_lead).

    Each plan asks its last knot's CoM |x'*| T towards the goal (weights.terminal_com), from where
    the CoM is: a receding horizon that spends its first knots slowly, weight shift before the
    step, is asked the same again from there, and walks slower than asked. The lag is integrated
    over the cycles, |x'*| dt less the CoM's approach to the goal, kept within [0, pace_lead], and
    the horizon-end target is put that much farther: the CoM's mean velocity over the walk is
    then |x'*| where the feet can keep up, and its velocity at each knot still the report's (58)."""

    MEMORY = ("lag", "last_distance")

    def __init__(self, settings):
        self.settings = settings
        self.reset()

    def reset(self) -> None:
        self.lag = 0.0
        self.last_distance: float | None = None

    def lead(self, com_distance: float, elapsed: float) -> float:
        """The lead of this cycle: the CoM `com_distance` from the goal, `elapsed` seconds after the
        last cycle's state."""
        tgt = self.settings.targets
        if tgt.pace_lead <= 0.0:
            return 0.0
        speed = desired_speed(tgt, com_distance)
        if self.last_distance is not None:
            approach = self.last_distance - com_distance
            self.lag = min(max(self.lag + speed * elapsed - approach, 0.0), tgt.pace_lead)
        self.last_distance = com_distance
        return self.lag
