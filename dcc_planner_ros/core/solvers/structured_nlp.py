"""Ipopt's NLP functions built from one interval's derivatives, compiled once and cached.

CasADi differentiating the whole horizon expands the kinematics' second
derivatives N times (the exact Hessian of the momentum constraint alone is
about 400k instructions per knot). Here the derivatives of a single interval
``z_k = (chi_k, U_k, chi_{k+1})`` -- a contiguous slice of the decision vector
-- are generated once, mapped over the N intervals, and assembled into the
sparse Jacobian and Lagrangian Hessian Ipopt asks for. The library holds the
functions CasADi's Ipopt interface loads by name (``nlp_f``, ``nlp_g``,
``nlp_grad_f``, ``nlp_jac_g``, ``nlp_hess_l``...), so Ipopt runs on compiled
code with no Python in its loop.

Hessian choices (``solver.hessian``):

* ``gauss-newton``: J_r^T J_r of the cost's weighted residuals, plus the exact
  curvature of the cheap constraints (dynamics (37)-(43), |rho| = 1,
  friction cone, complementarity); the curvature of the kinematic equalities
  (44)-(46) and (53) is left out. Positive semi-definite where it matters.
* ``exact``: the full Lagrangian's Hessian of each interval.
* ``limited-memory``: no Hessian; Ipopt's L-BFGS.
"""

from __future__ import annotations

import casadi as ca

from .codegen import compile_functions
from ..problem.layout import N_REFERENCE


def _pad_columns(block: ca.MX, before: int, total: int) -> ca.MX:
    """[0 block 0] with `before` zero columns first, `total` columns in all."""
    rows, cols = block.shape
    parts = []
    if before:
        parts.append(ca.MX(rows, before))
    parts.append(block)
    after = total - before - cols
    if after:
        parts.append(ca.MX(rows, after))
    return ca.horzcat(*parts)


def build_nlp_functions(problem, hessian: str) -> list[ca.Function]:
    """The named functions of the NLP (x = w, p = references) for Ipopt."""
    N, nx, nu = problem.N, problem.nx, problem.nu
    step, nz, n_w = nx + nu, 2 * nx + nu, problem.n_w
    ng = problem.n_g_block

    # ---- one interval, as a function of z = (chi_k, U_k, chi_{k+1})
    z = ca.SX.sym("z", nz)
    ref = ca.SX.sym("ref", problem.interval.size1_in(3))
    wf = ca.SX.sym("knot_weights", problem.interval.size1_in(4))
    lam = ca.SX.sym("lam", ng)
    sigma = ca.SX.sym("sigma")
    args = (z[:nx], z[nx:step], z[step:], ref, wf)
    g, c = problem.interval(*args)
    jac = ca.Function("interval_jac", [z, ref, wf], [g, c, ca.jacobian(g, z), ca.gradient(c, z)])
    if hessian == "gauss-newton":
        r = problem.residual(*args)
        J_r = ca.jacobian(r, z)
        cheap = problem.cheap_constraints(*args)
        lam_cheap = lam[problem.cheap_rows.tolist()]
        H = sigma * (J_r.T @ J_r) + ca.hessian(ca.dot(lam_cheap, cheap), z)[0]
    elif hessian == "exact":
        H = ca.hessian(sigma * c + ca.dot(lam, g), z)[0]
    else:
        H = None

    # ---- the horizon: intervals mapped over N, blocks placed in the global matrices
    w = ca.MX.sym("x", n_w)
    p = ca.MX.sym("p", ref.numel())
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", N * ng)
    Z = ca.horzcat(*[w[k * step:k * step + nz] for k in range(N)])
    R = ca.repmat(p, 1, N)
    WF = ca.DM(problem.knot_weights).T
    G, C, JG, GC = jac.map(N, "serial")(Z, R, WF)
    f_total = ca.sum2(C)
    g_total = ca.vec(G)
    jac_rows = [_pad_columns(JG[:, k * nz:(k + 1) * nz], k * step, n_w) for k in range(N)]
    jac_g = ca.vertcat(*jac_rows)
    grad_f = 0
    for k in range(N):
        grad_f = grad_f + ca.vertcat(ca.MX(k * step, 1), GC[:, k], ca.MX(n_w - k * step - nz, 1))
    funcs = [
        ca.Function("nlp", [w, p], [f_total, g_total], ["x", "p"], ["f", "g"]),
        ca.Function("nlp_f", [w, p], [f_total], ["x", "p"], ["f"]),
        ca.Function("nlp_g", [w, p], [g_total], ["x", "p"], ["g"]),
        ca.Function("nlp_grad_f", [w, p], [f_total, grad_f], ["x", "p"], ["f", "grad_f_x"]),
        ca.Function("nlp_jac_g", [w, p], [g_total, jac_g], ["x", "p"], ["g", "jac_g_x"]),
        ca.Function("nlp_grad", [w, p, lam_f, lam_g],
                    [f_total, g_total, lam_f * grad_f + jac_g.T @ lam_g, ca.MX(p.numel(), 1)],
                    ["x", "p", "lam_f", "lam_g"], ["f", "g", "grad_gamma_x", "grad_gamma_p"]),
    ]
    if H is not None:
        hess = ca.Function("interval_hess", [z, ref, wf, lam, sigma], [ca.triu(H)])
        LAM = ca.reshape(lam_g, ng, N)
        HB = hess.map(N, "serial")(Z, R, WF, LAM, ca.repmat(lam_f, 1, N))
        H_total = ca.MX(n_w, n_w)
        for k in range(N):
            block = HB[:, k * nz:(k + 1) * nz]
            o = k * step
            padded = ca.vertcat(ca.MX(o, n_w), _pad_columns(block, o, n_w), ca.MX(n_w - o - nz, n_w))
            H_total = H_total + padded
        funcs.append(ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [ca.triu(H_total)],
                                 ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]))
    return funcs


