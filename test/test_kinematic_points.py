"""Contact points as functions of the joints (contact.points: kinematic, docs/design.md).

The points and their velocities are the forward kinematics and its Jacobian, so (44) holds by
construction; the tanh planar condition (29)-(31) is imposed once per foot, on its planar twist at
its lowest points. Checked here on one interval: the equality rows have full rank where the
points-as-states rows do not, a loaded foot cannot slide, an unloaded one can lift and move; and
with the planar gate read over the interval (contact.planar_gate), a foot rolling onto its toes
pivots about them and a landing foot does not slide.
"""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from dcc_planner_ros.core.problem.ocp import DCCProblem
from dcc_planner_ros.core.planning.planner_state import standing_forces, standing_state, state_from_configuration
from dcc_planner_ros.core.model.symbolic_model import rotation_from_quat

LIFT = 0.01      # m


def two_knot_problem(icub, icub_settings, icub_symbolic, points="kinematic"):
    """A two-interval problem with CasADi's own derivatives: nothing to compile."""
    settings = icub_settings.replace(**{"contact.points": points, "horizon.knots": 2,
                                        "solver.derivatives": "casadi"})
    return DCCProblem(icub, settings, icub_symbolic)


@pytest.fixture(scope="module")
def kinematic(icub, icub_settings, icub_symbolic):
    return two_knot_problem(icub, icub_settings, icub_symbolic)


def euler(P, chi, u):
    """The state one interval on under u (the problem's forward Euler step)."""
    return chi + P.dt * np.asarray(P.dynamics(chi, u)).ravel()


def base_velocity(P, chi, v_world):
    """v_B (base frame, eq. 41) of a world velocity of the base."""
    R = np.asarray(ca.DM(rotation_from_quat(ca.DM(P.X.get_np(chi, "rho")))))
    return R.T @ np.asarray(v_world, dtype=float)


def rows(P, name, g):
    """A row group of the interval's block (problem/rows.py)."""
    return np.asarray(g).ravel()[P.g_slices[name]]


def planar_rows(P, g):
    """The feet's planar rows (3 per foot, left first): after the momentum (46) rows."""
    return np.asarray(g).ravel()[P.rows.of("planar_dcc")]


def lifted_left_foot(P, chi, lift=LIFT):
    """The standing state with the left leg's joints moved so that the left sole is `lift` higher,
    flat and above the same place (Gauss-Newton on the left foot's points), its forces moved to
    the right foot."""
    return posed_left_foot(P, chi, lambda points: points + np.array([[0.0], [0.0], [lift]]))


def posed_left_foot(P, chi, move):
    """The standing state with the left leg's joints moved so that the left foot's points (3 x 4)
    are at move(points) (Gauss-Newton on them), its forces moved to the right foot."""
    X, sym = P.X, P.sym
    p_B, rho, s0 = (X.get_np(chi, k) for k in ("p_B", "rho", "s"))
    left = P.feet_index["left"]
    legs = [i for i, j in enumerate(P.robot.joint_names) if j.startswith("l_") and ("hip" in j or "knee" in j
                                                                                  or "ankle" in j)]
    s_sym = ca.SX.sym("s", P.n)
    pts = ca.vec(sym.contact_positions(ca.DM(p_B), ca.DM(rho), s_sym)[:, left])
    fk = ca.Function("fk", [s_sym], [pts, ca.jacobian(pts, s_sym)[:, legs]])
    target = np.asarray(move(np.asarray(fk(s0)[0]).reshape(len(left), 3).T)).T.ravel()
    s = s0.copy()
    for _ in range(20):
        r, J = (np.asarray(v) for v in fk(s))
        s[legs] -= np.linalg.lstsq(J, r.ravel() - target, rcond=None)[0]
    points = np.asarray(sym.contact_positions(p_B, rho, s))
    com = np.asarray(sym.com(p_B, rho, s)).ravel()
    right = P.feet_index["right"]
    f = np.zeros((3, P.nc))
    f[:, right] = standing_forces(P, points[:, right], com)
    return state_from_configuration(P, p_B, rho, s, forces=f), s0, s


