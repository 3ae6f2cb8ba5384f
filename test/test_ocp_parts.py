"""The OCP's named parts at a numeric point away from any minimum, as crocoddyl tests each of its
cost models: each cost (costs.py, eqs. (57)-(68)) against the report's formula evaluated here with
numpy and Pinocchio, and each cost's gradient and each constraint group's Jacobian in
(chi_k, U_k, chi_k+1) against central finite differences."""

import numpy as np
import pytest

from dcc_planner_ros.core.model.robot_model import STANDARD_GRAVITY
from dcc_planner_ros.core.problem.layout import N_REFERENCE, References

from dcc_planner_ros.core.planning.horizon_solve import HorizonSolver
from dcc_planner_ros.core.planning.planner_state import knot_bounds_at
from dcc_planner_ros.core.problem.ocp import CHEAP_TERMS, WHOLE_MOTION_TERMS, DCCProblem
from dcc_planner_ros.core.problem.rows import GROUPS
from dcc_planner_ros.core.planning.planner_state import standing_state

STEP = 1e-6


@pytest.fixture(scope="module")
def problem(icub, icub_settings, icub_symbolic):
    """Two intervals, CasADi's own derivatives (nothing to compile), the settle costs half on."""
    settings = icub_settings.replace(**{"horizon.knots": 2, "solver.derivatives": "casadi"})
    return DCCProblem(icub, settings, icub_symbolic)


@pytest.fixture(scope="module")
def point(problem, icub):
    """(chi_k, U_k, chi_k+1, references, knot weights): joints moved from standing, every control
    non-zero, references towards a goal ahead and turned, the last interval (the terminal cost on)."""
    P = problem
    rng = np.random.default_rng(7)
    chi = standing_state(P)
    chi[P.X.slices["s"]] += 0.05 * rng.normal(size=P.n)
    u = 0.3 * rng.normal(size=P.nu)
    P.U.set_np(u, "u_f", 30.0 * rng.normal(size=(3, P.nc)))
    chi1 = chi + P.dt * np.asarray(P.dynamics(chi, u)).ravel()
    chi1[P.X.slices["rho"]] /= np.linalg.norm(P.X.get_np(chi1, "rho"))
    R = icub.frame_placement(icub.standing_configuration(), icub.settings.orientation_frame).rotation
    refs = References(centroid_target=np.array([0.4, -0.1]), foot_yaw=0.3, com_velocity=np.array([0.2, 0.05, 0.0]),
                      travel_yaw=0.2, frame_rotation=R, settle=0.5, com_target=np.array([0.3, 0.1]), finish=0.4,
                      capture_velocity=np.array([0.15, 0.04]))
    kw = P.knot_weights[-1].copy()
    kw[3:5] = (2e4, 3e4)    # the terminal CoM target's and support's weights (parameters; 0 in the config)
    return chi, u, chi1, refs.vector(), kw


def value(problem, name, chi, u, chi1, ref, kw):
    return float(problem.costs[name](chi, u, chi1, ref, kw))


def test_every_cost_is_named_and_they_add_up_to_the_interval_cost(problem, point):
    P = problem
    assert set(P.costs) == {"centroid", "com_velocity", "frame", "quaternion_rate", "force_distribution", "joints",
                            "swing", "foot_yaw", "point_velocity", "force_rate", "capture", "support", "terminal_com",
                            "terminal_support", "ground"}
    total = float(P.interval(*point)[1])
    parts = {name: value(P, name, *point) for name in P.costs}
    assert sum(parts.values()) == pytest.approx(total, rel=1e-12)
    assert all(v > 1e-6 for v in parts.values()), parts     # each away from its minimum here


