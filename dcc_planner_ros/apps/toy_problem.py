"""The falling point mass of the report's section 4 (eqs. 77-89), one OCP per complementarity variant.

A mass ``m`` starts at height ``x0`` with velocity ``v0`` above the ground and
falls; a propeller force ``p`` may hold it, a contact force ``f`` may push it
once it touches. Only the propeller's effort is minimised, so the mass must
land and rest on the contact force, and *when* it touches is decided by the
complementarity constraint alone. It is the humanoid problem's contact model
in one dimension: ``h = x``, ``n^T f = f``.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from ..core.problem.complementarity import ComplementarityParameters, normal_complementarity, normal_residual
from ..core.settings import Settings

GRAVITY = -9.81  # g [m/s^2], eq. (78)


@dataclass
class ToyResult:
    """The solved trajectory (knots t_0..t_N; controls on intervals, repeated at t_N) and checks."""

    complementarity: str
    t: list
    x: list
    v: list
    f: list
    p: list
    u_f: list
    mass: float
    rest_force: float
    final_force: float
    min_height: float
    max_complementarity: float
    mean_complementarity: float
    max_constraint_violation: float
    solve_time_s: float
    iterations: int
    status: str
    success: bool

    def to_json(self) -> dict:
        return asdict(self)


def solve_toy(settings: Settings, complementarity: str = "dcc", *, mass: float | None = None,
              initial_height: float | None = None, print_level: int = 0,
              ipopt_options: dict | None = None) -> ToyResult:
    """Build and solve the toy OCP with Ipopt; multiple shooting, forward Euler, N intervals."""
    toy = settings.toy
    m = toy.mass if mass is None else mass
    x0 = toy.initial_height if initial_height is None else initial_height
    N, T = toy.knots, toy.duration
    dt = T / N
    prm = ComplementarityParameters.from_settings(settings.contact, max_force_rate=toy.max_force_rate)

    opti = ca.Opti()
    # --- decision variables -------------------------------------------------
    x = opti.variable(N + 1)    # height of the mass above the ground [m]
    v = opti.variable(N + 1)    # vertical velocity [m/s]
    f = opti.variable(N + 1)    # contact force, ground on mass [N]
    u_f = opti.variable(N)      # contact force rate f' [N/s], eq. (79)
    p = opti.variable(N)        # propeller force [N]

    # --- dynamics (81)-(83), forward Euler ------------------------------------
    for k in range(N):
        opti.subject_to(x[k + 1] == x[k] + dt * v[k])
        opti.subject_to(v[k + 1] == v[k] + dt * (GRAVITY + (f[k] + p[k]) / m))
        opti.subject_to(f[k + 1] == f[k] + dt * u_f[k])

    # --- path constraints (84)-(86) and the normal complementarity -----------
    opti.subject_to(x >= 0)                                             # (84)
    opti.subject_to(f >= 0)                                             # (85)
    opti.subject_to(opti.bounded(-toy.max_force_rate, u_f, toy.max_force_rate))  # (86)
    for k in range(N):
        g, lb, ub = normal_complementarity(complementarity, prm, x[k], f[k], v[k], u_f[k])
        opti.subject_to(g <= ub)
    # the last knot has no control: keep its product bounded as the classical variant would
    g_last, _, ub_last = normal_complementarity("classical", prm, x[N], f[N], v[N], 0)
    if complementarity == "classical":
        opti.subject_to(g_last <= ub_last)

    # --- boundary conditions (87)-(89) ----------------------------------------
    opti.subject_to(x[0] == x0)
    opti.subject_to(v[0] == toy.initial_velocity)
    opti.subject_to(f[0] == 0)

    # --- cost (80): the propeller's effort, plus a small force-rate regulariser
    opti.minimize(dt * ca.sumsqr(p) + toy.force_rate_weight * dt * ca.sumsqr(u_f))

    # --- initial guess: free fall, then resting on the ground ----------------
    t = np.linspace(0, T, N + 1)
    x_free = x0 + toy.initial_velocity * t + 0.5 * GRAVITY * t ** 2
    x_guess = np.maximum(x_free, 0.0)
    opti.set_initial(x, x_guess)
    opti.set_initial(v, np.where(x_free > 0, toy.initial_velocity + GRAVITY * t, 0.0))
    opti.set_initial(f, np.where(x_guess > 0, 0.0, m * abs(GRAVITY)))

    opti.solver("ipopt", {"print_time": False},
                {"print_level": print_level, "tol": 1e-8, "max_iter": 3000, "sb": "yes",
                 # the adaptive barrier with the probing oracle copes with sech's steep switch (eq. 20)
                 "mu_strategy": "adaptive", "mu_oracle": "probing", **(ipopt_options or {})})
    t0 = time.perf_counter()
    try:
        sol = opti.solve()
        ok = True
    except RuntimeError:
        sol = opti.debug
        ok = False
    solve_time = time.perf_counter() - t0
    stats = opti.stats()
    X, V, F = (np.asarray(sol.value(z)).ravel() for z in (x, v, f))
    UF, P = (np.asarray(sol.value(z)).ravel() for z in (u_f, p))
    product = X * F
    resid = normal_residual(complementarity, prm, X[:-1], F[:-1], V[:-1], UF)
    return ToyResult(
        complementarity=complementarity, t=t.tolist(), x=X.tolist(), v=V.tolist(), f=F.tolist(),
        p=np.append(P, P[-1]).tolist(), u_f=np.append(UF, UF[-1]).tolist(), mass=m,
        rest_force=m * abs(GRAVITY), final_force=float(F[-1]), min_height=float(X.min()),
        max_complementarity=float(np.abs(product).max()),
        mean_complementarity=float(np.abs(product).mean()),
        max_constraint_violation=float(resid.max()),
        solve_time_s=solve_time, iterations=int(stats.get("iter_count", -1)),
        status=str(stats.get("return_status", "unknown")), success=ok and bool(stats.get("success", False)))


def rest_checks(r: ToyResult, tail_fraction: float = 0.2) -> dict:
    """Over the last fifth of the horizon: force vs m|g|, speed, height; and the lowest height."""
    n = len(r.t)
    tail = slice(int(np.floor((1 - tail_fraction) * (n - 1))), n)
    f, v, x = (np.asarray(a)[tail] for a in (r.f, r.v, r.x))
    return {
        "force_error_rel": float(np.abs(f - r.rest_force).max() / r.rest_force),
        "max_speed": float(np.abs(v).max()),
        "max_height": float(np.abs(x).max()),
        "min_height": r.min_height,
    }
