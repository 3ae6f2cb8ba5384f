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


def cmd_bench(args) -> int:
    from .bench import format_table, run_bench
    from .progress import Progress

    bar = Progress("bench")
    result = run_bench(args.suite, args.robot, progress=bar)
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

    b = sub.add_parser("bench", help="the benchmark suite", description=(
        "Medians and ratios measured in one run. Suites: model (symbolic model evaluation)."))
    b.add_argument("--json", metavar="FILE", help="write the results as JSON to FILE")
    b.add_argument("--suite", action="append", choices=["model"], help="suite to run (repeatable)")
    b.add_argument("--robot", action="append", help="robot(s) to bench (default icub)")
    b.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    from .settings import SettingsError

    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "suite", None) is None and args.command == "bench":
        args.suite = ["model"]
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