def test_costs_are_the_reports_formulas(problem, point, icub):
    P = problem
    chi, u, chi1, ref, kw = point
    X, U, w = P.X, P.U, P.settings.weights
    m = P.robot.mass
    points1 = icub.contact_positions(icub.pin_configuration(X.get_np(chi1, "p_B"), X.get_np(chi1, "rho"),
                                                            X.get_np(chi1, "s"))).T          # (3, n_c)
    centroid = points1.mean(axis=1)
    expected = {
        "centroid": 0.5 * w.contact_centroid * np.sum((centroid[:2] - [0.4, -0.1]) ** 2),                # (57)
        "quaternion_rate": 0.5 * w.base_quaternion_rate * np.sum(U.get_np(u, "u_rho") ** 2),             # (63)
        "force_rate": 0.5 * w.force_rate * np.sum(U.get_np(u, "u_f") ** 2),                              # (68)
        "joints": 0.5 * w.joint_regularization * np.sum(
            (U.get_np(u, "u_s") + w.joint_posture_gain * (X.get_np(chi1, "s") - P.robot.settings.posture)) ** 2),
        "support": 0.5 * w.support_centre * 0.5 * np.sum((X.get_np(chi1, "com")[:2] - centroid[:2]) ** 2),
        "ground": w.ground_contact * 0.5 * points1[2].sum(),
        # at the last knot: the CoM at the horizon's travel, and over the mean contact point
        "terminal_com": 0.5 * 2e4 * 0.4 * np.sum((X.get_np(chi1, "com")[:2] - [0.3, 0.1]) ** 2),
        "terminal_support": 0.5 * 3e4 * 0.4 * np.sum((X.get_np(chi1, "com")[:2] - centroid[:2]) ** 2),
    }
    # the capture point x + x'/omega at v/omega ahead of the centre of pressure, at the last knot
    com1, h1, f1 = (X.get_np(chi1, k) for k in ("com", "h", "f"))
    pts = points1 if P.kinematic_points else X.get_np(chi1, "p")
    omega = np.sqrt(STANDARD_GRAVITY / com1[2])
    cop = pts[:2] @ f1[2] / f1[2].sum()
    xi = com1[:2] + h1[:2] / (m * omega) - np.array([0.15, 0.04]) / omega - cop
    expected["capture"] = 0.5 * kw[1] * np.sum(xi ** 2)
    # (58): the CoM velocity error in the travel axes (along, across, vertical), weighted per axis
    c, s = np.cos(0.2), np.sin(0.2)
    err = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ (X.get_np(chi1, "h")[:3] - m * np.array([0.2, 0.05, 0.0]))
    expected["com_velocity"] = 0.5 * w.com_velocity * np.sum(np.asarray(w.com_velocity_axes) * err ** 2)
    # (64): each point's force at its foot's mean, at the interval's start
    f = X.get_np(chi, "f")
    expected["force_distribution"] = 0.5 * w.force_distribution * sum(
        np.sum((f[:, idx] - f[:, idx].mean(axis=1, keepdims=True)) ** 2) for idx in P.feet_index.values())
    # (61): the soles' x axes along the heading, their y axes across it (Pinocchio's sole frames)
    q1 = icub.pin_configuration(X.get_np(chi1, "p_B"), X.get_np(chi1, "rho"), X.get_np(chi1, "s"))
    r = []
    for foot in ("left", "right"):
        Rf = icub.frame_placement(q1, icub.foot_frames[foot]).rotation
        r += [np.cross([np.cos(0.3), np.sin(0.3)], Rf[:2, 0]), np.dot([np.cos(0.3), np.sin(0.3)], Rf[:2, 1])]
    expected["foot_yaw"] = 0.5 * w.foot_yaw * np.sum(np.square(r))
    for name, v in expected.items():
        assert value(P, name, *point) == pytest.approx(v, rel=1e-9, abs=1e-12), name


@pytest.mark.parametrize("name", ["centroid", "com_velocity", "frame", "quaternion_rate", "force_distribution",
                                  "joints", "swing", "foot_yaw", "point_velocity", "force_rate", "capture",
                                  "support", "terminal_com", "terminal_support", "ground"])
def test_cost_gradient_matches_finite_differences(problem, point, name):
    import casadi as ca
    P = problem
    chi, u, chi1, ref, kw = point
    z0 = np.concatenate([chi, u, chi1])
    nx, nu = P.nx, P.nu
    zs = ca.SX.sym("z", z0.size)
    term = P.costs[name](zs[:nx], zs[nx:nx + nu], zs[nx + nu:], ref, kw)
    grad = np.asarray(ca.Function("g", [zs], [ca.gradient(term, zs)])(z0)).ravel()
    f = ca.Function("f", [zs], [term])
    fd = np.array([(float(f(z0 + STEP * e)) - float(f(z0 - STEP * e))) / (2 * STEP) for e in np.eye(z0.size)])
    scale = max(1.0, np.abs(fd).max())
    assert np.abs(grad - fd).max() <= 1e-5 * scale, (name, np.abs(grad - fd).max(), scale)
    assert np.abs(grad).max() > 0, name


