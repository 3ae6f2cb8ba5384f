"""The benchmark suite (``dcc-planner bench``): medians and ratios measured in one run.

No test asserts a time; this is where speed is measured. Model cases time the
symbolic model's functions and their Jacobians through CasADi's virtual
machine and through compiled C, beside Pinocchio computing the same numbers.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pinocchio as pin

from ..core.solvers.codegen import CompileStats, compile_functions
from ..core.model.robot_model import RobotModel
from ..core.settings import flatten, load_robot_settings
from ..core.model.symbolic_model import SymbolicModel
from .model_check import random_configuration


INSTRUCTION_SETS = ("sse4_2", "avx", "avx2", "fma", "avx512f")
"""The CPU's vector extensions a results table names (the compiled functions use none of them:
core/solvers/codegen.py; the solver's linear algebra may)."""


def machine() -> dict:
    """Cores, CPU model and its vector extensions, architecture and versions of this machine."""
    cpu, flags = "", set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name") and not cpu:
                    cpu = line.split(":", 1)[1].strip()
                if line.startswith("flags"):
                    flags = set(line.split(":", 1)[1].split())
                    break
    except OSError:
        pass
    return {"cores": os.cpu_count(), "cpu": cpu or platform.processor(), "architecture": platform.machine(),
            "instruction_sets": [name for name in INSTRUCTION_SETS if name in flags],
            "python": platform.python_version(), "casadi": ca.__version__, "pinocchio": pin.__version__}


