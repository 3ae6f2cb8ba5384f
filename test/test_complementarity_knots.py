"""Each normal complementarity variant, as discretized in the whole-body problem, keeps a loaded
contact point on the ground over one interval, the horizon's last included; an unloaded one may lift.

Read at an interval's start, the classical (9) and hyperbolic (21) conditions left the last knot's
state free: every classical and hyperbolic plan of a walk lifted both feet 1 cm at the last knot
with the weight still on them (complementarity.STATE_AT_INTERVAL_END).

The points here are states (contact.points: states), so that one point can be moved alone; with
points of the joints, test_kinematic_points.py asks the same of a whole foot.
"""

import numpy as np
import pytest

from dcc_planner_ros.core.problem.complementarity import STATE_AT_INTERVAL_END
from dcc_planner_ros.core.problem.ocp import DCCProblem
from dcc_planner_ros.core.problem.layout import References
from dcc_planner_ros.core.planning.receding_horizon import RecedingHorizonPlanner
from dcc_planner_ros.core.model.contact_state import point_load_threshold
from dcc_planner_ros.core.planning.plan_library import PLANS_DIR, PlanLibrary
from dcc_planner_ros.core.planning.planner_state import standing_state

LIFT = 0.01      # m, over one interval


@pytest.mark.parametrize("kind", ["dcc", "hyperbolic", "classical"])
def test_a_loaded_point_cannot_leave_the_ground_in_one_interval(icub, icub_settings, icub_symbolic, kind):
    # a two-knot horizon, CasADi's own derivatives: nothing to compile; the interval is the last one
    settings = icub_settings.replace(**{"contact.normal": kind, "horizon.knots": 2, "contact.points": "states",
                                        "solver.derivatives": "casadi"})
    P = DCCProblem(icub, settings, icub_symbolic)
    X, U = P.X, P.U
    chi = standing_state(P)
    f = X.get_np(chi, "f")
    assert f[2].min() > 10.0, "every point carries load standing"
    refs = References(centroid_target=X.get_np(chi, "p")[:2].mean(axis=1), foot_yaw=0.0,
                      com_velocity=np.zeros(3), travel_yaw=0.0, frame_rotation=np.eye(3))
    normal = P.rows.of("normal")               # one row per point (9), (14), (21)
    ub = P.g_block_ub[normal]

    def comp_rows(point, unload):
        """The interval's normal-complementarity rows when `point` rises LIFT during it."""
        x0 = chi.copy()
        f0 = X.get_np(x0, "f").copy()
        if unload:
            f0[:, point] = 0.0
            X.set_np(x0, "f", f0)
        u = np.zeros(P.nu)
        up = U.get_np(u, "u_p").copy()
        up[2, point] = LIFT / P.dt
        U.set_np(u, "u_p", up)
        x1 = x0.copy()
        p1 = X.get_np(x1, "p").copy()
        p1[2, point] += LIFT
        X.set_np(x1, "p", p1)
        g, _ = P.interval(x0, u, x1, refs.vector(), P.knot_weights[-1])
        return np.asarray(g).ravel()[normal]

    loaded = comp_rows(0, unload=False)
    assert loaded[0] > ub[0] + 1e-3, f"{kind}: a point carrying {f[2, 0]:.0f} N lifted {LIFT} m in one interval"
    assert np.all(loaded[1:] <= ub[1:] + 1e-9), "the points that stay down satisfy their condition"
    unloaded = comp_rows(0, unload=True)
    assert unloaded[0] <= ub[0] + 1e-9, f"{kind}: an unloaded point may lift"
    # which state the condition reads (the interval's end for the classical and hyperbolic variants)
    assert STATE_AT_INTERVAL_END[kind] == (kind != "dcc")


# One interval of a walk's turn (measured): a point 0.3 mm up with 0.24 N rose to 7.6 mm
# while its force rose to 10.2 N, h n^T f = 0.078 N m at the next knot, 30 times eps / K_bs.
GAP_START = (3e-4, 0.24)                  # h [m], n^T f [N] at the interval's start
GAP_END = (7.6e-3, 10.2)                  # at its end