@pytest.mark.parametrize("name", GROUPS)
def test_constraint_jacobian_matches_finite_differences(problem, point, name):
    """Each row group of an interval (ocp.DCCProblem.constraints) at the same point: its rows are
    the interval's, and its Jacobian in (chi_k, U_k, chi_k+1) is the central finite difference's."""
    import casadi as ca
    P = problem
    chi, u, chi1, ref, kw = point
    rows = np.asarray(P.constraints[name](chi, u, chi1, ref, kw)).ravel()
    np.testing.assert_array_equal(rows, np.asarray(P.interval(*point)[0]).ravel()[P.g_slices[name]])
    z0 = np.concatenate([chi, u, chi1])
    nx, nu = P.nx, P.nu
    zs = ca.SX.sym("z", z0.size)
    g = P.constraints[name](zs[:nx], zs[nx:nx + nu], zs[nx + nu:], ref, kw)
    J = np.asarray(ca.Function("J", [zs], [ca.jacobian(g, zs)])(z0))
    f = ca.Function("f", [zs], [g])
    fd = np.column_stack([(np.asarray(f(z0 + STEP * e)) - np.asarray(f(z0 - STEP * e))).ravel() / (2 * STEP)
                          for e in np.eye(z0.size)])
    scale = np.maximum(1.0, np.abs(fd).max(axis=1, keepdims=True))
    assert np.all(np.abs(J - fd) <= 1e-5 * scale), (name, np.abs(J - fd).max())


def test_feet_distance_bound_falls_as_the_feet_turn_apart(icub, icub_settings, icub_symbolic):
    """(53)'s d_min is limits.min_feet_distance for parallel soles and falls towards
    limits.min_feet_distance_turned as their headings part, by 1/e at limits.feet_turn_scale: the row
    is the left foot's mean point's lateral distance in the right sole's frame (Pinocchio) less the
    part of d_min above d_turned, bounded below by d_turned."""
    d_par, d_turned, scale = 0.13, 0.10, 0.3
    settings = icub_settings.replace(**{"horizon.knots": 2, "solver.derivatives": "casadi",
                                        "limits.min_feet_distance": d_par,
                                        "limits.min_feet_distance_turned": d_turned,
                                        "limits.feet_turn_scale": scale})
    P = DCCProblem(icub, settings, icub_symbolic)
    row = P.rows.of("feet_distance")[0]                                  # (53)
    assert P.g_block_lb[row] == pytest.approx(d_turned)
    hip_yaw = P.X.slices["s"].start + list(settings.robot.joints).index("l_hip_yaw")
    left = [i for i, cp in enumerate(icub.contact_points) if cp.foot == "left"]
    right = [i for i, cp in enumerate(icub.contact_points) if cp.foot == "right"]
    bounds = []
    for turn in (0.0, 0.15, scale, 0.6, 1.2):
        chi = standing_state(P)
        chi[hip_yaw] += turn
        q = icub.pin_configuration(P.X.get_np(chi, "p_B"), P.X.get_np(chi, "rho"), P.X.get_np(chi, "s"))
        R_left = icub.frame_placement(q, icub.foot_frames["left"]).rotation
        R_right = icub.frame_placement(q, icub.foot_frames["right"]).rotation
        points = P.points(chi[None, :])[0]
        lateral = (R_right.T @ (points[:, left].mean(1) - points[:, right].mean(1)))[1]
        cos_turn = float(R_left[:, 0] @ R_right[:, 0])
        d_min = d_turned + (d_par - d_turned) * np.exp(-(1 - cos_turn) / (1 - np.cos(scale)))
        # the knot rows read the interval's end (here the same state); they read no reference
        g = np.asarray(P.constraint_terms["feet_distance"](chi, np.zeros(P.nu), chi, np.zeros(N_REFERENCE),
                                                          P.knot_weights[0])).ravel()
        assert g[0] == pytest.approx(lateral - (d_min - d_turned), abs=1e-12)
        bounds.append(d_min)
    assert bounds[0] == pytest.approx(d_par, abs=1e-6)                       # parallel: d_min
    assert bounds[2] == pytest.approx(d_turned + (d_par - d_turned) / np.e, abs=2e-3)   # at the scale (hip yaw ~ sole yaw)
    assert bounds[-1] < d_turned + 0.001                                     # turned far: d_turned
    assert all(a > b for a, b in zip(bounds, bounds[1:]))                    # falling as the soles part


