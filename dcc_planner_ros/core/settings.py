"""Typed planner settings, read once from a ROS 2 params file and validated.

One schema serves the command line and the node: every parameter is a field of
a frozen dataclass below, with its unit, its meaning and its admissible range
in the field's metadata. The params file has the ROS 2 layout::

    dcc_planner:
      ros__parameters:
        robot:
          name: icub
        weights:
          swing: 1000.0

Nested groups become dotted parameter names (``weights.swing``), exactly as
``rclpy`` flattens them, so the node declares the same names from the same
schema (:func:`iter_parameters`). Units are SI throughout.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, get_args, get_origin, get_type_hints

import yaml

NORMAL_KINDS = ("dcc", "hyperbolic", "classical")
"""The normal complementarity variants a params file may name (problem/complementarity.py has one each)."""
PLANAR_KINDS = ("tanh", "relaxed")
"""The planar complementarity variants a params file may name."""

NODE_NAME = "dcc_planner"
# the groups the node reads; walk.* and toy.* are the command line's (walk, demo, toy)
NODE_GROUPS = ("robot", "horizon", "contact", "limits", "weights", "targets", "solver", "node")
"""The node name under which parameters live in a params file."""



def _config_dir() -> Path:
    """The shipped params files and plans: beside the sources (a checkout, an editable install), else
    the installed share directory, ``<prefix>/share/dcc_planner_ros/config``, of a colcon install
    (its prefix on ``AMENT_PREFIX_PATH``) or of a wheel (``sys.prefix``)."""
    beside = Path(__file__).resolve().parents[2] / "config"
    if beside.is_dir():
        return beside
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        share = Path(prefix) / "share" / "dcc_planner_ros" / "config"
        if share.is_dir():
            return share
    return beside


CONFIG_DIR = _config_dir()


class SettingsError(ValueError):
    """A params file or a parameter value is wrong; the message names the key and the file."""


def param(default: Any, description: str, *, unit: str = "", lo: float | None = None,
          hi: float | None = None, choices: tuple[str, ...] | None = None,
          length: int | None = None) -> Any:
    """A settings field with its documentation and admissible values.

    ``lo``/``hi`` bound a number (or each element of a list of numbers),
    inclusive; ``choices`` restricts a string; ``length`` fixes a list's length.
    """
    meta = {"description": description, "unit": unit, "lo": lo, "hi": hi,
            "choices": choices, "length": length}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


# --------------------------------------------------------------------------- groups

ICUB_JOINTS = [
    "torso_pitch", "torso_roll", "torso_yaw",
    "l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow",
    "r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow",
    "l_hip_pitch", "l_hip_roll", "l_hip_yaw", "l_knee", "l_ankle_pitch", "l_ankle_roll",
    "r_hip_pitch", "r_hip_roll", "r_hip_yaw", "r_knee", "r_ankle_pitch", "r_ankle_roll",
]
ICUB_POSTURE = [
    0.0, 0.0, 0.0,
    -0.16, 0.4, 0.0, 0.5,
    -0.16, 0.4, 0.0, 0.5,
    0.3, 0.0, 0.0, -0.55, -0.25, 0.0,
    0.3, 0.0, 0.0, -0.55, -0.25, 0.0,
]


@dataclass(frozen=True)
class RobotSettings:
    """Which robot, which of its joints the planner moves, and its feet (report eqs. 25, 44)."""

    name: str = param("icub", "robot name, used in logs and summaries")
    urdf: str = param("icub_description/robots/icub.urdf",
                      "URDF path relative to example-robot-data's robots/ folder")
    joints: list = param(ICUB_JOINTS, "joints the planner moves (s); the others are locked at zero")
    posture: list = param(ICUB_POSTURE, "standing posture s* of the planned joints, in their order",
                          unit="rad", lo=-math.pi, hi=math.pi)
    left_foot_frame: str = param("l_sole", "frame of the left sole, z normal to the sole")
    right_foot_frame: str = param("r_sole", "frame of the right sole, z normal to the sole")
    foot_length: float = param(0.19, "length (x) of each foot's contact rectangle", unit="m",
                               lo=0.01, hi=1.0)
    foot_width: float = param(0.09, "width (y) of each foot's contact rectangle", unit="m",
                              lo=0.01, hi=1.0)
    foot_offset_x: float = param(0.03, "x of the rectangle's centre in the sole frame", unit="m",
                                 lo=-0.5, hi=0.5)
    orientation_frame: str = param("chest", "frame kept at its standing orientation (eq. 62)")


@dataclass(frozen=True)
class HorizonSettings:
    """The receding horizon's discretisation."""

    knots: int = param(20, "number of control intervals N in the horizon", lo=1, hi=200)
    dt: float = param(0.1, "duration of one interval", unit="s", lo=0.001, hi=1.0)
    interval_end: str = param("knot", "what an interval's rows and costs read at its end: 'knot', x_k+1; "
                                      "'prediction', x_k + dt f(x_k, u_k) (the stage form)",
                              choices=("knot", "prediction"))