@pytest.mark.parametrize("discretization", ["difference", "rate", "both_ends"])
def test_dcc_difference_bounds_the_product_at_the_next_knot(icub, icub_settings, icub_symbolic, discretization):
    """DCC (14) as a bound on the rate at the interval's start lets the product jump between knots by
    the Euler cross term dt^2 h' (n^T f)'; on the product's finite difference it does not."""
    settings = icub_settings.replace(**{"contact.normal": "dcc", "contact.dcc_discretization": discretization,
                                        "horizon.knots": 2, "contact.points": "states",
                                        "solver.derivatives": "casadi"})
    P = DCCProblem(icub, settings, icub_symbolic)
    X, U = P.X, P.U
    dt = P.dt
    assert P.dcc_difference == (discretization == "difference")
    assert P.dcc_both_ends == (discretization == "both_ends")
    chi = standing_state(P)
    refs = References(centroid_target=X.get_np(chi, "p")[:2].mean(axis=1), foot_yaw=0.0,
                      com_velocity=np.zeros(3), travel_yaw=0.0, frame_rotation=np.eye(3))
    p0, f0 = X.get_np(chi, "p").copy(), X.get_np(chi, "f").copy()
    p0[2, 0], f0[:, 0] = GAP_START[0], [0.0, 0.0, GAP_START[1]]
    X.set_np(chi, "p", p0)
    X.set_np(chi, "f", f0)
    u = np.zeros(P.nu)
    up, uf = U.get_np(u, "u_p").copy(), U.get_np(u, "u_f").copy()
    up[2, 0] = (GAP_END[0] - GAP_START[0]) / dt
    uf[2, 0] = (GAP_END[1] - GAP_START[1]) / dt
    U.set_np(u, "u_p", up)
    U.set_np(u, "u_f", uf)
    x1 = np.asarray(chi + dt * np.asarray(P.dynamics(chi, u)).ravel())   # the Euler step (multiple shooting)
    p1, f1 = X.get_np(x1, "p"), X.get_np(x1, "f")
    phi0, phi1 = GAP_START[0] * GAP_START[1], p1[2, 0] * f1[2, 0]
    assert phi1 == pytest.approx(GAP_END[0] * GAP_END[1], rel=1e-9)
    g, _ = P.interval(chi, u, x1, refs.vector(), P.knot_weights[-1])
    point_rows = [P.rows.of("normal")[0]] + ([P.rows.of("normal_interval_end")[0]] if discretization == "both_ends"
                                             else [])                   # point 0's rows (14)
    g, ubs = np.asarray(g).ravel()[point_rows], P.g_block_ub[point_rows]
    row, ub = g[0], ubs[0]
    eps, K = settings.contact.dcc_epsilon, settings.contact.dcc_gain
    if discretization in ("rate", "both_ends"):
        assert row <= ub, "the rate at the start admits the jump: the gap the other forms close"
        assert phi1 > 10 * dt * eps
    if discretization == "both_ends":
        # (14) at the interval's end, under its control: zeta = h' f + h f' at (h1, f1)
        zeta_end = up[2, 0] * f1[2, 0] + p1[2, 0] * uf[2, 0]
        assert g[1] - ubs[1] == pytest.approx(zeta_end + K * phi1 - eps, rel=1e-9)
        assert g[1] > ubs[1] + 0.5, "the end of the interval rejects the jump"
    if discretization == "difference":
        assert row > ub + 0.5, f"the difference form rejects h n^T f = {phi1:.3f} N m at the next knot"
        # the row is the product's finite difference (14), read from the end state
        assert row - ub == pytest.approx((phi1 - phi0) / dt + K * phi0 - eps, rel=1e-9)

    # the hop of the turn's plans: down again in the next interval, both intervals at the rate form's
    # bound; the planner's independent check reports it for the forms that forbid it
    u1 = np.zeros(P.nu)
    up1, uf1 = U.get_np(u1, "u_p").copy(), U.get_np(u1, "u_f").copy()
    up1[2, 0], uf1[2, 0] = -p1[2, 0] / dt, -f1[2, 0] / dt
    U.set_np(u1, "u_p", up1)
    U.set_np(u1, "u_f", uf1)
    x2 = np.asarray(x1 + dt * np.asarray(P.dynamics(x1, u1)).ravel())
    assert abs(X.get_np(x2, "p")[2, 0]) < 1e-12 and abs(X.get_np(x2, "f")[2, 0]) < 1e-12
    sol = P.plan(np.array([chi, x1, x2]), np.array([u, u1]))
    checked = RecedingHorizonPlanner(P).check(sol)
    if discretization == "rate":
        assert checked.max_complementarity_residual <= 1e-9, "the rate form admits the hop"
    else:
        assert checked.max_complementarity_residual > 0.5, f"{discretization}: the hop is reported"
    assert checked.max_contact_product == pytest.approx(phi1, rel=1e-9)