def test_a_knot_inequality_the_initial_state_violates_is_widened_to_it(icub, icub_settings, icub_symbolic,
                                                                      standing_references):
    """planner_state.knot_bounds_at: standing with the feet 0.136 m apart against a d_min of 0.2 m, (53)'s
    rows are bounded below by the state's own value in every interval, and no other row moves; the
    standing problem then converges, its forces balancing gravity; with the feet far enough apart
    the bounds are the problem's."""
    settings = icub_settings.replace(**{"horizon.knots": 2, "solver.derivatives": "casadi",
                                        "limits.min_feet_distance": 0.2, "limits.min_feet_distance_turned": 0.2})
    P = DCCProblem(icub, settings, icub_symbolic)
    chi = standing_state(P)
    refs = standing_references(P, chi)
    lbg, ubg = knot_bounds_at(P, chi, refs)
    row = P.rows.of("feet_distance")[0]                                    # (53)
    points = P.points(chi[None, :])[0]
    lateral = points[1, P.feet_index["left"]].mean() - points[1, P.feet_index["right"]].mean()
    for k in range(P.N):
        assert lbg[k * P.n_g_block + row] == pytest.approx(lateral - 1e-6, abs=1e-9)
    moved = np.nonzero(lbg != P.lbg)[0]
    assert set(moved) == {k * P.n_g_block + row for k in range(P.N)} and np.array_equal(ubg, P.ubg)
    sol = HorizonSolver(P).solve(chi, refs, warm=False)
    assert sol.success, sol.status
    f = P.X.get_np(sol.X[-1], "f")
    assert f.sum(axis=1) == pytest.approx(-P.robot.mass * np.array([0, 0, -9.81]), abs=1e-3 * P.robot.mass * 9.81)
    default = DCCProblem(icub, icub_settings.replace(**{"horizon.knots": 2, "solver.derivatives": "casadi"}),
                         icub_symbolic)
    lbg, ubg = knot_bounds_at(default, standing_state(default), refs)
    assert lbg is default.lbg and ubg is default.ubg


def test_a_first_knot_the_state_fixes_past_a_bound_widens_it(icub, icub_settings, icub_symbolic,
                                                             standing_references):
    """The Euler step (37) makes the first knot's momentum the state's own, h_1 = h_0 + dt h_dot(chi_0)
    by (39): a state within (56)'s bound whose forces turn it past the bound within the interval has
    no plan unless (56) is widened to h_1. Standing with a bound of 0.5 kg m^2/s (a momentum the
    joints can make within their velocity bounds), at 99 % of it about x, with 5 % of the weight
    moved onto the left foot: the upper bound of L_x is h_1's value in every interval, nothing else
    moves, and the problem converges."""
    settings = icub_settings.replace(**{"horizon.knots": 2, "solver.derivatives": "casadi",
                                        "limits.max_angular_momentum": 0.5})
    P = DCCProblem(icub, settings, icub_symbolic)
    chi = standing_state(P)
    bound = settings.limits.max_angular_momentum
    h = P.X.get_np(chi, "h").copy()
    h[3] = 0.99 * bound
    P.X.set_np(chi, "h", h)
    f = P.X.get_np(chi, "f").copy()
    shift = 0.05 * P.robot.mass * 9.81 / len(P.feet_index["left"])
    f[2, P.feet_index["left"]] += shift
    f[2, P.feet_index["right"]] -= shift
    P.X.set_np(chi, "f", f)
    refs = standing_references(P, chi)
    h_first = P.X.get_np(chi + P.dt * np.asarray(P.dynamics(chi, np.zeros(P.nu))).ravel(), "h")
    assert h[3] <= bound < h_first[3]                       # the state meets (56), its first knot cannot
    lbg, ubg = knot_bounds_at(P, chi, refs)
    row = P.rows.of("angular_momentum")[0]               # (56), about x
    for k in range(P.N):
        assert ubg[k * P.n_g_block + row] == pytest.approx(h_first[3] + 1e-6, abs=1e-9)
    moved = np.nonzero(ubg != P.ubg)[0]
    assert set(moved) == {k * P.n_g_block + row for k in range(P.N)} and np.array_equal(lbg, P.lbg)
    solver = HorizonSolver(P)
    sol = solver.solve(chi, refs, warm=False)
    assert sol.success, sol.status
    assert P.X.get_np(sol.X[1], "h")[3] == pytest.approx(h_first[3], abs=1e-6)   # (37) at the first knot
    args = {**solver.arguments(chi, refs)[0], "lbg": P.lbg, "ubg": P.ubg}       # the problem's own bounds
    ipopt = solver.ipopt.nlp_solver(False, False)
    ipopt(**args)
    assert ipopt.stats()["return_status"] == "Infeasible_Problem_Detected"
    assert np.all(np.abs(P.X.get_np(sol.X[-1], "h")[3:]) <= ubg[row] + 1e-6)