@dataclass(frozen=True)
class ContactSettings:
    """Contact model: the complementarity variants and their parameters (eqs. 9, 14, 20-22, 29-31, 102)."""

    normal: str = param("dcc", "normal complementarity variant",
                        choices=NORMAL_KINDS)
    planar: str = param("tanh", "planar complementarity variant", choices=PLANAR_KINDS)
    points: str = param("kinematic", "contact points: 'kinematic', the joints' forward kinematics (44), "
                                     "planar condition per foot; 'states', tied by (44)",
                        choices=("kinematic", "states"))
    dcc_discretization: str = param("invariant", "how DCC (14) holds between knots: rate, difference, both_ends "
                                            "or invariant (complementarity.DCC_DISCRETIZATIONS)",
                                    choices=("rate", "difference", "both_ends", "invariant"))
    planar_gate: str = param("lowest", "which heights a foot's planar DCC (29)-(31) reads: 'start', the "
                                      "interval's first knot; 'lowest', the points lowest over the interval, "
                                      "at its first knot; 'interval', those points at the lower of its two "
                                      "knots (complementarity.foot_planar_dcc)",
                             choices=("start", "lowest", "interval"))
    friction_coefficient: float = param(0.3, "static friction coefficient mu (eq. 49)", lo=0.0, hi=2.0)
    dcc_gain: float = param(20.0, "DCC Baumgarte gain K_bs (eq. 14)", unit="1/s", lo=0.0, hi=1e4)
    dcc_epsilon: float = param(0.05, "DCC relaxation eps (eq. 14)", unit="N m/s", lo=0.0, hi=10.0)
    hyperbolic_scaling: float = param(500.0, "sech scaling k_h (eq. 20)", unit="1/m", lo=0.0, hi=1e5)
    hyperbolic_gain: float = param(250.0, "force decay gain K_fz (eq. 22)", unit="1/s", lo=0.0, hi=1e5)
    classical_epsilon: float = param(0.004, "relaxation eps of h n^T f <= eps (eq. 9)", unit="N m",
                                     lo=0.0, hi=10.0)
    planar_scaling: float = param(10.0, "tanh scaling k_t of the planar DCC (eq. 31)", unit="1/m",
                                  lo=0.0, hi=1e5)
    planar_epsilon: float = param(0.005, "relaxation eps_p of the relaxed planar condition (eq. 102)",
                                  unit="N m/s", lo=0.0, hi=10.0)
    max_force_rate: float = param(100.0, "bound M_f on each force-rate component (eq. 51)", unit="N/s",
                                  lo=0.0, hi=1e6)
    max_point_velocity: list = param([2.0, 2.0, 5.0], "bound M_v on the contact-point controls (x, y, z), "
                                     "eq. (50)", unit="m/s", lo=0.0, hi=100.0, length=3)


@dataclass(frozen=True)
class LimitSettings:
    """Whole-motion constraints and joint limits (eqs. 53-56, 72-75)."""

    min_feet_distance: float = param(0.13, "d_min: lateral distance of the left foot's mean point in the "
                                     "right foot's frame, no cross-steps (eq. 53), for parallel feet", unit="m",
                                     lo=0.0, hi=1.0)
    min_feet_distance_turned: float = param(0.13, "d_min of eq. (53) for feet whose headings differ by much more "
                                            "than feet_turn_scale; between, d_turned + (d_min - d_turned) "
                                            "exp(-(1 - cos dyaw) / (1 - cos feet_turn_scale))", unit="m",
                                            lo=0.0, hi=1.0)
    feet_turn_scale: float = param(0.3, "heading difference of the feet over which eq. (53)'s d_min falls "
                                   "from min_feet_distance towards min_feet_distance_turned (by 1/e at it)",
                                   unit="rad", lo=0.01, hi=3.0)
    max_feet_height_difference: float = param(0.04, "M_hf: bound on the feet's mean-point height "
                                              "difference (eq. 54)", unit="m", lo=0.0, hi=1.0)
    min_com_height: float = param(0.3, "x_zmin: lowest CoM height (eq. 55)", unit="m", lo=0.0, hi=3.0)
    max_angular_momentum: float = param(10.0, "M_hw: bound on each angular-momentum component (eq. 56)",
                                        unit="kg m^2/s", lo=0.0, hi=1e3)
    max_joint_velocity: float = param(2.0, "bound on each joint velocity u_s (the URDF's when lower)",
                                      unit="rad/s", lo=0.0, hi=100.0)
    max_base_velocity: float = param(1.0, "bound on each base linear velocity component v_B",
                                     unit="m/s", lo=0.0, hi=10.0)
    max_quaternion_rate: float = param(2.0, "bound on each quaternion-rate component u_rho", unit="1/s",
                                       lo=0.0, hi=100.0)
    terminal_foot_load: float = param(0.0, "each foot's normal load at the horizon's last knot at least "
                                           "this share of m|g|, the normal forces' sum within it of m|g|, "
                                           "the CoM's velocity within 5 cm/s and the angular momentum within "
                                           "0.5 kg m^2/s (an addition to the report, measured as an option; "
                                           "0: no such rows)", lo=0.0, hi=0.5)