def _median_time(fn, repeats: int, inner: int) -> float:
    """Median over `repeats` of the mean time of `inner` calls [s]."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t0) / inner)
    return statistics.median(samples)


def model_cases(robot_name: str = "icub", batch: int = 200, repeats: int = 7, progress=None) -> list[dict]:
    """Evaluation time per configuration of CoM, CMM, feet and their Jacobians: VM, compiled C, Pinocchio."""
    settings = load_robot_settings(robot_name)
    robot = RobotModel(settings.robot)
    t0 = time.perf_counter()
    sym = SymbolicModel(robot)
    x = ca.vertcat(sym.p_B, sym.rho_B, sym.s)
    feet = sym.feet(sym.p_B, sym.rho_B, sym.s)
    values = ca.Function("model_values", [x], [sym.com_expr, ca.jacobian(sym.momentum_expr, sym.nu),
                                               feet[0], feet[1], feet[2], feet[3]])
    jac_in = ca.vertcat(sym.com_expr, sym.momentum_expr, ca.vec(sym.contact_points_expr))
    jacobians = ca.Function("model_jacobians", [x, sym.nu], [ca.jacobian(jac_in, x)])
    build_s = time.perf_counter() - t0
    rng = np.random.default_rng(1)
    qs = [random_configuration(robot, rng) for _ in range(batch)]
    X = np.array([np.concatenate(robot.planner_state(q)) for q in qs]).T
    NU = rng.normal(size=(6 + robot.n_joints, batch))
    CompileStats.compile_s = 0.0
    compiled_values, compiled_jac = compile_functions([values, jacobians], f"bench_model_{robot_name}")
    compile_s = CompileStats.compile_s
    cases = []

    def case(name, fn, instructions=None):
        per = _median_time(fn, repeats, 1) / batch
        cases.append({"name": name, "robot": robot_name, "n_joints": robot.n_joints,
                      "time_per_eval_us": per * 1e6, "instructions": instructions})
        if progress:
            progress(len(cases), 7, name)

    mv, mj = values.map(batch), jacobians.map(batch)
    cv, cj = compiled_values.map(batch), compiled_jac.map(batch)
    case("model: CoM+CMM+feet, CasADi VM", lambda: mv(X), values.n_instructions())
    case("model: CoM+CMM+feet, compiled C", lambda: cv(X), values.n_instructions())
    m, d = robot.model, robot.data

    def pinocchio_values():
        for q in qs:
            pin.computeCentroidalMap(m, d, q)
            pin.centerOfMass(m, d, q, False)
            pin.updateFramePlacements(m, d)

    case("model: CoM+CMM+feet, Pinocchio", pinocchio_values)
    case("model: Jacobians of CoM, h, contact points, CasADi VM", lambda: mj(X, NU), jacobians.n_instructions())
    case("model: Jacobians of CoM, h, contact points, compiled C", lambda: cj(X, NU), jacobians.n_instructions())

    def pinocchio_jacobians():
        for q in qs:
            pin.computeCentroidalMapTimeVariation(m, d, q, np.zeros(m.nv))
            pin.jacobianCenterOfMass(m, d, q, False)
            pin.computeJointJacobians(m, d, q)

    case("model: Jacobians (CoM, CMM dot, joints), Pinocchio", pinocchio_jacobians)
    # the exact Hessian of the momentum constraint (46), lam^T h^w(q, nu): what derivative strategies avoid
    lam = ca.SX.sym("lam", 3)
    hess = ca.Function("momentum_hessian", [x, sym.nu, lam],
                       [ca.hessian(ca.dot(lam, sym.momentum_expr[3:6]), ca.vertcat(x, sym.nu))[0]])
    LAM = rng.normal(size=(3, batch))
    mh = hess.map(batch)
    case("model: exact Hessian of the momentum constraint (46), CasADi VM", lambda: mh(X, NU, LAM),
         hess.n_instructions())
    ref_vm, ref_c, ref_pin = (cases[i]["time_per_eval_us"] for i in range(3))
    for c in cases[:3]:
        c["ratio_to_compiled"] = c["time_per_eval_us"] / ref_c
    for c in cases[3:]:
        c["ratio_to_compiled"] = c["time_per_eval_us"] / cases[4]["time_per_eval_us"]
    cases[0]["build_s"] = build_s
    cases[1]["compile_s"] = compile_s
    return cases


PLANNER_CASES = {
    # name: settings changes against the robot's params file
    "exact Hessian (structured, compiled)": {"solver.hessian": "exact"},
    "exact Hessian, no plan library (the first plan a cold start)": {"solver.hessian": "exact",
                                                                     "solver.plan_library": ""},
    "exact Hessian, bounded cycle (5 SQP steps)": {"solver.hessian": "exact", "solver.mode": "rti"},
    "exact Hessian, checked cycle (Ipopt stopped at the plan checks)": {"solver.hessian": "exact",
                                                                       "solver.mode": "checked"},
    "exact Hessian, fixed barrier 1e-2": {"solver.hessian": "exact", "solver.warm_start_mu": 1e-2,
                                          "solver.extra_ipopt_options": "mu_target=0.01"},
    "exact Hessian, bounded cycle on the stage form (3 SQP steps, HPIPM)": {
        "solver.hessian": "exact", "solver.mode": "rti", "solver.rti_qp": "hpipm", "solver.rti_steps": 3,
        "horizon.interval_end": "prediction"},
    "exact Hessian, stage form (Ipopt converged)": {"solver.hessian": "exact", "horizon.interval_end": "prediction"},
    "exact Hessian, held shift (the last knot repeated)": {"solver.hessian": "exact", "solver.shift": "hold"},
    "exact Hessian, contact points as states (44)": {"solver.hessian": "exact", "contact.points": "states"},
    "Gauss-Newton Hessian (structured, compiled)": {"solver.hessian": "gauss-newton"},
    "limited-memory Hessian (structured, compiled)": {"solver.hessian": "limited-memory"},
    "exact Hessian, 10 knots of 0.2 s": {"horizon.knots": 10, "horizon.dt": 0.2, "walk.advance_knots": 1},
    "exact Hessian, 15 knots of 0.1 s": {"horizon.knots": 15},
}


def selected(names, only: list | None) -> list[str]:
    """The case names that ``--case`` texts select, in their order: a text that is a whole name selects
    that case alone (the turning walk is "icub turning", inside "icub turning in place"), any other
    text every case whose name contains it; no text, every case."""
    names = list(names)
    if not only:
        return names
    return [n for n in names if any(o == n if o in names else o in n for o in only)]


def planner_cases(robot_name: str = "icub", cycles: int = 5, progress=None, only: list | None = None) -> list[dict]:
    """Receding-horizon cycles from a standing start towards a goal 1 m ahead, per derivative strategy.

    Start-up (building the NLP, generating and compiling C, cached on disk) is reported apart from
    the cycle times; the cold solve (the first cycle) apart from the warm-started ones.
    """
    from ..core.solvers.codegen import CompileStats
    from ..core.problem.ocp import DCCProblem
    from ..core.planning.references import Goal
    from .walk import iteration_costs, run_walk

    base = load_robot_settings(robot_name)
    robot = RobotModel(base.robot)
    sym = SymbolicModel(robot)
    out = []
    names = selected(PLANNER_CASES, only)
    for name in names:
        changes = PLANNER_CASES[name]
        settings = base.replace(**changes, **{"walk.max_cycles": cycles})
        CompileStats.compile_s = 0.0
        t0 = time.perf_counter()
        problem = DCCProblem(robot, settings, sym)
        startup = time.perf_counter() - t0
        summary, rec = run_walk(settings, Goal(1.0, 0.0, 0.0), progress=lambda line: None, problem=problem)
        warm = np.array(rec.solve_time_s[1:]) if len(rec.solve_time_s) > 1 else np.array([np.nan])
        dt_adv = settings.walk.advance_knots * settings.horizon.dt
        out.append({
            "name": f"planner: {name}", "robot": robot_name, "knots": settings.horizon.knots,
            "dt": settings.horizon.dt, "n_joints": robot.n_joints, "variables": problem.n_w,
            "constraints": problem.N * problem.n_g_block,
            "startup_s": startup, "compile_s": CompileStats.compile_s,
            "cold_solve_s": rec.solve_time_s[0], "cold_iterations": rec.iterations[0],
            "first_plan_s": rec.solve_time_s[0], "first_plan_attempts": rec.attempts[0],
            "warm_cycle_s": {"median": float(np.median(warm)), "p95": float(np.percentile(warm, 95))},
            "iterations_median": float(np.median(rec.iterations[1:] or rec.iterations)),
            "real_time_factor": float(np.median(warm)) / dt_adv,
            **iteration_costs(rec, first=1),      # what bounds the warm cycles
            "failed_solves": summary["failed_solves"], "cycles": len(rec.solve_time_s),
            "statuses": sorted(set(rec.status)),
        })
        if progress:
            progress(len(out), len(names), name)
    return out


@dataclass(frozen=True)
class Scenario:
    """A walk of the scenario suite: the robot, its goal (x, y, yaw), the settings changed from the
    robot's config, and its cycles before giving up (walk.max_cycles; None: the suite's): the long
    walks' is what they take at half targets.com_speed, with a margin."""

    robot: str
    goal: tuple
    changes: dict = field(default_factory=dict)
    max_cycles: int | None = None