def test_points_and_velocities_are_the_kinematics(kinematic, icub):
    P = kinematic
    assert "p" not in P.X.slices and "u_p" not in P.U.slices
    assert (P.nx, P.nu) == (3 * P.nc + 6 + 3 + 3 + 4 + P.n, 3 * P.nc + 6 + 3 + 4 + P.n)
    chi = standing_state(P)
    rng = np.random.default_rng(1)
    X = P.X
    chi[X.slices["s"]] += 0.1 * rng.normal(size=P.n)
    q = icub.pin_configuration(X.get_np(chi, "p_B"), X.get_np(chi, "rho"), X.get_np(chi, "s"))
    assert np.abs(P.points(chi).T - icub.contact_positions(q)).max() < 1e-12          # (44), Pinocchio
    u = 0.3 * rng.normal(size=P.nu)
    P.U.set_np(u, "u_rho", np.zeros(4))          # the quaternion stays a unit one, as Pinocchio's
    moved = euler(P, chi, u)
    q1 = icub.pin_configuration(X.get_np(moved, "p_B"), X.get_np(moved, "rho"), X.get_np(moved, "s"))
    # a point's velocity over an interval is its displacement between the knots, as for points that
    # are states, p_k+1 = p_k + dt p' (38)
    still = standing_state(P)
    chis, us = np.array([still, still, chi, moved]), np.array([np.zeros(P.nu), np.zeros(P.nu), u])
    V = P.point_velocities(chis, us)
    assert np.abs(V[0]).max() < 1e-12, "standing still"
    assert np.abs(V[2] - (icub.contact_positions(q1).T - icub.contact_positions(q).T) / P.dt).max() < 1e-6
    assert np.array_equal(P.points(chis)[2], P.points(chi))


def test_equality_rows_have_full_rank_standing(icub, icub_settings, icub_symbolic, kinematic,
                                               standing_references):
    """At the standing start, the Jacobian of one interval's equality rows (dynamics, knot equalities,
    momentum and the planar rows) in its free variables (U_0, chi_1): the points-as-states rows
    lose rank (8 planar rows per foot for 3 degrees of freedom), the kinematic ones do not."""
    smallest = {}
    for name, P in (("states", two_knot_problem(icub, icub_settings, icub_symbolic, "states")),
                    ("kinematic", kinematic)):
        chi = standing_state(P)
        refs = standing_references(P, chi).vector()
        u, x1 = ca.SX.sym("u", P.nu), ca.SX.sym("x1", P.nx)
        g = P.interval(chi, u, x1, refs, P.knot_weights[0])[0]
        n_eq = P.g_slices["interval_equalities"].stop
        J = ca.Function("J", [u, x1], [ca.jacobian(g[:n_eq], ca.vertcat(u, x1))])(np.zeros(P.nu), chi)
        smallest[name] = np.linalg.svd(np.asarray(J), compute_uv=False).min()
    assert smallest["states"] < 1e-9, smallest
    assert smallest["kinematic"] > 1e-3, smallest


def test_a_loaded_foot_cannot_slide(kinematic, standing_references):
    P = kinematic
    chi = standing_state(P)
    refs = standing_references(P, chi).vector()
    u = np.zeros(P.nu)
    still = planar_rows(P, P.interval(chi, u, euler(P, chi, u), refs, P.knot_weights[0])[0])
    assert np.abs(still).max() < 1e-12
    # the whole robot moving forward at 0.1 m/s, joints still: both loaded feet slide
    P.U.set_np(u, "v_B", base_velocity(P, chi, [0.1, 0.0, 0.0]))
    for u_foot in (np.zeros((3, 2)), np.full((3, 2), 2.0)):      # whatever the twist control (50)
        P.U.set_np(u, "u_foot", u_foot)
        g = planar_rows(P, P.interval(chi, u, euler(P, chi, u), refs, P.knot_weights[0])[0])
        assert g[[0, 3]] == pytest.approx([0.1, 0.1], abs=1e-9), "the planar rows see the slide"