@dataclass(frozen=True)
class WeightSettings:
    """Weights w of the cost (69); each term's equation in its description."""

    contact_centroid: float = param(1000.0, "Gamma_p: mean contact point towards its target (eq. 57); the "
                                            "authors published 100", unit="1/m^2", lo=0.0, hi=1e6)
    com_velocity: float = param(1.0, "Gamma_Gh^p: linear momentum towards m x'* (eq. 58)", lo=0.0, hi=1e6)
    com_velocity_axes: list = param([10.0, 0.1, 1.0], "per-axis weights W_v of eq. (58): along the "
                                    "direction of travel, across it, vertical", lo=0.0, hi=1e6, length=3)
    frame_orientation: float = param(90.0, "Gamma_frame: orientation frame towards its desired "
                                     "orientation, quaternion distance (eq. 62)", lo=0.0, hi=1e6)
    frame_orientation_growth: float = param(1.0, "the frame weight grows as exp(growth t/T) along the "
                                            "horizon, as in the authors' code", lo=0.0, hi=10.0)
    base_quaternion_rate: float = param(50.0, "Gamma_regu_rho: u_rho towards zero (eq. 63)", lo=0.0, hi=1e6)
    force_distribution: float = param(0.1, "Gamma_regf: each force near 1/n_p of its foot's total "
                                      "(eq. 64)", unit="1/N^2", lo=0.0, hi=1e6)
    joint_regularization: float = param(0.1, "Gamma_regs: s' + K_s (s - s*) towards zero (eq. 65)",
                                        lo=0.0, hi=1e6)
    joint_posture_gain: float = param(1.0, "K_s of eq. (65)", unit="1/s", lo=0.0, hi=1e3)
    swing: float = param(1000.0, "Gamma_swing: planar point motion only at swing height (eq. 66)",
                         lo=0.0, hi=1e7)
    ground_contact: float = param(10.0, "the contact points' heights near the goal, so that a foot lands "
                                        "(an addition to the report)", unit="1/m", lo=0.0, hi=1e7)
    support_centre: float = param(1000.0, "the CoM (x, y) over the mean contact point near the goal, to "
                                          "end on both feet (an addition)", unit="1/m^2",
                                  lo=0.0, hi=1e7)
    foot_yaw: float = param(2000.0, "Gamma_yaw: both feet towards the goal yaw (eq. 61)", lo=0.0, hi=1e7)
    terminal_capture: float = param(1e5, "the capture point over the centre of pressure at the last knot "
                                         "(an addition to the report)", unit="1/m^2", lo=0.0, hi=1e9)
    terminal_com: float = param(6e4, "the CoM (x, y) at the last knot at the horizon's travel, x_0 + |x'*| T "
                                     "towards the goal and capped there (an addition to the report)",
                                unit="1/m^2", lo=0.0, hi=1e9)
    terminal_support: float = param(6e4, "the CoM (x, y) at the last knot over the mean contact point "
                                         "(an addition to the report)", unit="1/m^2", lo=0.0, hi=1e9)
    point_velocity: float = param(1.0, "Gamma_regu_p: contact-point controls towards zero (eq. 67)",
                                  lo=0.0, hi=1e6)
    force_rate: float = param(1e-4, "Gamma_regu_f: force-rate controls towards zero (eq. 68)",
                              lo=0.0, hi=1e6)