SCENARIOS = {
    # the walks ahead and in every direction, one config
    "icub straight 1 m": Scenario("icub", (1.0, 0.0, 0.0)),
    "icub to the left": Scenario("icub", (0.0, 0.3, 0.0)),
    "icub to the right": Scenario("icub", (0.0, -0.3, 0.0)),
    "icub backwards": Scenario("icub", (-0.5, 0.0, 0.0)),
    "icub turning in place": Scenario("icub", (0.0, 0.0, 1.57)),
    "icub diagonal with a turn": Scenario("icub", (0.5, -0.3, -0.8)),
    "icub forward-left": Scenario("icub", (0.3, 0.3, 0.0)),
    "icub turning": Scenario("icub", (0.5, 0.2, 0.5)),
    # the long walks, across a room
    "icub straight 3 m": Scenario("icub", (3.0, 0.0, 0.0), max_cycles=250),
    "icub backwards 2 m": Scenario("icub", (-2.0, 0.0, 0.0), max_cycles=200),
    "icub 1 m to the left": Scenario("icub", (0.0, 1.0, 0.0), max_cycles=150),
    "icub 1 m to the right": Scenario("icub", (0.0, -1.0, 0.0), max_cycles=150),
    "icub full turn in place": Scenario("icub", (0.0, 0.0, 3.14), max_cycles=100),
    "icub 2 m ahead, 1 m left, turning": Scenario("icub", (2.0, 1.0, 1.57), max_cycles=250),
    # the complementarity variants (Table 3 of the report)
    "icub 0.5 m dcc/tanh": Scenario("icub", (0.5, 0.0, 0.0)),
    "icub 0.5 m dcc/relaxed": Scenario("icub", (0.5, 0.0, 0.0), {"contact.planar": "relaxed"}),
    "icub 0.5 m hyperbolic/tanh": Scenario("icub", (0.5, 0.0, 0.0), {"contact.normal": "hyperbolic"}),
    "icub 0.5 m hyperbolic/relaxed": Scenario("icub", (0.5, 0.0, 0.0), {"contact.normal": "hyperbolic",
                                                                        "contact.planar": "relaxed"}),
    "icub 0.5 m classical/tanh": Scenario("icub", (0.5, 0.0, 0.0), {"contact.normal": "classical"}),
    "icub 0.5 m classical/relaxed": Scenario("icub", (0.5, 0.0, 0.0), {"contact.normal": "classical",
                                                                       "contact.planar": "relaxed"}),
    "talos 0.5 m": Scenario("talos", (0.5, 0.0, 0.0)),
    "talos to the side": Scenario("talos", (0.0, 0.3, 0.0)),
    "talos straight 2 m": Scenario("talos", (2.0, 0.0, 0.0), max_cycles=200),
}


