"""The ``dcc-planner`` command: one subcommand per job, each a thin call into the ROS-free core."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # Ipopt + MUMPS can deadlock with threads


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments in one line and exits 2."""

    def error(self, message: str) -> None:  # noqa: D401
        self.exit(2, f"{self.prog}: error: {message}\n")


def _settings_error_exit(e: Exception) -> None:
    print(f"dcc-planner: {e}", file=sys.stderr)
    raise SystemExit(2)


def cmd_model_check(args) -> int:
    from .model_check import model_check
    from .progress import Progress
    from .robot_model import RobotModel
    from .settings import load_robot_settings

    settings = load_robot_settings(args.robot, args.params)
    robot = RobotModel(settings.robot)
    bar = Progress(f"model-check {args.robot}", args.samples)
    result = model_check(robot, args.samples, seed=args.seed, progress=bar)
    bar.close()
    worst = max(result["max_error"].values())
    result["tolerance"] = args.tolerance
    result["passed"] = worst <= args.tolerance
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for k, v in result["max_error"].items():
            print(f"{k:14s} max error {v:.3e}")
    return 0 if result["passed"] else 1


def cmd_toy(args) -> int:
    from .complementarity import NORMAL_KINDS
    from .progress import Progress
    from .settings import load_robot_settings
    from .toy_problem import rest_checks, solve_toy
    from .toy_study import plot_sweep, plot_toy, sweep, sweep_table

    settings = load_robot_settings("icub", args.params)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    kinds = list(NORMAL_KINDS) if args.complementarity == "all" else [args.complementarity]
    results = []
    for kind in kinds:
        r = solve_toy(settings, kind)
        c = rest_checks(r)
        print(f"{kind:10s} {r.status:16s} {r.iterations:4d} it {r.solve_time_s:6.3f} s  "
              f"final f {r.final_force:.4f} N (m|g| {r.rest_force:.4f})  tail |v| <= {c['max_speed']:.1e}  "
              f"tail x <= {c['max_height']:.1e}  min x {c['min_height']:.1e}  max|xf| {r.max_complementarity:.2e}")
        results.append(r)
    doc = results[0].to_json() if len(results) == 1 else {
        "complementarity": "all", "runs": [r.to_json() for r in results]}
    (out / "toy.json").write_text(json.dumps(doc))
    plot_toy(results, out / "toy.png")
    print(f"wrote {out / 'toy.json'} and {out / 'toy.png'}")
    ok = all(r.success for r in results)
    if args.sweep:
        bar = Progress("toy sweep")
        study = sweep(settings, progress=bar)
        bar.close()
        table = sweep_table(study)
        (out / "sweep.json").write_text(json.dumps(study, indent=1))
        (out / "sweep.md").write_text(table + "\n")
        plot_sweep(study, out / "sweep.png")
        print(table)
        print(f"wrote {out / 'sweep.json'}, {out / 'sweep.md'} and {out / 'sweep.png'}")
    return 0 if ok else 1


def cmd_walk(args) -> int:
    from .receding_horizon import Goal
    from .settings import load_robot_settings
    from .walk import run_walk

    settings = load_robot_settings(args.robot, args.params)
    changes = {}
    if args.complementarity:
        changes["contact.normal"] = args.complementarity
    if args.planar:
        changes["contact.planar"] = args.planar
    if args.max_cycles:
        changes["walk.max_cycles"] = args.max_cycles
    if changes:
        settings = settings.replace(**changes)
    out = Path(args.out)
    print(f"walk: {settings.robot.name}, {settings.contact.normal}/{settings.contact.planar} complementarity, "
          f"goal ({args.goal[0]}, {args.goal[1]}, yaw {args.goal[2]}); building the problem ...", flush=True)
    summary, _ = run_walk(settings, Goal(*args.goal), out=out, progress=lambda line: print(line, flush=True))
    print(f"{'reached' if summary['reached'] else 'NOT reached'}: goal error {summary['final_goal_error_m']:.3f} m, "
          f"yaw error {summary['final_yaw_error_rad']:.3f} rad after {summary['sim_time_s']:.1f} s, "
          f"{len(summary['touchdowns'])} touchdowns, {summary['failed_solves']} failed solves, "
          f"median solve {summary['solve_time_s']['median']:.2f} s")
    print(f"wrote {out / 'summary.json'} and {out / 'walk.png'}")
    return 0 if summary["reached"] else 1