@dataclass(frozen=True)
class TargetSettings:
    """References of the tasks and how the receding horizon moves them."""

    swing_height: float = param(0.02, "h*: desired swing height of the contact points (eq. 66)", unit="m",
                                lo=0.0, hi=0.5)
    com_speed: float = param(0.15, "|x'*|: desired CoM speed towards the target (eq. 58); the authors "
                                   "asked 0.05-0.07", unit="m/s", lo=0.0, hi=2.0)
    settle_distance: float = param(0.3, "distance to the goal within which ground_contact and "
                                        "support_centre fade in", unit="m", lo=0.0, hi=10.0)
    settle_yaw: float = param(0.5, "yaw error to the goal within which they fade in too (a turn in place "
                                   "steps)", unit="rad", lo=0.0, hi=3.2)
    settle_stance: float = param(0.1, "distance of the farther foot from its place in the standing stance at "
                                      "the goal within which the settle costs fade in too (0: not used; the "
                                      "last step in)", unit="m", lo=0.0, hi=10.0)
    finish_distance: float = param(1.0, "distance to the goal within which terminal_com and terminal_support "
                                        "fade in, within settle_yaw of its yaw too (0: at every distance)",
                                   unit="m", lo=0.0, hi=10.0)
    target_step: float = param(0.1, "how far ahead of the mean contact point its target is put each cycle "
                                    "(the authors' 0.1 m)", unit="m",
                               lo=0.0, hi=2.0)
    yaw_step: float = param(0.2, "how far towards the goal yaw the feet's and frame's yaw targets (eqs. "
                                 "61, 62) move each cycle", unit="rad",
                            lo=0.0, hi=3.2)
    foot_yaw_from: str = param("other", "what each foot's yaw target (eq. 61) is yaw_step ahead of: the feet's "
                                       "mean heading (mean) or the other foot's heading (other); the "
                                       "frame's (62) is always the mean's",
                               choices=("mean", "other"))
    slow_down_distance: float = param(0.2, "within this distance of the goal the desired CoM speed "
                                      "falls linearly to zero", unit="m", lo=0.0, hi=10.0)
    pace_lead: float = param(0.0, "the CoM's mean velocity over the walk at |x'*| (eq. 58 over the walk): the "
                                  "horizon-end CoM target (weights.terminal_com) is put ahead by the distance the "
                                  "CoM has fallen behind |x'*| t since the walk's start, at most this (0: not "
                                  "used)", unit="m", lo=0.0, hi=5.0)
    capture_lead: float = param(0.0, "the capture point at the last knot (weights.terminal_capture) this share "
                                     "of x'*/omega ahead of the centre of pressure: the plan ends walking on at "
                                     "(58)'s velocity (1), or at rest (0)", lo=0.0, hi=2.0)
    com_velocity_axes: str = param("heading", "W_v's axes (eq. 58): along and across the direction to the goal "
                                             "(travel) or the feet's yaw target (heading)",
                                   choices=("travel", "heading"))


@dataclass(frozen=True)
class SolverSettings:
    """Ipopt, as the authors ran it (the report's practical notes)."""

    tolerance: float = param(1e-3, "Ipopt tol", lo=1e-12, hi=1.0)
    constraint_tolerance: float = param(1e-4, "Ipopt constr_viol_tol", lo=1e-12, hi=1.0)
    max_iterations: int = param(1000, "Ipopt max_iter per solve (a cold start from standing takes 850-2300)",
                                lo=1, hi=100000)
    max_cpu_time: float = param(300.0, "Ipopt max_cpu_time per solve", unit="s", lo=0.01, hi=1e5)
    warm_max_cpu_time: float = param(60.0, "CPU-time budget of a warm cycle's solve, retry and recovery "
                                           "together",
                                     unit="s", lo=0.01, hi=1e5)
    hessian: str = param("exact", "Hessian of the Lagrangian (structured_nlp.py)",
                         choices=("gauss-newton", "exact", "limited-memory"))
    derivatives: str = param("structured", "structured (one interval's derivatives compiled to C) or "
                                           "casadi (the whole horizon, virtual machine)",
                             choices=("structured", "casadi"))
    linear_solver: str = param("mumps", "Ipopt's sparse linear solver", choices=("mumps",))
    acceptable_tolerance: float = param(1e-2, "Ipopt acceptable_tol: optimality accepted early (the "
                                        "authors used 1; feasibility is never relaxed)", lo=1e-12, hi=1e6)
    acceptable_iterations: int = param(5, "Ipopt acceptable_iter (the authors used 2)", lo=0, hi=1000)
    print_level: int = param(0, "Ipopt print_level", lo=0, hi=12)
    extra_ipopt_options: str = param("", "more Ipopt options, 'name=value' separated by ';'")
    warm_start: bool = param(True, "warm-start each cycle from the previous solution, shifted")
    warm_start_push: float = param(1e-6, "Ipopt warm_start_bound_push and mult/slack pushes (the "
                                   "authors' 1e-2 took 2-3x the iterations here)", lo=1e-12, hi=1.0)
    warm_start_mu: float = param(1e-4, "Ipopt mu_init of warm-started solves", lo=1e-12, hi=10.0)
    shift: str = param("feasible", "the warm start's new tail knots: hold (last knot repeated) or feasible "
                                   "(re-solved from the old last knot)", choices=("hold", "feasible"))
    tail_knots: int = param(2, "intervals of each tail solve of the feasible shift", lo=1, hi=50)
    tail_max_iterations: int = param(400, "Ipopt max_iter of the feasible shift's tail solve", lo=1, hi=10000)
    first_guess: str = param("standing", "the cold start's first guess: standing (its plan, then where "
                                            "it takes no step the lift-off continuation of a foot from it), "
                                            "or one foot's forces moved to the other; no footstep in either",
                             choices=("standing", "unload-left", "unload-right"))
    plan_library: str = param("shipped", "converged first plans to warm-start from: 'shipped' "
                                         "(config/plans), a folder, or '' for none")
    cold_start_relaxations: list = param([3.0, 1.0], "the cold start's continuation: relaxations scaled by "
                                                     "each factor in turn; the last must be 1", lo=1.0, hi=1e4)
    cold_start_last_relaxations: list = param([30.0, 10.0, 3.0, 1.0], "the cold start's last continuation, "
                                                                      "after the others and the mirrored guess failed",
                                              lo=1.0, hi=1e4)
    cold_start_mu: float = param(1e-2, "Ipopt mu_init of the cold start's continuation (it starts with the "
                                       "warm start's pushes, from a guess)", lo=1e-12, hi=10.0)
    cold_start_normal: str = param("dcc", "the normal variant whose cold plan starts the cold start of "
                                          "another configured variant", choices=NORMAL_KINDS)
    mode: str = param("converged", "a warm cycle: converged (Ipopt), checked (Ipopt stopped at the first "
                                   "feasible iterate that passes the plan checks) or rti (solver.rti_steps "
                                   "SQP steps, then Ipopt if infeasible)", choices=("converged", "checked", "rti"))
    rti_steps: int = param(5, "SQP steps of a warm cycle in solver.mode rti (full steps)", lo=1, hi=100)
    rti_qp: str = param("piqp", "the QP of rti: piqp (whole Hessian regularised) or hpipm (Riccati on the "
                                "stage form, core/solvers/stage_rti.py)", choices=("piqp", "hpipm"))
    recovery: str = param("cold-continuation", "after a failed warm solve: none, or the cold start's "
                                               "continuation from the shifted plan after the retry without "
                                               "multipliers, and within settle_distance of the goal from "
                                               "the standing guess",
                          choices=("none", "cold-continuation"))