def compiled_nlp_library(problem, hessian: str) -> str:
    """Path of the compiled library holding the NLP functions (built once per model and settings)."""
    funcs = build_nlp_functions(problem, hessian)
    compiled = compile_functions(funcs, f"dcc_nlp_{hessian.replace('-', '_')}", opt="-O1",
                                 return_path=True)
    return compiled


def nlp_source(problem) -> str | dict:
    """What Ipopt evaluates: the compiled library of the structured functions (``solver.derivatives:
    structured``), or the horizon's SX expressions, which CasADi differentiates (``casadi``)."""
    if problem.settings.solver.derivatives == "structured":
        return compiled_nlp_library(problem, problem.settings.solver.hessian)
    return problem.horizon_expressions()


def sqp_functions(problem, lib: str | dict) -> tuple[ca.Function, ca.Function, ca.Function]:
    """(jac_fg, hess_lag, fg) from the problem's NLP source `lib` (:func:`nlp_source`), as ``sqpmethod``
    takes them: f, its gradient, g and its Jacobian; the Lagrangian's Hessian (symmetric); f and g.
    With ``solver.derivatives: casadi`` CasADi differentiates the horizon's expressions instead."""
    if isinstance(lib, dict):
        x, p, f, g = lib["x"], lib["p"], lib["f"], lib["g"]
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
        jac_fg = ca.Function("jac_fg", [x, p], [f, ca.gradient(f, x), g, ca.jacobian(g, x)],
                             ["x", "p"], ["f", "grad_f_x", "g", "jac_g_x"])
        hess = ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0]
        hess_lag = ca.Function("hess_lag", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"],
                               ["hess_gamma_x_x"])
        return jac_fg, hess_lag, ca.Function("fg", [x, p], [f, g])
    x, p = ca.MX.sym("x", problem.n_w), ca.MX.sym("p", N_REFERENCE)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", len(problem.lbg))
    f, g = ca.external("nlp", lib)(x, p)
    _, grad_f = ca.external("nlp_grad_f", lib)(x, p)
    _, jac_g = ca.external("nlp_jac_g", lib)(x, p)
    hess = ca.triu2symm(ca.external("nlp_hess_l", lib)(x, p, lam_f, lam_g))
    jac_fg = ca.Function("jac_fg", [x, p], [f, grad_f, g, jac_g], ["x", "p"], ["f", "grad_f_x", "g", "jac_g_x"])
    hess_lag = ca.Function("hess_lag", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"],
                           ["hess_gamma_x_x"])
    return jac_fg, hess_lag, ca.Function("fg", [x, p], [f, g])