def test_every_row_of_the_block_is_one_named_term_and_the_derived_rows_follow_the_names(problem, point):
    """The block's rows by name (problem/rows.py): every row belongs to exactly one term, each term's
    function gives the block's rows at its indices, the groups are contiguous in the report's order,
    and the bounds, the cheap rows and the whole-motion rows are the named terms' own."""
    P = problem
    g = np.asarray(P.interval(*point)[0]).ravel()
    owned = np.concatenate([P.rows.of(name) for name in P.rows.names()])
    assert sorted(owned.tolist()) == list(range(P.n_g_block))
    for name in P.rows.names():
        np.testing.assert_array_equal(np.asarray(P.constraint_terms[name](*point)).ravel(), g[P.rows.of(name)])
    groups = list(P.g_slices.values())
    assert [s.start for s in groups] == sorted(s.start for s in groups) and groups[-1].stop == P.n_g_block
    assert list(P.g_slices) == [name for name in GROUPS if name in P.g_slices]
    # the bounds: equalities at zero, the cone and heights at zero from below, complementarity <= 0
    for name in ("dynamics", "com", "unit_quaternion", "centroidal_momentum"):
        assert np.all(P.g_block_lb[P.rows.of(name)] == 0) and np.all(P.g_block_ub[P.rows.of(name)] == 0)
    comp = P.rows.of("normal", "dcc_invariant")
    assert np.all(P.g_block_ub[comp] == 0) and np.all(np.isinf(P.g_block_lb[comp]))
    assert P.g_block_lb[P.rows.of("com_height")][0] == P.settings.limits.min_com_height      # (55)
    # one friction cone (49) and one normal row per contact point
    assert len(P.rows.of("friction_cone")) == len(P.rows.of("normal")) == P.nc
    np.testing.assert_array_equal(P.cheap_rows, P.rows.of(*CHEAP_TERMS))
    assert set(P.rows.of(*WHOLE_MOTION_TERMS)) <= set(range(P.g_slices["knot_inequalities"].start,
                                                         P.g_slices["knot_inequalities"].stop))


def test_a_plan_is_the_decision_vector_by_name_and_shifts_by_whole_knots(problem):
    """problem/plan.py: w unpacks into the states at N+1 knots and the controls on N intervals, each
    block by its layout's name; packed again it is w; shifted by k it is the plan from knot k on with
    the last knot and control held."""
    P = problem
    w = np.arange(P.n_w, dtype=float)
    plan = P.unpack(w)
    assert plan.X.shape == (P.N + 1, P.nx) and plan.U.shape == (P.N, P.nu) and plan.knots == P.N
    np.testing.assert_array_equal(plan.vector(), w)
    np.testing.assert_array_equal(P.pack(plan.X, plan.U), w)
    step = P.nx + P.nu
    com = P.X.slices["com"]
    np.testing.assert_array_equal(plan.state("com")[1], w[step + com.start:step + com.stop])
    assert plan.state("f").shape == (P.N + 1, 3, P.nc) and plan.control("u_s").shape == (P.N, P.n)
    shifted = plan.shifted(1)
    np.testing.assert_array_equal(shifted.X[:-1], plan.X[1:])
    np.testing.assert_array_equal(shifted.X[-1], plan.X[-1])
    np.testing.assert_array_equal(shifted.U[-1], plan.U[-1])