@dataclass(frozen=True)
class ModeSearchSettings:
    """Ways out of a contact mode's local minimum when the walk stalls (planning/mode_search.py)."""

    enabled: bool = param(True, "when the walk stalls, also solve the cycle from a seed (the sliding-gate "
                                "continuation, or the library seed) and keep the cheaper plan that passes "
                                "the checks")
    stall_cycles: int = param(5, "cycles without progress towards the goal after which the search runs "
                                 "(and again after as many more), before the walk's first step", lo=1, hi=1000)
    stepping_stall_cycles: int = param(3, "the stall once a foot has been off the ground at a cycle's start "
                                          "(stall_cycles: before the walk's first step)", lo=1, hi=1000)
    retry_cycles: int = param(1, "cycles after a search that kept no plan before the next seed is tried "
                                 "(a kept plan waits stall_cycles)", lo=1, hi=1000)
    new_mode: bool = param(True, "a seed's plan is kept only if it changes the contact mode: it lifts a foot "
                                 "at an earlier knot than the cycle's plan, or one that plan keeps down")
    progress: float = param(0.01, "a fall of the distance to the goal that counts as progress", unit="m",
                            lo=0.0, hi=1.0)
    progress_yaw: float = param(0.02, "a fall of the yaw error that counts as progress", unit="rad",
                                lo=0.0, hi=3.2)
    library_seed: bool = param(True, "the first search of a stall solves the cycle from the shipped first "
                                     "plan of the nearest direction, moved under the robot, the second "
                                     "from its mirror image; the next ones through the sliding gate of "
                                     "each foot in turn")
    late_lift_off: int = param(4, "a stall's first search where the cycle's plan keeps both feet down and "
                                  "unloads neither under a tenth of the weight: the lift-off continuation of "
                                  "the foot less loaded at the horizon's end, from this many knots before it "
                                  "(0: not tried)", lo=0, hi=1000)
    slide: float = param(0.3, "the sliding gate of the seeded foot on the ground in the continuation "
                              "(complementarity.foot_planar_dcc)", lo=0.0, hi=1.0)
    slide_loads: list = param([0.5, 0.2, 0.1], "the continuation's steps: the seeded foot's load, as a share "
                                               "of the weight m|g|, over which its gate falls by e, in each "
                                               "solve before the configured problem", lo=1e-3, hi=10.0)