def alternating(touchdowns: list[dict]) -> bool:
    """Whether consecutive touchdowns are of different feet."""
    feet = [t["foot"] for t in touchdowns]
    return all(a != b for a, b in zip(feet, feet[1:]))


def scenario_case(name: str, settings, summary: dict, folder=None) -> dict:
    """A scenario's row (the results' case) from its walk's summary.json and the settings it walked with."""
    scenario = SCENARIOS[name]
    tds = summary["touchdowns"]
    return {"name": f"scenario: {name}", "robot": scenario.robot, "goal": list(scenario.goal),
            "complementarity": settings.contact.normal, "planar": settings.contact.planar,
            "knots": settings.horizon.knots, "dt": settings.horizon.dt,
            "reached": summary["reached"], "final_goal_error_m": summary["final_goal_error_m"],
            "final_yaw_error_rad": summary["final_yaw_error_rad"], "touchdowns": len(tds),
            "alternating": alternating(tds), "failed_solves": summary["failed_solves"],
            "average_speed_m_s": summary["average_speed_m_s"], "sim_time_s": summary["sim_time_s"],
            "reached_at_s": summary["reached_at_s"],
            "middle_third_speed_m_s": summary["middle_third_speed_m_s"],
            "longest_stance_without_step_s": summary["longest_stance_without_step_s"],
            "target_com_speed_m_s": summary["target_com_speed_m_s"],
            "cold_solve_s": None, "warm_cycle_s": {"median": summary["solve_time_s"]["median"],
                                                       "p95": summary["solve_time_s"]["p95"]},
            "iterations_median": summary["iterations_median"], "iterations_total": summary["iterations_total"],
            "real_time_factor": summary["real_time_factor"],
            "max_complementarity_residual": summary["max_complementarity_residual"],
            "max_com_consistency_error": summary["max_com_consistency_error"],
            "max_friction_violation": summary["max_friction_violation"],
            "max_loaded_slip_speed_m_s": summary["max_loaded_slip_speed_m_s"],
            "max_contact_product_N_m": summary["max_contact_product_N_m"],
            "converged_plans": summary["converged_plans"],
            "mode_searches": summary["mode_searches"], "mode_searches_kept": summary["mode_searches_kept"],
            "out": str(folder) if folder else None}


