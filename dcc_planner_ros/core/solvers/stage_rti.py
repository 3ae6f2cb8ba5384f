"""The bounded cycle on the stage form: SQP real-time iterations with a Riccati QP (HPIPM).

With ``horizon.interval_end: prediction`` every interval's rows and costs depend on (x_k, u_k)
alone, so the Lagrangian's Hessian is block diagonal by stage and the NLP is an optimal control
problem in the form HPIPM solves by Riccati recursion:

    variables   [x_0 u_0 x_1 u_1 ... x_N]
    constraints [gap_0 lincon_0 gap_1 lincon_1 ... lincon_N]
    gap_k     = F(x_k, u_k) - x_{k+1}           (the dynamics (37)-(43), Euler: minus the defect)
    lincon_k  = the knot rows of x_k (44)-(56), (k >= 1), then interval k's rows (46), (14), (102)

Each step evaluates the compiled functions of the Ipopt NLP (structured_nlp), permutes the rows
into that order, makes each stage's block of the exact Hessian positive definite by clipping its
eigenvalues (a convex QP that keeps the curvature of every direction that has it), and takes the
full QP step with the QP's multipliers. No line search: an l1-merit backtracking cut the steps to
1/32-1/4 on the walk's warm-start points (docs/design.md, "The stage form and a Riccati QP").

The solver is called as CasADi's nlpsol functions are (``solver(**args)``, ``solver.stats()``),
with the rows in the problem's own order.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .structured_nlp import sqp_functions


class StageRTI:
    """`steps` SQP steps of the problem's NLP, each QP solved by HPIPM on the stage form."""

    def __init__(self, problem, source, steps: int, qp_iterations: int = 30, eigen_floor: float = 1e-4):
        if problem.settings.horizon.interval_end != "prediction":
            raise ValueError("the Riccati QP needs the stage form: horizon.interval_end prediction")
        self.steps, self.eigen_floor = steps, eigen_floor
        N, nx, nu, nb = problem.N, problem.nx, problem.nu, problem.n_g_block
        self.n_w, step = problem.n_w, nx + nu
        defect, knot_rows, interval_rows = problem.rows.stage_split()   # knot_rows: of x_{k+1} in block k
        perm, sign = [], []
        for k in range(N + 1):
            if k < N:
                perm += list(k * nb + defect)
                sign += [-1.0] * nx
            if k >= 1:
                perm += list((k - 1) * nb + knot_rows)
                sign += [1.0] * len(knot_rows)
            if k < N:
                perm += list(k * nb + interval_rows)
                sign += [1.0] * len(interval_rows)
        self.perm, self.sign = np.array(perm), np.array(sign)
        n_g = len(self.perm)
        if sorted(self.perm.tolist()) != list(range(n_g)):
            raise AssertionError("the stage order is not a permutation of the NLP's rows")
        ng = [len(interval_rows)] + [len(knot_rows) + len(interval_rows)] * (N - 1) + [len(knot_rows)]

        self.jac_fg, self.hess_lag, self.fg = sqp_functions(problem, source)
        # the Jacobian's nonzeros in the stage order: an index map computed once on its pattern
        J_sp = self.jac_fg.sparsity_out(3)
        index = ca.DM(J_sp, np.arange(J_sp.nnz(), dtype=float))
        permuted = index[self.perm.tolist(), :]
        self.J_sp = permuted.sparsity()
        self.J_index = np.asarray(permuted.nonzeros(), dtype=int)
        J_rows = np.array(self.J_sp.get_triplet()[0])
        self.J_sign = self.sign[J_rows]
        # each stage's Hessian block, dense: where the exact Hessian's nonzeros fall in it
        H_sp = self.hess_lag.sparsity_out(0)
        h_rows, h_cols = (np.array(v) for v in H_sp.get_triplet())
        self.blocks = []
        for k in range(N + 1):
            o, e = k * step, min((k + 1) * step, self.n_w)
            inside = (h_rows >= o) & (h_rows < e)
            if np.any(inside != ((h_cols >= o) & (h_cols < e))):
                raise AssertionError("the Hessian couples two stages: the rows or costs read x_{k+1}")
            self.blocks.append((o, e, np.flatnonzero(inside), h_rows[inside] - o, h_cols[inside] - o))
        dense_rows, dense_cols = [], []
        for o, e, *_ in self.blocks:
            c, r = np.meshgrid(np.arange(o, e), np.arange(o, e), indexing="ij")
            dense_rows.append(r.ravel())
            dense_cols.append(c.ravel())
        self.H_sp = ca.Sparsity.triplet(self.n_w, self.n_w, np.concatenate(dense_rows).tolist(),
                                        np.concatenate(dense_cols).tolist())
        self.qp = ca.conic("stage_qp", "hpipm", {"h": self.H_sp, "a": self.J_sp}, {
            "N": N, "nx": [nx] * (N + 1), "nu": [nu] * N + [0], "ng": ng, "error_on_fail": False,
            "hpipm": {"iter_max": qp_iterations, "mode": "speed"}})
        self._stats: dict = {}

    def _convex_hessian(self, H_nz: np.ndarray) -> np.ndarray:
        """The stage blocks of the Hessian with their eigenvalues clipped at eigen_floor, as the
        nonzeros of H_sp (block after block, column-major)."""
        out = []
        for o, e, nz, r, c in self.blocks:
            B = np.zeros((e - o, e - o))
            B[r, c] = H_nz[nz]
            B = 0.5 * (B + B.T)
            lam, V = np.linalg.eigh(B)
            out.append(((V * np.maximum(lam, self.eigen_floor)) @ V.T).ravel(order="F"))
        return np.concatenate(out)

    def __call__(self, x0, p, lbx, ubx, lbg, ubg, lam_x0=None, lam_g0=None, **_) -> dict:
        t_start = time.perf_counter()
        perm, sign = self.perm, self.sign
        w = np.array(x0, dtype=float).ravel()
        p = np.asarray(p, dtype=float).ravel()
        lbx, ubx = np.asarray(lbx, dtype=float), np.asarray(ubx, dtype=float)
        lbg, ubg = np.asarray(lbg, dtype=float)[perm], np.asarray(ubg, dtype=float)[perm]
        # a row negated (the gaps) has its bounds negated and swapped
        lba0, uba0 = np.where(sign > 0, lbg, -ubg), np.where(sign > 0, ubg, -lbg)
        lam_g = np.zeros(len(perm)) if lam_g0 is None else np.asarray(lam_g0, dtype=float)
        lam_x = np.zeros(self.n_w) if lam_x0 is None else np.asarray(lam_x0, dtype=float)
        t_fun = t_qp = 0.0
        qp_iterations, ok = [], True
        for _ in range(self.steps):
            t0 = time.perf_counter()
            _, grad_f, g, J = self.jac_fg(w, p)
            H = self.hess_lag(w, p, 1.0, lam_g)
            t1 = time.perf_counter()
            g_stage = sign * np.asarray(g).ravel()[perm]
            J_stage = ca.DM(self.J_sp, self.J_sign * np.asarray(J.nonzeros())[self.J_index])
            H_convex = ca.DM(self.H_sp, self._convex_hessian(np.asarray(H.nonzeros())))
            res = self.qp(h=H_convex, g=grad_f, a=J_stage, lbx=lbx - w, ubx=ubx - w,
                          lba=lba0 - g_stage, uba=uba0 - g_stage)
            t_qp += time.perf_counter() - t1
            t_fun += t1 - t0
            qp_iterations.append(int(self.qp.stats().get("iter_count", -1)))
            d = np.asarray(res["x"]).ravel()
            if not np.all(np.isfinite(d)):
                ok = False
                break
            w = w + d                                                   # the full step
            lam_g = np.zeros(len(perm))
            lam_g[perm] = sign * np.asarray(res["lam_a"]).ravel()       # back to the NLP's rows
            lam_x = np.asarray(res["lam_x"]).ravel()
        f, g = self.fg(w, p)
        self._stats = {"iter_count": len(qp_iterations), "success": ok,
                       "return_status": "RTI_Steps_Done" if ok else "RTI_QP_Failed",
                       "qp_iterations": qp_iterations, "t_wall_nlp_functions": t_fun, "t_wall_qp": t_qp,
                       "t_wall_total": time.perf_counter() - t_start, "iterations": {}}
        return {"x": w, "f": float(f), "g": np.asarray(g).ravel(), "lam_g": lam_g, "lam_x": lam_x}

    def stats(self) -> dict:
        return self._stats