@dataclass(frozen=True)
class WalkSettings:
    """The receding-horizon loop, when a goal counts as reached, and what a plan may have at most, at
    and between knots: the walk's physics checks (planning/plan_checks.py)."""

    advance_knots: int = param(2, "knots the horizon advances per cycle", lo=1, hi=50)
    goal_tolerance: float = param(0.05, "mean contact point within this distance of the goal", unit="m",
                                  lo=0.0, hi=10.0)
    yaw_tolerance: float = param(0.1, "feet yaw within this of the goal yaw", unit="rad", lo=0.0, hi=3.2)
    max_cycles: int = param(200, "cycles before giving up", lo=1, hi=100000)
    settle_cycles: int = param(3, "cycles within tolerance, at rest, that count as reached", lo=1, hi=100)
    max_loaded_slip_speed: float = param(0.01, "a plan check: a loaded contact point's planar speed", unit="m/s",
                                         lo=0.0, hi=10.0)
    max_contact_product: float = param(0.02, "a plan check: h n^T f of a contact point (eq. 8), 2 N at 1 cm",
                                       unit="N m", lo=0.0, hi=100.0)
    max_com_error: float = param(1e-4, "a plan check: the CoM state off the joints' CoM (numeric Pinocchio)",
                                 unit="m", lo=0.0, hi=1.0)
    max_friction_violation: float = param(1e-3, "a plan check: |f_t| - mu f_n of a contact force (eq. 49)",
                                          unit="N", lo=0.0, hi=100.0)
    check_substeps: int = param(8, "samples per interval of the plan check between knots", lo=1, hi=1000)


@dataclass(frozen=True)
class NodeSettings:
    """The ROS 2 node: frames, input checks, failures, the log (node.py)."""

    world_frame: str = param("world", "frame of odometry poses, goals and every planned position")
    base_frame: str = param("root_link", "child frame of the odometry: the floating base")
    max_state_age: float = param(0.5, "joint states or odometry older than this, against the node's clock, "
                                 "are stale and not planned from (0: no check)", unit="s", lo=0.0, hi=1e6)
    contact_height: float = param(0.002, "an estimated contact point this close to the ground, carrying "
                                  "force in the previous plan, is put on the ground", unit="m", lo=0.0, hi=0.05)
    max_consecutive_failures: int = param(3, "failed solves in a row after which the node publishes the "
                                          "safe standing reference and walk gives up (planning_core)",
                                          lo=1, hi=1000)
    log: str = param("auto", "MCAP log of every input and output: a path, 'auto' (under $ROS_LOG_DIR or "
                             "~/.ros/log), or '' for none")
    status_period: float = param(1.0, "period of dcc_planner/status while waiting", unit="s",
                                 lo=0.01, hi=60.0)


@dataclass(frozen=True)
class ToySettings:
    """The falling point mass of the report's section 4 (eqs. 77-89)."""

    mass: float = param(0.2, "mass m", unit="kg", lo=1e-3, hi=100.0)
    initial_height: float = param(0.1, "initial height x0", unit="m", lo=0.0, hi=10.0)
    initial_velocity: float = param(0.0, "initial velocity v0", unit="m/s", lo=-10.0, hi=10.0)
    duration: float = param(1.0, "horizon length", unit="s", lo=0.01, hi=100.0)
    knots: int = param(100, "number of intervals", lo=2, hi=10000)
    max_force_rate: float = param(100.0, "bound M_uf on the contact-force rate (eq. 86)", unit="N/s",
                                  lo=0.0, hi=1e7)
    force_rate_weight: float = param(1e-2, "regularisation weight on u_f^2 beside min p^2",
                                     unit="1/s", lo=0.0, hi=1e3)


@dataclass(frozen=True)
class Settings:
    """Everything the planner reads from a params file."""

    robot: RobotSettings = field(default_factory=RobotSettings)
    horizon: HorizonSettings = field(default_factory=HorizonSettings)
    contact: ContactSettings = field(default_factory=ContactSettings)
    limits: LimitSettings = field(default_factory=LimitSettings)
    weights: WeightSettings = field(default_factory=WeightSettings)
    targets: TargetSettings = field(default_factory=TargetSettings)
    solver: SolverSettings = field(default_factory=SolverSettings)
    mode_search: ModeSearchSettings = field(default_factory=ModeSearchSettings)
    walk: WalkSettings = field(default_factory=WalkSettings)
    node: NodeSettings = field(default_factory=NodeSettings)
    toy: ToySettings = field(default_factory=ToySettings)

    def replace(self, **dotted: Any) -> "Settings":
        """A copy with some values changed, by dotted name: ``s.replace(**{"contact.normal": "dcc"})``."""
        flat = dict(flatten(self))
        for key, value in dotted.items():
            if key not in flat:
                raise SettingsError(f"unknown parameter '{key}'")
            flat[key] = value
        return settings_from_flat(flat, source="<replace>")


# --------------------------------------------------------------------------- schema walk

@dataclass(frozen=True)
class ParameterSpec:
    """One leaf of the schema: dotted name, Python type, default and documentation."""

    name: str
    type: type
    element_type: type | None
    default: Any
    description: str
    unit: str
    lo: float | None
    hi: float | None
    choices: tuple[str, ...] | None
    length: int | None