def test_dcc_difference_keeps_the_product_below_dt_eps():
    """Wherever the difference form holds, h n^T f at the next knot is at most (1 - K_bs dt) phi + dt eps,
    and so at most dt eps with the authors' K_bs dt = 2; the rate form, over the same Euler steps, is not."""
    from dcc_planner_ros.core.problem.complementarity import ComplementarityParameters, dcc_difference_residual, normal_residual
    prm = ComplementarityParameters()
    dt = 0.1
    rng = np.random.default_rng(7)
    n = 100_000
    # points on the ground, unloaded or neither, rising or falling, loading or unloading
    h = np.where(rng.random(n) < 0.4, 0.0, rng.uniform(0, 0.01, n))
    f = np.where(rng.random(n) < 0.4, 0.0, rng.uniform(0, 50.0, n))
    h_dot, f_dot = rng.uniform(-0.1, 0.1, n), rng.uniform(-100.0, 100.0, n)
    h1, f1 = h + dt * h_dot, f + dt * f_dot                 # the Euler step
    phi, phi1 = h * f, h1 * f1
    admissible = (h1 >= 0) & (f1 >= 0)                      # (48) and the unilateral force at the next knot
    keep = admissible & (dcc_difference_residual(prm, phi, phi1, dt) == 0.0)
    assert keep.sum() > 1000 and (keep & (phi1 > 1e-3)).sum() > 100
    bound = (1 - prm.dcc_gain * dt) * phi + dt * prm.dcc_epsilon
    assert np.all(phi1[keep] <= bound[keep] + 1e-12)
    assert phi1[keep].max() <= dt * prm.dcc_epsilon + 1e-12
    rate_ok = admissible & (normal_residual("dcc", prm, h, f, h_dot, f_dot) == 0.0)
    assert phi1[rate_ok].max() > 10 * dt * prm.dcc_epsilon


def test_the_plan_check_reads_between_knots(icub, icub_settings, icub_symbolic):
    """The planner's check samples each interval (PlanChecker.between_knots): a point that
    lifts while its force falls carries h n^T f in the air between two knots where the product is
    zero, and a point that lands while its force already grows slides loaded before the knot at
    which it is down."""
    settings = icub_settings.replace(**{"horizon.knots": 2, "contact.points": "states",
                                        "solver.derivatives": "casadi"})
    P = DCCProblem(icub, settings, icub_symbolic)
    X = P.X
    planner = RecedingHorizonPlanner(P)
    chi = standing_state(P)
    f_load = X.get_np(chi, "f")[2, 0]

    def with_point(h, dx, f_z):
        x = chi.copy()
        p, f = X.get_np(x, "p").copy(), X.get_np(x, "f").copy()
        p[2, 0], p[0, 0], f[:, 0] = h, p[0, 0] + dx, [0.0, 0.0, f_z]
        X.set_np(x, "p", p)
        X.set_np(x, "f", f)
        return x

    # lifted 1 cm unloaded at the middle knot: at every knot h n^T f = 0, halfway up it is not
    hop = np.array([chi, with_point(LIFT, 0.0, 0.0), chi])
    at_knots = max(float(np.max(P.points(x)[2] * X.get_np(x, "f")[2])) for x in hop[1:])
    assert at_knots < 1e-12
    slip, product, sway = planner.checker.between_knots(hop)
    assert product == pytest.approx(0.25 * LIFT * f_load, rel=1e-9)      # h = LIFT/2, n^T f = f_load/2
    assert sway == pytest.approx(0.0, abs=1e-12)     # points that are states are on their line (38)
    # landing 5 mm up and 1 cm behind, unloaded, onto a knot where it carries 30 N: the last quarter
    # of the interval carries 22.5 N while it moves at 0.1 m/s
    landing = np.array([with_point(0.005, -0.01, 0.0), with_point(0.0, 0.0, 30.0), with_point(0.0, 0.0, 30.0)])
    slip, _, _ = planner.checker.between_knots(landing)
    assert slip == pytest.approx(0.01 / P.dt, rel=1e-9)
    # at rest every point stays put and on the ground
    assert planner.checker.between_knots(np.array([chi, chi, chi])) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_points_from_the_joints_are_read_on_their_lines_and_the_sway_apart(icub_problem):
    """With contact points from the joints (44), the check reads each point between two knots on the
    line between its places at the knots (38), as the contact-point references give it; how far the
    forward kinematics of the joints' own Euler line (43) takes a loaded point from that line is the
    sway, reported apart. On a shipped first plan: the slip is the loaded points' displacement between
    knots, and the sway under a millimetre but not zero."""
    P = icub_problem
    planner = RecedingHorizonPlanner(P)
    entry = next(e for e in PlanLibrary(P, PLANS_DIR).entries if e.name == "left")
    X = P.unpack(entry.w).X
    slip, product, sway = planner.checker.between_knots(X)
    points, f_z = P.points(X), P.X.get_np(X, "f")[:, 2, :]
    loaded = np.maximum(f_z[:-1], f_z[1:]) > point_load_threshold(P.robot.mass, len(P.feet_index["left"]))
    speed = np.linalg.norm(np.diff(points[:, :2, :], axis=0), axis=1) / P.dt
    assert loaded.any() and slip == pytest.approx(float(speed[loaded].max()), rel=1e-9, abs=1e-12)
    assert product >= float(np.max(points[1:, 2, :] * f_z[1:])) - 1e-12
    assert 1e-6 < sway < 1e-3


