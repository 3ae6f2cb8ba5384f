"""The toy problem's figures and the authors' parameter study (``dcc-planner toy``)."""

from __future__ import annotations

import numpy as np

from ..core.settings import NORMAL_KINDS
from ..core.settings import Settings
from .toy_problem import ToyResult, solve_toy

# The authors' published means on their machine (from the method's paper).
PUBLISHED = {
    "dcc": {"solve_time_s": 0.052, "mean_complementarity": 1.27e-3},
    "classical": {"solve_time_s": 0.080, "mean_complementarity": 2.05e-3},
    "hyperbolic": {"solve_time_s": 0.092, "mean_complementarity": 2.02e-3},
}
MASSES = np.round(np.linspace(0.1, 1.0, 10), 3)
HEIGHTS = np.round(np.linspace(0.05, 0.5, 10), 3)
COLORS = {"dcc": "tab:blue", "hyperbolic": "tab:orange", "classical": "tab:green"}


def plot_toy(results: list[ToyResult], path) -> None:
    """Height, velocity, contact force, propeller force and x*f against time, one line per variant."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(5, 1, figsize=(8, 11), sharex=True)
    for r in results:
        t = np.asarray(r.t)
        kw = {"color": COLORS.get(r.complementarity), "label": r.complementarity, "lw": 1.5}
        axes[0].plot(t, 1e3 * np.asarray(r.x), **kw)
        axes[1].plot(t, r.v, **kw)
        axes[2].plot(t, r.f, **kw)
        axes[3].step(t, r.p, where="post", **kw)
        axes[4].plot(t, 1e3 * np.asarray(r.x) * np.asarray(r.f), **kw)
    rest = results[0].rest_force
    axes[2].axhline(rest, color="k", ls=":", lw=1, label=f"m|g| = {rest:.3f} N")
    labels = ["height x [mm]", "velocity v [m/s]", "contact force f [N]", "propeller p [N]",
              "x f [mN m]"]
    for ax, lab in zip(axes, labels):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].set_yscale("symlog", linthresh=1.0)
    axes[2].legend(loc="lower right")
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Falling mass (m = {results[0].mass} kg, x0 = {results[0].x[0]} m): "
                 "the three normal-complementarity variants")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sweep(settings: Settings, progress=None) -> dict:
    """Mass sweep (solve time) and initial-height sweep (mean complementarity) for each variant."""
    runs = []
    total = len(NORMAL_KINDS) * (len(MASSES) + len(HEIGHTS))
    for kind in NORMAL_KINDS:
        for m in MASSES:
            r = solve_toy(settings, kind, mass=float(m))
            runs.append({"study": "mass", "complementarity": kind, "mass": float(m),
                         "initial_height": settings.toy.initial_height, "solve_time_s": r.solve_time_s,
                         "iterations": r.iterations, "mean_complementarity": r.mean_complementarity,
                         "success": r.success})
            if progress:
                progress(len(runs), total, f"{kind} m={m}")
        for h in HEIGHTS:
            r = solve_toy(settings, kind, initial_height=float(h))
            runs.append({"study": "height", "complementarity": kind, "mass": settings.toy.mass,
                         "initial_height": float(h), "solve_time_s": r.solve_time_s,
                         "iterations": r.iterations, "mean_complementarity": r.mean_complementarity,
                         "success": r.success})
            if progress:
                progress(len(runs), total, f"{kind} x0={h}")
    summary = {}
    for kind in NORMAL_KINDS:
        mass_runs = [r for r in runs if r["complementarity"] == kind and r["study"] == "mass"]
        height_runs = [r for r in runs if r["complementarity"] == kind and r["study"] == "height"]
        summary[kind] = {
            "mean_solve_time_s": float(np.mean([r["solve_time_s"] for r in mass_runs])),
            "mean_complementarity": float(np.mean([r["mean_complementarity"] for r in height_runs])),
            "failed": sum(not r["success"] for r in mass_runs + height_runs),
            "published": PUBLISHED[kind],
        }
    return {"runs": runs, "summary": summary}


def sweep_table(result: dict) -> str:
    """A Markdown table: ours against the authors' published means."""
    lines = ["| variant | mean solve time, mass sweep [s] | authors' [s] | mean complementarity, "
             "height sweep [N m] | authors' [N m] | failed solves |",
             "|---|---|---|---|---|---|"]
    for kind, s in result["summary"].items():
        lines.append(f"| {kind} | {s['mean_solve_time_s']:.3f} | {s['published']['solve_time_s']:.3f} | "
                     f"{s['mean_complementarity']:.2e} | {s['published']['mean_complementarity']:.2e} | "
                     f"{s['failed']} |")
    return "\n".join(lines)


def plot_sweep(result: dict, path) -> None:
    """Solve time against mass, mean complementarity against initial height, per variant."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    for kind in NORMAL_KINDS:
        mr = [r for r in result["runs"] if r["complementarity"] == kind and r["study"] == "mass"]
        hr = [r for r in result["runs"] if r["complementarity"] == kind and r["study"] == "height"]
        a.plot([r["mass"] for r in mr], [r["solve_time_s"] for r in mr], "o-", color=COLORS[kind], label=kind)
        b.plot([r["initial_height"] for r in hr], [r["mean_complementarity"] for r in hr], "o-",
               color=COLORS[kind], label=kind)
    a.set(xlabel="mass [kg]", ylabel="solve time [s]", title="mass sweep (x0 = 0.1 m)")
    b.set(xlabel="initial height x0 [m]", ylabel="mean |x f| [N m]", title="height sweep (m = 0.2 kg)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