def _list_element_type(spec_default: list) -> type:
    if spec_default and all(isinstance(v, str) for v in spec_default):
        return str
    if spec_default and all(isinstance(v, bool) for v in spec_default):
        return bool
    if spec_default and all(isinstance(v, int) and not isinstance(v, bool) for v in spec_default):
        return int
    return float


def iter_parameters(cls: type = Settings, prefix: str = "") -> Iterator[ParameterSpec]:
    """Every leaf parameter of the schema, in declaration order."""
    hints = get_type_hints(cls)
    defaults = cls()
    for f in dataclasses.fields(cls):
        name = f"{prefix}{f.name}"
        typ = hints[f.name]
        if dataclasses.is_dataclass(typ):
            yield from iter_parameters(typ, prefix=name + ".")
            continue
        default = getattr(defaults, f.name)
        base = get_origin(typ) or typ
        element = None
        if base is list:
            args = get_args(typ)
            element = args[0] if args else _list_element_type(default)
        m = f.metadata
        yield ParameterSpec(name, base, element, default, m["description"], m["unit"],
                            m["lo"], m["hi"], m["choices"], m["length"])


PARAMETERS: dict[str, ParameterSpec] = {p.name: p for p in iter_parameters()}


def flatten(settings: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted name, value) for every leaf of a settings object."""
    for f in dataclasses.fields(settings):
        value = getattr(settings, f.name)
        if dataclasses.is_dataclass(value):
            yield from flatten(value, prefix=f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", value


def _type_name(t: type) -> str:
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false",
            list: "a list"}.get(t, t.__name__)


def check_value(spec: ParameterSpec, value: Any, source: str) -> Any:
    """The value converted to the parameter's type, or SettingsError naming key and source."""
    where = f"{source}: parameter '{spec.name}'"

    def scalar(t: type, v: Any, what: str) -> Any:
        if t is float:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise SettingsError(f"{where}: {what} must be {_type_name(float)}, got {v!r}")
            v = float(v)
            if not math.isfinite(v):
                raise SettingsError(f"{where}: {what} must be finite, got {v!r}")
        elif t is int:
            if isinstance(v, bool) or not isinstance(v, int):
                raise SettingsError(f"{where}: {what} must be {_type_name(int)}, got {v!r}")
        elif t is bool:
            if not isinstance(v, bool):
                raise SettingsError(f"{where}: {what} must be {_type_name(bool)}, got {v!r}")
        elif t is str:
            if not isinstance(v, str):
                raise SettingsError(f"{where}: {what} must be {_type_name(str)}, got {v!r}")
            if spec.choices is not None and v not in spec.choices:
                raise SettingsError(f"{where}: {v!r} is not one of {', '.join(spec.choices)}")
        if t in (float, int):
            if spec.lo is not None and v < spec.lo or spec.hi is not None and v > spec.hi:
                raise SettingsError(
                    f"{where}: {what} {v!r} is outside [{spec.lo}, {spec.hi}]"
                    + (f" {spec.unit}" if spec.unit else ""))
        return v

    if spec.type is list:
        if isinstance(value, tuple):
            value = list(value)
        if not isinstance(value, list):
            raise SettingsError(f"{where}: must be a list, got {value!r}")
        if spec.length is not None and len(value) != spec.length:
            raise SettingsError(f"{where}: must have {spec.length} elements, got {len(value)}")
        return [scalar(spec.element_type, v, f"element {i}") for i, v in enumerate(value)]
    return scalar(spec.type, value, "value")


