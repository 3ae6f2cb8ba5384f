"""The falling mass of section 4: each variant lands and rests, and keeps its complementarity."""

import json
import subprocess
import sys

import numpy as np
import pytest

from dcc_planner_ros.core.problem.complementarity import ComplementarityParameters, normal_complementarity
from dcc_planner_ros.apps.toy_problem import GRAVITY, rest_checks, solve_toy

import casadi as ca


@pytest.fixture(scope="module")
def toy_results(icub_settings):
    return {k: solve_toy(icub_settings, k) for k in ("dcc", "hyperbolic", "classical")}


@pytest.mark.parametrize("kind", ["dcc", "hyperbolic", "classical"])
def test_mass_lands_and_rests(toy_results, kind):
    r = toy_results[kind]
    assert r.success, r.status
    assert r.rest_force == pytest.approx(0.2 * 9.81)
    c = rest_checks(r)  # over the last fifth of the horizon
    assert c["force_error_rel"] <= 0.01
    assert c["max_speed"] <= 1e-3
    assert c["max_height"] <= 1e-3
    assert c["min_height"] >= -1e-6
    # it really fell: it started at x0 and reached the ground
    assert r.x[0] == pytest.approx(0.1) and min(r.x) < 1e-3


@pytest.mark.parametrize("kind", ["dcc", "hyperbolic", "classical"])
def test_dynamics_hold_and_forces_balance_gravity_at_rest(toy_results, kind):
    r = toy_results[kind]
    t, x, v, f, p = (np.asarray(a) for a in (r.t, r.x, r.v, r.f, r.p))
    dt = t[1] - t[0]
    assert np.allclose(np.diff(x), dt * v[:-1], atol=1e-7)
    assert np.allclose(np.diff(v), dt * (GRAVITY + (f[:-1] + p[:-1]) / r.mass), atol=1e-7)
    tail = slice(int(0.8 * (len(t) - 1)), None)
    # at rest the ground carries the weight, the propeller almost nothing
    assert np.abs(f[tail] + p[tail] - r.mass * abs(GRAVITY)).max() < 0.01 * r.mass * abs(GRAVITY)


def test_classical_keeps_product_within_eps(toy_results, icub_settings):
    r = toy_results["classical"]
    eps = icub_settings.contact.classical_epsilon
    assert (np.asarray(r.x) * np.asarray(r.f)).max() <= eps + 1e-6


def test_dcc_inequality_14_at_every_knot(toy_results, icub_settings):
    r = toy_results["dcc"]
    c = icub_settings.contact
    x, v, f, u = (np.asarray(a)[:-1] for a in (r.x, r.v, r.f, r.u_f))
    zeta = v * f + x * u                       # eq. (12) for h = x, n^T f = f
    assert (zeta + c.dcc_gain * x * f - c.dcc_epsilon).max() <= 1e-6   # eq. (14)
    assert r.max_constraint_violation <= 1e-6


def test_hyperbolic_force_rate_bounds(toy_results, icub_settings):
    r = toy_results["hyperbolic"]
    c = icub_settings.contact
    x, f, u = (np.asarray(a)[:-1] for a in (r.x, r.f, r.u_f))
    delta = 1 / np.cosh(c.hyperbolic_scaling * x)
    M = icub_settings.toy.max_force_rate
    assert (u - (-c.hyperbolic_gain * (1 - delta) * f + delta * M)).max() <= 1e-6
    assert u.min() >= -M - 1e-6
    # away from the ground the force cannot be sustained: where x > 1 cm, f is negligible
    assert np.abs(f[x > 0.01]).max(initial=0) < 1e-3


def test_complementarity_functions_at_numbers():
    prm = ComplementarityParameters()
    g, lb, ub = normal_complementarity("dcc", prm, ca.DM(0.01), ca.DM(2.0), ca.DM(-0.1), ca.DM(5.0))
    assert float(g) == pytest.approx(-0.1 * 2 + 0.01 * 5 + 20 * 0.01 * 2) and ub == 0.05
    g, _, ub = normal_complementarity("classical", prm, ca.DM(0.01), ca.DM(2.0), 0, 0)
    assert float(g) == pytest.approx(0.02) and ub == 0.004
    g, _, ub = normal_complementarity("hyperbolic", prm, ca.DM(0.0), ca.DM(2.0), 0, ca.DM(3.0))
    assert float(g) == pytest.approx(3.0 - 100.0) and ub == 0.0  # on the ground: f' <= M_f
    with pytest.raises(ValueError, match="dcc"):
        normal_complementarity("magic", prm, 0, 0, 0, 0)


def test_toy_cli_writes_json_and_png(tmp_path):
    out = subprocess.run([sys.executable, "-m", "dcc_planner_ros.apps.cli", "toy", "--complementarity", "dcc",
                          "--out", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    doc = json.loads((tmp_path / "toy.json").read_text())
    for key in ("complementarity", "t", "x", "v", "f", "p", "mass", "rest_force", "final_force",
                "min_height", "max_complementarity", "solve_time_s", "iterations", "status"):
        assert key in doc
    assert doc["complementarity"] == "dcc"
    assert abs(doc["final_force"] - doc["rest_force"]) < 0.01 * doc["rest_force"]
    assert (tmp_path / "toy.png").stat().st_size > 10_000