def scenario_cases(only: list | None = None, max_cycles: int = 100, progress=None, out_dir=None,
                   on_case=None) -> list[dict]:
    """Closed-loop walks (``dcc-planner walk``) of the scenarios in every direction, with their figures;
    `on_case` is called with each row as its walk ends."""
    from pathlib import Path

    from ..core.planning.references import Goal
    from .walk import run_walk

    out = []
    names = selected(SCENARIOS, only)
    for i, name in enumerate(names):
        scenario = SCENARIOS[name]
        robot, goal = scenario.robot, scenario.goal
        settings = load_robot_settings(robot).replace(**scenario.changes,
                                                      **{"walk.max_cycles": scenario.max_cycles or max_cycles})
        folder = Path(out_dir) / name.replace(" ", "_").replace("/", "-").replace(",", "") if out_dir else None
        summary, _ = run_walk(settings, Goal(*goal), out=folder,
                              progress=(lambda line: progress(i, len(names), f"{name}: {line}")) if progress else
                              (lambda line: None))
        out.append(scenario_case(name, settings, summary, folder))
        if on_case is not None:
            on_case(out[-1])
        if progress:
            progress(i + 1, len(names), name)
    return out


COLD_STARTS = {
    # name: the params file's weight doubled (None: the config as it is): the cold starts from standing
    "config": None,
    "CoM-velocity weight x2": "weights.com_velocity",
    "force-distribution weight x2": "weights.force_distribution",
}
COLD_START_DISTANCES = (0.5, 1.0, 2.0)


def cold_start_cases(robots: list[str], only: list | None = None, distances=COLD_START_DISTANCES,
                     progress=None) -> list[dict]:
    """The first plan from standing without the shipped plans (``dcc-planner plans --distance``), towards
    a goal in each of the 8 directions at each distance, with the config and with each of its weights
    in COLD_STARTS doubled (a new problem: its own fingerprint, no shipped plan); one case per cold
    start, then one per robot and change with the median and max over its cold starts."""
    import tempfile
    from pathlib import Path

    from ..core.planning.plan_library import DIRECTIONS
    from .plan_library_build import build_plan_library

    out, done = [], []
    jobs = [(robot, name) for robot in robots for name in selected(COLD_STARTS, only)]
    total = len(jobs) * len(DIRECTIONS) * len(distances)
    for robot, name in jobs:
        settings = load_robot_settings(robot)
        weight = COLD_STARTS[name]
        if weight is not None:
            settings = settings.replace(**{weight: 2.0 * dict(flatten(settings))[weight]})
        label = f"{robot} {name}"

        def solved(line: str) -> None:
            done.append(line)
            if progress:
                progress(len(done), total, line)
        with tempfile.TemporaryDirectory() as folder:
            records = build_plan_library(settings, folder=Path(folder), distances=list(distances), progress=solved)
        cases = [{"name": f"cold: {label} {r['direction']} {r['goal_distance_m']:g} m", "robot": robot,
                  "change": name, "direction": r["direction"], "distance_m": r["goal_distance_m"],
                  "success": r["success"], "status": r["status"], "iterations": r["iterations"],
                  "time_s": r["solve_time_s"], "lifted": r["lifted"], "passes": r["kept"],
                  "attempts": r["attempts"]} for r in records]
        out += cases
        its = np.array([c["iterations"] for c in cases], dtype=float)
        times = np.array([c["time_s"] for c in cases])
        out.append({"name": f"cold: {label}: all", "robot": robot, "change": name, "summary": True,
                    "direction": f"all {len(cases)}", "distance_m": None,
                    "converged": sum(c["success"] for c in cases), "stepping": sum(bool(c["lifted"]) for c in cases),
                    "passing": sum(c["passes"] for c in cases), "count": len(cases),
                    "iterations": {"median": float(np.median(its)), "max": float(its.max())},
                    "time_s": {"median": float(np.median(times)), "max": float(times.max())}})
    return out