@pytest.mark.parametrize("kind, discretization", [("dcc", "invariant"), ("dcc", "rate"), ("dcc", "both_ends"),
                                                  ("dcc", "difference"), ("hyperbolic", "rate"),
                                                  ("classical", "rate")])
def test_the_plan_checks_residual_is_the_nlps_normal_rows_the_invariant_ones_included(
        icub, icub_settings, icub_symbolic, kind, discretization):
    """The normal condition's discretisation is written once (complementarity.interval_normal_rows):
    at a point off every bound, the numeric residual the plan check reads equals the NLP's rows
    (normal, normal_interval_end, dcc_invariant) above their bounds, point by point, at an interval
    inside the horizon and at the last, where DCC's invariant row holds for every variant of DCC."""
    from dcc_planner_ros.core.problem.complementarity import ComplementarityParameters, interval_normal_residual
    settings = icub_settings.replace(**{"contact.normal": kind, "contact.dcc_discretization": discretization,
                                        "horizon.knots": 2, "solver.derivatives": "casadi"})
    P = DCCProblem(icub, settings, icub_symbolic)
    rng = np.random.default_rng(3)
    chi = standing_state(P)
    x1 = chi.copy()
    x1[P.X.slices["s"]] += 0.02 * rng.standard_normal(P.n)           # the feet move: heights, velocities
    f = P.X.get_np(x1, "f") * rng.uniform(0.5, 1.5, (3, P.nc))
    P.X.set_np(x1, "f", f)
    u = np.zeros(P.nu)
    P.U.set_np(u, "u_f", 50.0 * rng.standard_normal((3, P.nc)))
    prm = ComplementarityParameters.from_settings(settings.contact)
    refs = References(centroid_target=np.zeros(2), foot_yaw=0.0, com_velocity=np.zeros(3), travel_yaw=0.0,
                      frame_rotation=np.eye(3)).vector()
    p0, p1 = P.points(chi), P.points(x1)
    v = P.point_velocities(np.array([chi, x1]), u[None, :])[0]
    start = (p0[2], P.X.get_np(chi, "f")[2], v[2], P.U.get_np(u, "u_f")[2])
    end = (p1[2], f[2], v[2], P.U.get_np(u, "u_f")[2])
    names = ("normal", "normal_interval_end", "dcc_invariant")
    for k, last in ((0, False), (1, True)):
        g = np.asarray(P.interval(chi, u, x1, refs, P.knot_weights[k])[0]).ravel()
        above = np.maximum(g - P.g_block_ub, 0.0)
        rows = {name: above[P.rows.of(name)] for name in names if P.rows.of(name).size}
        nlp = np.max(np.stack(list(rows.values())), axis=0)      # each term has one row per point
        numeric = interval_normal_residual(kind, discretization, prm, P.dt, start, end, last=last)
        np.testing.assert_allclose(numeric, nlp, rtol=1e-9, atol=1e-9)
        assert nlp.max() > 0, "a point violates its rows: the comparison is not trivial"
    assert ("dcc_invariant" in P.rows.terms) == (kind == "dcc" and discretization != "difference")


def test_every_variant_a_params_file_may_name_is_one_of_the_problems():
    """settings names the variants (it imports no room of the core); complementarity has one of each."""
    from dcc_planner_ros.core.problem.complementarity import NORMAL_CONDITIONS, PLANAR_CONDITIONS
    from dcc_planner_ros.core.settings import NORMAL_KINDS, PLANAR_KINDS
    assert tuple(NORMAL_CONDITIONS) == NORMAL_KINDS and tuple(PLANAR_CONDITIONS) == PLANAR_KINDS