def test_an_unloaded_foot_can_lift_and_move_a_loaded_one_cannot_lift(kinematic, standing_references):
    P = kinematic
    X, U = P.X, P.U
    chi = standing_state(P)
    refs = standing_references(P, chi).vector()
    lifted, s0, s1 = lifted_left_foot(P, chi)
    left, n_c = P.feet_index["left"], P.nc
    assert P.points(lifted)[2, left] == pytest.approx([LIFT] * 4, abs=1e-6)
    # the left foot rising LIFT in one interval, joints only
    u = np.zeros(P.nu)
    U.set_np(u, "u_s", (s1 - s0) / P.dt)
    comp_ub = P.g_block_ub[P.g_slices["complementarity"]]

    def comp(start):
        return rows(P, "complementarity", P.interval(start, u, lifted, refs, P.knot_weights[0])[0]) - comp_ub

    unloaded_start = chi.copy()
    X.set_np(unloaded_start, "f", X.get_np(lifted, "f"))
    assert comp(unloaded_start)[left].max() <= 1e-9, "an unloaded foot may lift (14)"
    loaded = comp(chi)
    assert loaded[left].min() > 1.0, "a loaded foot may not lift: h' f_z + h u_fz + K h f_z > eps (14)"
    # up there, the foot may move in the plane: 5 cm/s forward is within the gated twist control
    X.set_np(lifted, "h", np.zeros(6))
    u = np.zeros(P.nu)
    U.set_np(u, "v_B", base_velocity(P, lifted, [0.05, 0.0, 0.0]))
    gate = np.tanh(P.settings.contact.planar_scaling * LIFT)
    U.set_np(u, "u_foot", np.array([[0.05 / gate, 0.0, 0.0], [0.0, 0.0, 0.0]]).T)
    g = planar_rows(P, P.interval(lifted, u, euler(P, lifted, u), refs, P.knot_weights[0])[0])
    assert np.abs(g[:3]).max() < 1e-5, "the lifted foot slides under its twist control"
    assert 0.05 / gate <= P.u_ub[U.slices["u_foot"]][0]
    assert g[3] == pytest.approx(0.05, abs=1e-9), "the loaded right foot still may not"


def test_the_sliding_gate_lets_an_unloaded_foot_slide_and_no_loaded_one(kinematic, standing_references):
    """The mode search's continuation (complementarity.foot_planar_dcc, refs.slide): with the gate
    relaxed, a foot on the ground that carries no load may slide under its twist control; the loaded
    one still may not; with the gate at 0, as configured, neither may."""
    P = kinematic
    X, U = P.X, P.U
    chi = standing_state(P)
    left, right = P.feet_index["left"], P.feet_index["right"]
    points = P.points(chi)
    com = X.get_np(chi, "com")
    f = np.zeros((3, P.nc))
    f[:, right] = standing_forces(P, points[:, right], com)      # the left foot down, unloaded
    X.set_np(chi, "f", f)
    slide = 0.3
    u = np.zeros(P.nu)
    U.set_np(u, "v_B", base_velocity(P, chi, [0.1, 0.0, 0.0]))   # both feet sliding 0.1 m/s forward
    U.set_np(u, "u_foot", np.array([[0.1 / slide, 0.0, 0.0], [2.0, 0.0, 0.0]]).T)
    for gate, (g_left, g_right) in ((slide, (0.0, 0.1)), (0.0, (0.1, 0.1))):
        refs = dataclasses.replace(standing_references(P, chi), slide=(gate, 0.0), slide_load=14.0).vector()
        g = planar_rows(P, P.interval(chi, u, euler(P, chi, u), refs, P.knot_weights[0])[0])
        assert g[[0, 3]] == pytest.approx([g_left, g_right], abs=1e-6), f"slide {gate}"