PHYSICS = {
    # the walks tracked in MuJoCo (``dcc-planner sim``): the scenario suite's, as they are named there
    name: SCENARIOS[name] for name in ("icub straight 1 m", "icub to the left", "talos 0.5 m", "icub straight 3 m",
                                       "icub backwards 2 m", "icub 1 m to the left", "icub 1 m to the right",
                                       "icub full turn in place", "icub 2 m ahead, 1 m left, turning",
                                       "talos straight 2 m")
}


def physics_cases(only: list | None = None, max_cycles: int = 100, progress=None, out_dir=None) -> list[dict]:
    """Walks in MuJoCo (``dcc-planner sim``): the plan tracked by the whole-body controller."""
    import tempfile
    from pathlib import Path

    from ..core.planning.references import Goal
    from .sim import run

    out = []
    names = selected(PHYSICS, only)
    for i, name in enumerate(names):
        scenario = PHYSICS[name]
        robot, goal = scenario.robot, scenario.goal
        settings = load_robot_settings(robot).replace(**scenario.changes)
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(out_dir) / ("sim_" + name.replace(" ", "_").replace(",", "")) if out_dir else Path(tmp)
            s = run(settings, Goal(*goal), folder, scenario.max_cycles or max_cycles,
                    progress=(lambda line: progress(i, len(names), f"{name}: {line}")) if progress else
                    (lambda line: None))
        out.append({"name": f"physics: {name}", "robot": robot, "goal": list(goal),
                    "reached": s["reached"], "final_goal_error_m": s["final_goal_error_m"],
                    "fell": s["fell"], "fall_time_s": s["fall_time_s"], "stance_slip_max_m": s["stance_slip_max_m"],
                    "normal_force_rms_of_weight": (s["tracking"] or {}).get("normal_force_rms_of_weight",
                                                                            {"left": float("nan"),
                                                                             "right": float("nan")}),
                    "touchdowns": len(s["touchdowns"]), "failed_solves": s["failed_solves"], "cycles": s["cycles"],
                    "solve_time_s_median": s["solve_time_s"]["median"], "sim_time_s": s["sim_time_s"],
                    "iterations_median": s["iterations_median"],
                    "longest_stance_without_step_s": s.get("longest_stance_without_step_s"),
                    "middle_third_speed_m_s": s.get("middle_third_speed_m_s"),
                    "out": str(folder) if out_dir else None})
        if progress:
            progress(i + 1, len(names), name)
    return out


def run_bench(suites: list[str], robots: list[str], progress=None, cycles: int = 5, only: list | None = None,
              out_dir=None, distances=COLD_START_DISTANCES, on_case=None) -> dict:
    """All requested suites, one JSON document, with the commit the code was at when they started;
    `on_case(document so far)` after each scenario walk, so that a long suite stopped keeps its walks."""
    from .results_markdown import commit
    out = {"machine": machine(), "commit": commit(), "cases": []}
    for robot in robots:
        if "model" in suites:
            out["cases"] += model_cases(robot, progress=progress)
        if "planner" in suites:
            out["cases"] += planner_cases(robot, cycles=cycles, progress=progress, only=only)
        if "solvers" in suites:
            from .solver_bench import solver_cases
            out["cases"] += solver_cases(load_robot_settings(robot), repeats=min(cycles, 3), progress=progress)
    if "cold" in suites:
        out["cases"] += cold_start_cases(robots, only=only, distances=distances, progress=progress)
    if "scenarios" in suites:
        done = list(out["cases"])

        def walked(case: dict) -> None:
            done.append(case)
            if on_case is not None:
                on_case({**out, "cases": list(done)})
        out["cases"] += scenario_cases(only=only, progress=progress, out_dir=out_dir, on_case=walked)
    if "physics" in suites:
        out["cases"] += physics_cases(only=only, progress=progress, out_dir=out_dir)
    return out