def _nest(flat: Mapping[str, Any], cls: type = Settings, prefix: str = "") -> Any:
    hints = get_type_hints(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(hints[f.name]):
            kwargs[f.name] = _nest(flat, hints[f.name], name + ".")
        elif name in flat:
            kwargs[f.name] = flat[name]
    return cls(**kwargs)


def _check_consistency(s: Settings, source: str) -> None:
    """Checks that involve more than one parameter."""
    if len(s.robot.posture) != len(s.robot.joints):
        raise SettingsError(
            f"{source}: parameter 'robot.posture' has {len(s.robot.posture)} values but "
            f"'robot.joints' names {len(s.robot.joints)} joints")
    if len(set(s.robot.joints)) != len(s.robot.joints):
        dup = sorted({j for j in s.robot.joints if s.robot.joints.count(j) > 1})
        raise SettingsError(f"{source}: parameter 'robot.joints' repeats {', '.join(dup)}")
    if s.solver.rti_qp == "hpipm" and s.horizon.interval_end != "prediction":
        raise SettingsError(f"{source}: parameter 'solver.rti_qp' hpipm takes the stage form: set "
                            "'horizon.interval_end' to prediction")
    if s.solver.hessian == "gauss-newton" and s.solver.derivatives != "structured":
        raise SettingsError(f"{source}: parameter 'solver.hessian' gauss-newton needs 'solver.derivatives' "
                            "structured (the residuals' Jacobian is the compiled interval's)")
    for name in ("cold_start_relaxations", "cold_start_last_relaxations"):
        factors = getattr(s.solver, name)
        # the continuation ends at the problem itself: a last factor above 1 would leave the first
        # plan a solution of a relaxed problem
        if not factors or factors[-1] != 1.0:
            raise SettingsError(f"{source}: parameter 'solver.{name}' must end with 1 (the problem itself), "
                                f"got {factors!r}")


def settings_from_flat(flat: Mapping[str, Any], source: str = "<parameters>") -> Settings:
    """Settings from dotted names to values; unknown names, wrong types and ranges are errors."""
    checked = {}
    for key, value in flat.items():
        spec = PARAMETERS.get(key)
        if spec is None:
            raise SettingsError(f"{source}: unknown parameter '{key}'")
        checked[key] = check_value(spec, value, source)
    s = _nest(checked)
    _check_consistency(s, source)
    return s


def _flatten_mapping(m: Mapping[str, Any], prefix: str, source: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in m.items():
        if not isinstance(k, str):
            raise SettingsError(f"{source}: key {k!r} under '{prefix or 'ros__parameters'}' is not a name")
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten_mapping(v, name + ".", source))
        else:
            out[name] = v
    return out


def load_settings(path: str | Path) -> Settings:
    """Read and validate a params file (``dcc_planner: {ros__parameters: ...}``)."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SettingsError(f"{source}: cannot read the params file ({e.strerror})") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise SettingsError(f"{source}: not valid YAML ({e})") from None
    if not isinstance(doc, Mapping):
        raise SettingsError(f"{source}: expected '{NODE_NAME}: {{ros__parameters: ...}}' at the top")
    # ROS 2 params files may address the node by its name, its fully qualified name, or a wildcard.
    keys = [k for k in doc if isinstance(k, str) and k.strip("/") in (NODE_NAME, "**", "*")
            or isinstance(k, str) and k.endswith("/" + NODE_NAME)]
    others = [k for k in doc if k not in keys]
    if others:
        raise SettingsError(f"{source}: unknown top-level key '{others[0]}' (expected '{NODE_NAME}')")
    if not keys:
        raise SettingsError(f"{source}: no '{NODE_NAME}' section")
    flat: dict[str, Any] = {}
    for k in keys:
        section = doc[k]
        if not isinstance(section, Mapping) or set(section) != {"ros__parameters"}:
            raise SettingsError(f"{source}: '{k}' must hold exactly one key, 'ros__parameters'")
        params = section["ros__parameters"]
        if params is None:
            continue
        if not isinstance(params, Mapping):
            raise SettingsError(f"{source}: '{k}.ros__parameters' must be a mapping")
        flat.update(_flatten_mapping(params, "", source))
    flat.pop("use_sim_time", None)  # a standard ROS parameter, read by the node itself
    return settings_from_flat(flat, source)


def robot_config_path(robot: str) -> Path:
    """The shipped params file of a robot by name (``config/<robot>.yaml``)."""
    path = CONFIG_DIR / f"{robot}.yaml"
    if not path.is_file():
        try:  # installed with colcon: share/dcc_planner_ros/config
            from ament_index_python.packages import get_package_share_directory
            path = Path(get_package_share_directory("dcc_planner_ros")) / "config" / f"{robot}.yaml"
        except Exception:  # noqa: BLE001 - any failure means: not there
            pass
    if not path.is_file():
        known = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))
        raise SettingsError(f"unknown robot '{robot}' (no config/{robot}.yaml; known: {', '.join(known)})")
    return path


def load_robot_settings(robot: str = "icub", params: str | Path | None = None) -> Settings:
    """Settings of a robot by name, or from an explicit params file."""
    return load_settings(params if params is not None else robot_config_path(robot))


def to_commented_params_yaml(settings: Settings, header: str = "") -> str:
    """A params file of these settings, each parameter with its meaning and unit as a comment."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()]
    # '/**': every node reads it, renamed or namespaced (a file keyed by the node's name is read too)
    lines += ["/**:", "  ros__parameters:"]
    group = None
    for key, value in flatten(settings):
        g, leaf = key.split(".", 1)
        if g != group:
            group = g
            lines.append(f"    {g}:")
        spec = PARAMETERS[key]
        note = spec.description + (f" [{spec.unit}]" if spec.unit else "")
        if spec.choices:
            note += f" ({' | '.join(spec.choices)})"
        lines.append(f"      # {note}")
        text = yaml.safe_dump({leaf: value}, default_flow_style=True, width=10_000).strip()
        lines.append(f"      {text[1:-1]}")
    return "\n".join(lines) + "\n"