def test_a_foot_landing_within_an_interval_may_not_slide_while_it_lands(icub, icub_settings, icub_symbolic,
                                                                      standing_references):
    """The planar gate over the whole interval (contact.planar_gate: interval): a foot 1 cm up at an
    interval's start and on the ground at its end is gated by its height at the end, so it may not
    move in the plane while it lands, whatever its twist control; read at the start, a twist control
    within its bound (50) lets it slide 5 cm/s onto the ground."""
    interval, start = (two_knot_problem(icub, icub_settings.replace(**{"contact.planar_gate": gate}), icub_symbolic)
                       for gate in ("interval", "start"))
    for P, slides in ((interval, False), (start, True)):
        X, U = P.X, P.U
        chi = standing_state(P)
        refs = standing_references(P, chi).vector()
        lifted, _, _ = lifted_left_foot(P, chi)
        landed = chi.copy()                               # on the ground 5 mm further forward
        X.set_np(landed, "p_B", X.get_np(chi, "p_B") + [0.005, 0.0, 0.0])
        X.set_np(landed, "f", X.get_np(lifted, "f"))
        left = P.feet_index["left"]
        speed = (P.points(landed)[0, left] - P.points(lifted)[0, left]).mean() / P.dt
        assert speed == pytest.approx(0.05, abs=2e-3)
        gate = np.tanh(P.settings.contact.planar_scaling * LIFT)
        u = np.zeros(P.nu)
        U.set_np(u, "u_foot", np.array([[speed / gate, 0.0, 0.0], [0.0, 0.0, 0.0]]).T)
        assert speed / gate <= P.u_ub[U.slices["u_foot"]][0]
        g = planar_rows(P, P.interval(lifted, u, landed, refs, P.knot_weights[0])[0])
        if slides:
            assert abs(g[0]) < 1e-3 * speed, "read at the start, the landing foot's twist is allowed"
        else:
            assert g[0] == pytest.approx(speed, rel=1e-3), "over the interval, the landing foot may not slide"


def test_a_foot_rolling_onto_its_toes_may_pivot_about_them_not_slide_them(icub, icub_settings, icub_symbolic,
                                                                         standing_references):
    """The lowest points over the interval (contact.planar_gate: lowest): a flat foot that pitches
    0.3 rad about its toes within one interval keeps its toes where they were, and the rows hold the
    toes; read at the start, where the four points are equally low, they hold the foot's centroid,
    which the pitch moves (the heel comes forward), so the plan must slide the toes back instead."""
    lowest, start = (two_knot_problem(icub, icub_settings.replace(**{"contact.planar_gate": gate}), icub_symbolic)
                     for gate in ("lowest", "start"))
    left = start.feet_index["left"]
    front = [i for i, j in enumerate(left) if "front" in start.robot.contact_points[j].name]
    assert len(front) == 2

    def pitch_about_toes(points, angle=0.3):
        a, b = points[:, front[0]], points[:, front[1]]
        axis = (b - a) / np.linalg.norm(b - a)
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K     # Rodrigues
        moved = a[:, None] + R @ (points - a[:, None])
        return moved if moved[2].max() > 0 else a[:, None] + R.T @ (points - a[:, None])

    for P, holds_toes in ((lowest, True), (start, False)):
        chi = standing_state(P)
        refs = standing_references(P, chi).vector()
        rolled, _, _ = posed_left_foot(P, chi, pitch_about_toes)
        p0, p1 = P.points(chi)[:, left], P.points(rolled)[:, left]
        assert np.abs(p1[:, front] - p0[:, front]).max() < 1e-6, "the toes stay put"
        assert p1[2].max() > 0.02, "the heel is up"
        g = planar_rows(P, P.interval(chi, np.zeros(P.nu), rolled, refs, P.knot_weights[0])[0])
        centroid_speed = np.linalg.norm((p1[:2] - p0[:2]).mean(axis=1)) / P.dt
        if holds_toes:
            assert np.abs(g[:2]).max() < 1e-4 * centroid_speed, "the toes are held, and they do not move"
        else:
            assert np.linalg.norm(g[:2]) == pytest.approx(centroid_speed, rel=1e-3), "the centroid is held"