def cmd_bench(args) -> int:
    from .bench import format_table, run_bench
    from .progress import Progress

    bar = Progress("bench")
    result = run_bench(args.suite, args.robot, progress=bar, cycles=args.cycles)
    bar.close()
    print(format_table(result))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2))
        print(f"wrote {args.json}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="dcc-planner", description=(
        "Receding-horizon footstep and whole-body planning for humanoids with Dynamic "
        "Complementarity Conditions (DCC). Every subcommand has --help."))
    sub = p.add_subparsers(dest="command", metavar="SUBCOMMAND", parser_class=_Parser)
    sub.required = True

    mc = sub.add_parser("model-check", help="symbolic CasADi model against Pinocchio at random configurations",
                        description="Compare the CasADi CoM, CMM and feet placements with Pinocchio's.")
    mc.add_argument("--robot", default="icub", help="robot name (a config/<robot>.yaml), default icub")
    mc.add_argument("--params", help="params file to use instead of config/<robot>.yaml")
    mc.add_argument("--samples", type=int, default=100, help="random configurations (default 100)")
    mc.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    mc.add_argument("--tolerance", type=float, default=1e-9, help="max admissible error (default 1e-9)")
    mc.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    mc.set_defaults(func=cmd_model_check)

    t = sub.add_parser("toy", help="the falling-mass problem of the report's section 4",
                       description="Solve the point mass falling onto the ground (eqs. 77-89).")
    t.add_argument("--complementarity", default="dcc", choices=["dcc", "hyperbolic", "classical", "all"],
                   help="normal complementarity variant, or all three in one figure (default dcc)")
    t.add_argument("--sweep", action="store_true",
                   help="also run the authors' mass and initial-height sweeps for each variant")
    t.add_argument("--params", help="params file (its toy and contact groups are used)")
    t.add_argument("--out", required=True, help="output folder for toy.json and toy.png")
    t.set_defaults(func=cmd_toy)

    w = sub.add_parser("walk", help="closed-loop receding-horizon walk without ROS",
                       description="The planner and a kinematic robot that follows its references, "
                                   "from a standing start to a goal.")
    w.add_argument("--goal", nargs=3, type=float, required=True, metavar=("X", "Y", "YAW"),
                   help="goal of the mean contact point [m, m] and of the feet's yaw [rad], world frame")
    w.add_argument("--robot", default="icub", help="robot name (config/<robot>.yaml), default icub")
    w.add_argument("--complementarity", choices=["dcc", "hyperbolic", "classical"],
                   help="normal complementarity variant (default: the params file's)")
    w.add_argument("--planar", choices=["tanh", "relaxed"], help="planar complementarity variant")
    w.add_argument("--params", help="params file instead of config/<robot>.yaml")
    w.add_argument("--max-cycles", type=int, help="cycles before giving up (default: the params file's)")
    w.add_argument("--out", required=True, help="output folder for summary.json and walk.png")
    w.set_defaults(func=cmd_walk)

    b = sub.add_parser("bench", help="the benchmark suite", description=(
        "Medians and ratios measured in one run. Suites: model (symbolic model evaluation), "
        "planner (receding-horizon cycles per derivative strategy)."))
    b.add_argument("--json", metavar="FILE", help="write the results as JSON to FILE")
    b.add_argument("--suite", action="append", choices=["model", "planner"],
                   help="suite to run (repeatable; default: model and planner)")
    b.add_argument("--cycles", type=int, default=5, help="receding-horizon cycles per planner case (default 5)")
    b.add_argument("--robot", action="append", help="robot(s) to bench (default icub)")
    b.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    from .settings import SettingsError

    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "suite", None) is None and args.command == "bench":
        args.suite = ["model", "planner"]
    if getattr(args, "robot", None) is None and args.command == "bench":
        args.robot = ["icub"]
    try:
        return int(args.func(args) or 0)
    except SettingsError as e:
        _settings_error_exit(e)
    except KeyboardInterrupt:
        print("dcc-planner: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