def test_the_terminal_support_rows_ask_both_feet_loaded_and_the_com_balanced_at_the_last_knot_only(
        icub, icub_settings, icub_symbolic):
    """limits.terminal_foot_load: at the horizon's last interval's end each foot carries at least that
    share of m|g| (one row a foot), the normal forces sum to m|g| within the share, the CoM's velocity
    h / m is within 5 cm/s and the angular momentum within 0.5 kg m^2/s (a row a side of each); elsewhere
    every such row is the constant -1. The standing state meets them; a foot unloaded, forces short of
    the weight, a falling CoM or a turning body violate them by exactly as much as they miss."""
    share = 0.1
    settings = icub_settings.replace(**{"horizon.knots": 2, "solver.derivatives": "casadi",
                                        "limits.terminal_foot_load": share})
    P = DCCProblem(icub, settings, icub_symbolic)
    assert "terminal_foot_load" not in DCCProblem(icub, icub_settings.replace(
        **{"horizon.knots": 2, "solver.derivatives": "casadi"}), icub_symbolic).rows.terms   # 0: no rows
    weight = P.robot.mass * 9.81
    chi = standing_state(P)
    u, ref = np.zeros(P.nu), np.zeros(N_REFERENCE)

    def rows(x, k):
        return (np.asarray(P.constraint_terms["terminal_foot_load"](chi, u, x, ref, P.knot_weights[k])).ravel(),
                np.asarray(P.constraint_terms["terminal_balance"](chi, u, x, ref, P.knot_weights[k])).ravel())

    loads, balance = rows(chi, 0)                       # not the last interval: constant, met
    assert np.all(loads == -1.0) and np.all(balance == -1.0)
    F = P.X.get_np(chi, "f")
    total = F[2].sum()
    assert total == pytest.approx(weight, rel=2e-3)
    loads, balance = rows(chi, -1)                      # standing: both feet carry about half
    for foot, idx in P.feet_index.items():
        assert loads[list(P.feet_index).index(foot)] == pytest.approx(share * weight - F[2, idx].sum(), abs=1e-9)
    assert np.all(loads < 0) and np.all(balance <= 0)
    moved = chi.copy()                                  # the left foot's forces moved to the right foot
    G = F.copy()
    G[:, P.feet_index["right"]] += G[:, P.feet_index["left"]].sum(axis=1, keepdims=True) / len(P.feet_index["right"])
    G[:, P.feet_index["left"]] = 0.0
    P.X.set_np(moved, "f", G)
    loads, _ = rows(moved, -1)
    assert loads[list(P.feet_index).index("left")] == pytest.approx(share * weight, abs=1e-9)
    short = chi.copy()                                  # the forces at 80 % of their sum
    P.X.set_np(short, "f", 0.8 * F)
    _, balance = rows(short, -1)
    assert balance.max() == pytest.approx((weight - 0.8 * total) - share * weight, abs=1e-9)
    falling = chi.copy()                                # the CoM falling at 0.2 m/s
    h = P.X.get_np(falling, "h").copy()
    h[2] = -0.2 * P.robot.mass
    P.X.set_np(falling, "h", h)
    _, balance = rows(falling, -1)
    assert balance.max() == pytest.approx(0.2 - 0.05, abs=1e-9)
    turning = chi.copy()                                # a pitch momentum of 2 kg m^2/s
    h = P.X.get_np(turning, "h").copy()
    h[4] = 2.0
    P.X.set_np(turning, "h", h)
    _, balance = rows(turning, -1)
    assert balance.size == 14 and balance.max() == pytest.approx(2.0 - 0.5, abs=1e-9)