def format_table(result: dict) -> str:
    """A plain-text table of the cases."""
    lines = [f"machine: {result['machine']['cores']} cores, {result['machine']['cpu']}"]
    for c in result["cases"]:
        if c["name"].startswith("scenario"):
            lines.append(f"{c['name']:40s} {'reached' if c['reached'] else 'NOT reached':11s} error "
                         f"{c['final_goal_error_m']:.3f} m  {c['touchdowns']} touchdowns"
                         f"{' alternating' if c['alternating'] else ''}  failed {c['failed_solves']}  "
                         f"{c['average_speed_m_s']:.3f} m/s  solve median {c['warm_cycle_s']['median']:.1f} s  "
                         f"complementarity {c['max_complementarity_residual']:.1e}  "
                         f"CoM {c['max_com_consistency_error']:.1e} m  "
                         f"loaded slip {c['max_loaded_slip_speed_m_s']:.1e} m/s  "
                         f"h n^T f {c['max_contact_product_N_m']:.1e} N m  "
                         f"yaw error {c['final_yaw_error_rad']:.3f} rad  "
                         f"mode searches {c['mode_searches']} ({c['mode_searches_kept']} kept)")
        elif c["name"].startswith("solver"):
            if "error" in c:
                lines.append(f"{c['robot']:6s} {c['name']:62s} error: {c['error']}")
            else:
                lines.append(f"{c['robot']:6s} {c['name']:62s} {c['warm_cycle_s']['median']:7.3f} s  "
                             f"it {c['iterations_median']:4d}  RTF {c['real_time_factor']:6.2f}  "
                             f"violation {c['constraint_violation']:.1e}  cost {c['cost']:.1f} "
                             f"(converged {c['reference_cost']:.1f})  first control off by "
                             f"{c['first_control_difference']:.2f}  {c['status']}")
        elif c["name"].startswith("cold") and c.get("summary"):
            lines.append(f"{c['name']:58s} converged {c['converged']}/{c['count']}  stepping {c['stepping']}  "
                         f"iterations median {c['iterations']['median']:.0f} max {c['iterations']['max']:.0f}  "
                         f"time median {c['time_s']['median']:.1f} s max {c['time_s']['max']:.1f} s")
        elif c["name"].startswith("cold"):
            lines.append(f"{c['name']:58s} {c['status']:28s} {c['iterations']:5d} it  {c['time_s']:6.1f} s  "
                         f"{'lifts ' + ', '.join(c['lifted']) if c['lifted'] else 'stands'}")
        elif c["name"].startswith("physics"):
            lines.append(f"{c['name']:40s} {'reached' if c['reached'] else 'NOT reached':11s} error "
                         f"{c['final_goal_error_m']:.3f} m  {'fell' if c['fell'] else 'did not fall'}  "
                         f"stance slip {1e3 * c['stance_slip_max_m']:.1f} mm  "
                         f"failed {c['failed_solves']}/{c['cycles']}")
        elif "warm_cycle_s" in c:
            first = c["first_plan_attempts"]
            start = "a shipped plan" if first and first[0].startswith("library") else "cold"
            lines.append(f"{c['robot']:6s} {c['name']:58s} start-up {c['startup_s']:6.1f} s  first plan "
                         f"{c['first_plan_s']:6.1f} s ({c['cold_iterations']} it, {start})  warm median "
                         f"{c['warm_cycle_s']['median']:6.2f} s p95 {c['warm_cycle_s']['p95']:6.2f} s  "
                         f"it {c['iterations_median']:.0f}  RTF {c['real_time_factor']:.1f}  "
                         f"{c['time_per_iteration_ms']:.0f} ms/it ({100 * c['function_time_share']:.0f} % in functions, "
                         f"{100 * c['inertia_correction_share']:.0f} % corrected)  shift {c['shift_time_s_median']:.2f} s  "
                         f"failed {c['failed_solves']}/{c['cycles']}")
        if "time_per_eval_us" in c:
            ins = f"{c['instructions']:>7d} instr" if c.get("instructions") else " " * 13
            lines.append(f"{c['robot']:6s} {c['name']:58s} {c['time_per_eval_us']:9.2f} us/eval"
                         f"  {ins}  x{c['ratio_to_compiled']:.2f} of compiled")
    return "\n".join(lines)
