"""The ``dcc-planner`` command: one subcommand per job, each a thin call into the ROS-free core."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # Ipopt + MUMPS can deadlock with threads

from ..core.settings import NORMAL_KINDS, PLANAR_KINDS  # noqa: E402  (after the thread setting)


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments in one line and exits 2, and that keeps its options
    (``options``: each argument's option strings and help) and its subcommands (``subcommands``)
    for the documentation's checks."""

    def __init__(self, *args, **kwargs):
        self.options: list[tuple[list[str], str | None]] = []     # set before argparse adds --help
        self.subcommands: dict[str, _Parser] = {}
        super().__init__(*args, **kwargs)

    def add_argument(self, *args, **kwargs):
        action = super().add_argument(*args, **kwargs)
        self.options.append((list(action.option_strings), action.help))
        return action

    def error(self, message: str) -> None:  # noqa: D401
        self.exit(2, f"{self.prog}: error: {message}\n")


def _settings_error_exit(e: Exception) -> None:
    print(f"dcc-planner: {e}", file=sys.stderr)
    raise SystemExit(2)


def cmd_model_check(args) -> int:
    from .model_check import model_check
    from .progress import Progress
    from ..core.model.robot_model import RobotModel
    from ..core.settings import load_robot_settings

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
    from .progress import Progress
    from ..core.settings import load_robot_settings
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


def cmd_sim(args) -> int:
    from ..core.planning.references import Goal
    from ..core.settings import load_robot_settings
    from .sim import run

    settings = load_robot_settings(args.robot, args.params)
    cycles = args.max_cycles or settings.walk.max_cycles
    print(f"sim: {settings.robot.name}, goal ({args.goal[0]}, {args.goal[1]}, yaw {args.goal[2]}); "
          "building the problem ...", flush=True)
    summary = run(settings, Goal(*args.goal), Path(args.out), cycles, progress=lambda line: print(line, flush=True),
                  real_time=args.real_time)
    fell = f"fell at {summary['fall_time_s']:.2f} s" if summary["fell"] else "did not fall"
    print(f"{'reached' if summary['reached'] else 'NOT reached'}: goal error {summary['final_goal_error_m']:.3f} m "
          f"after {summary['sim_time_s']:.1f} s; {fell}; normal force RMS error "
          f"{summary['tracking']['normal_force_rms_of_weight']['left']:.1%} / "
          f"{summary['tracking']['normal_force_rms_of_weight']['right']:.1%} of the weight; "
          f"stance slip {summary['stance_slip_max_m'] * 1000:.1f} mm")
    print(f"wrote {Path(args.out) / 'summary.json'} and {Path(args.out) / 'sim.png'}")
    return 0 if summary["reached"] and not summary["fell"] else 1


def cmd_walk(args) -> int:
    from ..core.planning.references import Goal
    from ..core.settings import load_robot_settings
    from .walk import WalkLogError, run_walk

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
    if args.real_time and (args.from_log or args.resume or args.save_cycles):
        print("walk: --real-time walks from standing; --from-log, --resume and --save-cycles are the lockstep "
              "walk's", file=sys.stderr)
        return 2
    for flag, path in (("--from-log", args.from_log), ("--resume", args.resume)):
        if path and not Path(path).is_file():
            print(f"walk: {flag} {path}: no such file", file=sys.stderr)
            return 2
    if args.from_log and args.resume:
        print("walk: --from-log and --resume are two starts; give one", file=sys.stderr)
        return 2
    out = Path(args.out)
    print(f"walk: {settings.robot.name}, {settings.contact.normal}/{settings.contact.planar} complementarity, "
          f"goal ({args.goal[0]}, {args.goal[1]}, yaw {args.goal[2]}); building the problem ...", flush=True)
    start_log = (Path(args.from_log), args.from_cycle) if args.from_log else None
    try:
        summary, _ = run_walk(settings, Goal(*args.goal), out=out, progress=lambda line: print(line, flush=True),
                              start_log=start_log, save_cycles=Path(args.save_cycles) if args.save_cycles else None,
                              resume=Path(args.resume) if args.resume else None, real_time=args.real_time)
    except WalkLogError as exc:
        print(f"walk: cannot start from {'--resume' if args.resume else '--from-log'}: {exc}", file=sys.stderr)
        return 2
    outcome = "reached" if summary["reached"] else "interrupted" if summary["interrupted"] else "NOT reached"
    print(f"{outcome}: goal error {summary['final_goal_error_m']:.3f} m, "
          f"yaw error {summary['final_yaw_error_rad']:.3f} rad after {summary['sim_time_s']:.1f} s, "
          f"{len(summary['touchdowns'])} touchdowns, {summary['failed_solves']} failed solves, "
          f"median solve {summary['solve_time_s']['median']:.2f} s")
    print(f"wrote {out / 'summary.json'} and {out / 'walk.png'}")
    if summary["interrupted"]:
        return 130
    return 0 if summary["reached"] else 1


def cmd_bench(args) -> int:
    from .bench import PHYSICS, SCENARIOS, format_table, run_bench
    from .progress import Progress
    from .results_markdown import write

    order = [f"scenario: {n}" for n in SCENARIOS] + [f"physics: {n}" for n in PHYSICS]

    def save(result: dict, merge: bool = False) -> list[str]:
        if args.json:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps(result, indent=2))
        return write(Path(args.markdown), result, args.argv, order, merge=merge) if args.markdown else []

    bar = Progress("bench")
    # each scenario walk is saved as it ends (its row merged into the results file): a suite of walks
    # takes hours, and one stopped keeps the walks it finished
    result = run_bench(args.suite, args.robot, progress=bar, cycles=args.cycles, only=args.case,
                       out_dir=args.out, on_case=lambda partial: save(partial, merge=True),
                       **({"distances": args.distance} if args.distance else {}))
    bar.close()
    print(format_table(result))
    suites = save(result)
    if args.json:
        print(f"wrote {args.json}")
    if args.markdown:
        print(f"wrote the {', '.join(suites)} section(s) of {args.markdown}")
    return 0


def cmd_demo(args) -> int:
    from .demo import run_demo
    from ..core.settings import robot_config_path

    if args.real_time and args.physics:
        print("demo: --physics runs the mock robot in lockstep with MuJoCo; --real-time is the kinematic mock "
              "robot's", file=sys.stderr)
        return 2
    params = Path(args.params) if args.params else robot_config_path(args.robot)
    out = Path(args.out) if args.out else Path("runs") / time.strftime("demo-%Y%m%d-%H%M%S")
    summary = run_demo(tuple(args.goal), out, params, time_limit_s=args.time_limit, max_cycles=args.max_cycles,
                       progress=lambda line: print(line, flush=True), physics=args.physics,
                       real_time=args.real_time, domain_id=args.domain_id)
    print(f"{'reached' if summary['reached'] else 'NOT reached'}: goal error {summary['final_goal_error_m']} m "
          f"after {summary['cycles']} cycles, {len(summary['touchdowns'])} touchdowns, "
          f"median solve {summary['solve_time_s']['median']:.2f} s")
    if summary.get("physics"):
        ph = summary["physics"]
        rms = ph["tracking"]["normal_force_rms_of_weight"] if ph.get("tracking") else {}
        print(f"physics: {'fell at %.2f s' % ph['fall_time_s'] if ph['fell'] else 'did not fall'}; lowest base "
              f"{ph['min_base_height_ratio']:.0%} of standing; stance slip {ph['stance_slip_max_m'] * 1000:.1f} mm; "
              f"normal force RMS error {' / '.join(f'{v:.1%}' for v in rms.values())} of the weight")
    print(f"outputs in {out}: demo.mcap, summary.json, demo.png (node and mock robot output: node.txt, mock.txt)")
    return 0 if summary["reached"] else 1


def cmd_replay(args) -> int:
    from .progress import Progress
    from .replay import replay
    from ..core.settings import load_robot_settings

    settings = load_robot_settings(args.robot, args.params)
    remap = {}
    for item in args.topic or []:
        name, sep, recorded = item.partition(":=")
        if not sep or not name or not recorded:
            raise SystemExit(f"dcc-planner replay: error: --topic wants NAME:=RECORDED, got '{item}'")
        remap[name] = recorded
    bar = Progress("replay")
    try:
        result = replay(Path(args.bag), Path(args.out), settings, remap, progress=bar, max_plans=args.max_plans)
    except (FileNotFoundError, ValueError) as e:
        bar.close()
        print(f"dcc-planner replay: {e}", file=sys.stderr)
        return 2
    bar.close()
    print(f"{result['plans']} plans, {len(result['rejected'])} rejected inputs, plan digest {result['digest'][:16]}; "
          f"wrote {result['out']}")
    return 0


def cmd_recover(args) -> int:
    from ..ros.mcap_log import recover

    if not Path(args.input).is_file():
        print(f"dcc-planner recover: no file {args.input}", file=sys.stderr)
        return 2
    result = recover(args.input, args.out)
    total = sum(result["messages"].values())
    print(f"recovered {total} messages on {len(result['messages'])} topics"
          f"{' (the incomplete tail dropped)' if result['truncated'] else ''}; wrote {args.out}")
    return 0


def _ros_command(name: str, argv: list[str]) -> int:
    """``node`` and ``mock-robot`` take ROS arguments (--ros-args ...) and run the node."""
    if any(a in ("-h", "--help") for a in argv[:1]):
        doc = {"node": "the planner node (as planner_node): dcc-planner node --ros-args --params-file "
                       "config/icub.yaml [-p name:=value ...]",
               "mock-robot": "a kinematic robot that follows the planner's references: dcc-planner mock-robot "
                             "--ros-args [-p rate:=100.0] [-p robot_params:=config/icub.yaml]; real time by default, "
                             "beside a node on wall time; -p lockstep:=0.2 runs its own /clock (the node then "
                             "needs -p use_sim_time:=true)"}
        print(f"usage: dcc-planner {name} [--ros-args ...]\n\n{doc[name]}")
        return 0
    if name == "node":
        from ..ros.node import main as node_main
        return node_main(["dcc-planner-node", *argv])
    from ..ros.mock_robot import main as mock_main
    return mock_main(["dcc-planner-mock-robot", *argv])


def cmd_plans(args) -> int:
    from ..core.planning.plan_library import DIRECTIONS, PLANS_DIR
    from .plan_library_build import build_plan_library
    from ..core.settings import load_robot_settings

    settings = load_robot_settings(args.robot, args.params)
    unknown = [d for d in args.direction or [] if d not in DIRECTIONS]
    if unknown:
        print(f"dcc-planner plans: unknown direction {unknown[0]!r} (one of {', '.join(DIRECTIONS)})", file=sys.stderr)
        return 2
    if args.guess_direction is not None and (args.guess_direction not in DIRECTIONS or not args.guesses):
        print(f"dcc-planner plans: --guess-direction needs --from and one of {', '.join(DIRECTIONS)}", file=sys.stderr)
        return 2
    records = build_plan_library(settings, args.direction, Path(args.out) if args.out else PLANS_DIR,
                                 guesses=Path(args.guesses) if args.guesses else None, mirror=args.mirror,
                                 lift_off_grounded=args.lift_off_grounded, guess_direction=args.guess_direction,
                                 distances=args.distance)
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=2) + "\n")
    return 0 if any(r["kept"] for r in records) else 1


def _goal_and_robot(parser: argparse.ArgumentParser) -> None:
    """The goal and robot arguments of the closed loops (walk, sim)."""
    parser.add_argument("--goal", nargs=3, type=float, required=True, metavar=("X", "Y", "YAW"),
                        help="goal of the mean contact point [m, m] and of the feet's yaw [rad], world frame")
    parser.add_argument("--robot", default="icub", help="robot name (config/<robot>.yaml), default icub")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="dcc-planner", description=(
        "Receding-horizon footstep and whole-body planning for humanoids with Dynamic "
        "Complementarity Conditions (DCC). Every subcommand has --help."))
    sub = p.add_subparsers(dest="command", metavar="SUBCOMMAND", parser_class=_Parser)
    sub.required = True
    add_parser = sub.add_parser

    def add_subcommand(name: str, **kwargs) -> _Parser:
        p.subcommands[name] = add_parser(name, **kwargs)
        return p.subcommands[name]

    sub.add_parser = add_subcommand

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
    t.add_argument("--complementarity", default="dcc", choices=[*NORMAL_KINDS, "all"],
                   help="normal complementarity variant, or all three in one figure (default dcc)")
    t.add_argument("--sweep", action="store_true",
                   help="also run the authors' mass and initial-height sweeps for each variant")
    t.add_argument("--params", help="params file (its toy and contact groups are used)")
    t.add_argument("--out", required=True, help="output folder for toy.json and toy.png")
    t.set_defaults(func=cmd_toy)

    w = sub.add_parser("walk", help="closed-loop receding-horizon walk without ROS",
                       description="The planner and a kinematic robot that follows its references, "
                                   "from a standing start, or from a state of an earlier walk's log, to a goal.")
    _goal_and_robot(w)
    w.add_argument("--complementarity", choices=NORMAL_KINDS,
                   help="normal complementarity variant (default: the params file's)")
    w.add_argument("--planar", choices=PLANAR_KINDS, help="planar complementarity variant")
    w.add_argument("--params", help="params file instead of config/<robot>.yaml")
    w.add_argument("--max-cycles", type=int, help="cycles before giving up (default: the params file's)")
    w.add_argument("--from-log", metavar="MCAP",
                   help="start from a state of an earlier walk's walk.mcap instead of standing "
                        "(the planner starts cold from it)")
    w.add_argument("--from-cycle", type=int, metavar="K",
                   help="the cycle of --from-log to start from, counted from 0 (default: its last)")
    w.add_argument("--save-cycles", metavar="DIR",
                   help="pickle the start of every cycle (state, warm start, mode-search record) to "
                        "DIR/cycle_NNN.pkl, for --resume")
    w.add_argument("--resume", metavar="PKL",
                   help="walk on, warm, from a cycle saved by --save-cycles (the same problem; solver and "
                        "mode-search options may differ); --max-cycles counts from the walk's start")
    w.add_argument("--real-time", action="store_true",
                   help="the robot does not wait for a plan: it follows the plan it has for the wall time each "
                        "solve takes, and takes the new one up at its knot of then (plan ages in summary.json)")
    w.add_argument("--out", required=True, help="output folder for summary.json and walk.png")
    w.set_defaults(func=cmd_walk)

    sm = sub.add_parser("sim", help="the plans tracked in MuJoCo by the whole-body QP controller, without ROS",
                        description="The planner, the inner whole-body QP controller and the robot in MuJoCo in "
                                    "one loop from standing to a goal; the simulation waits for each plan, "
                                    "or with --real-time goes on tracking the plan it has while the next is solved.")
    _goal_and_robot(sm)
    sm.add_argument("--real-time", action="store_true",
                    help="the simulated robot does not wait for a plan: the controller tracks the plan it has for "
                         "the wall time each solve takes")
    sm.add_argument("--params", help="params file instead of config/<robot>.yaml")
    sm.add_argument("--max-cycles", type=int, help="planning cycles before stopping (default: walk.max_cycles)")
    sm.add_argument("--out", required=True, help="output folder for summary.json and sim.png")
    sm.set_defaults(func=cmd_sim)

    b = sub.add_parser("bench", help="the benchmark suite", description=(
        "Medians and ratios measured in one run. Suites: model (symbolic model evaluation), "
        "planner (receding-horizon cycles per derivative strategy, knots and step), scenarios "
        "(closed-loop walks: straight, side, turning, each complementarity variant, TALOS), physics "
        "(walks in MuJoCo), solvers "
        "(Ipopt, SQP real-time iteration, fatrop from one warm-start point), cold (first plans from "
        "standing without the shipped plans)."))
    b.add_argument("--json", metavar="FILE", help="write the results as JSON to FILE")
    b.add_argument("--suite", action="append", choices=["model", "planner", "scenarios", "physics", "solvers", "cold"],
                   help="suite to run (repeatable; default: model and planner); scenarios: the closed-loop "
                        "walks in every direction, physics: walks in MuJoCo (long: minutes each), cold: the "
                        "first plan from standing without the shipped plans, 8 directions at each --distance, "
                        "with the config and with a weight doubled (--case config, --case x2)")
    b.add_argument("--distance", action="append", type=float, metavar="M",
                   help="the cold suite's goal distances (repeatable; default 0.5, 1 and 2 m)")
    b.add_argument("--markdown", metavar="FILE",
                   help="write each suite run as a section of FILE (docs/results.md), keeping the others")
    b.add_argument("--case", action="append",
                   help="only the cases whose name contains this, or the one case whose whole name it is "
                        "(repeatable)")
    b.add_argument("--out", help="folder for the scenarios' summary.json, walk.mcap and walk.png")
    b.add_argument("--cycles", type=int, default=5, help="receding-horizon cycles per planner case (default 5)")
    b.add_argument("--robot", action="append", help="robot(s) to bench (default icub)")
    b.set_defaults(func=cmd_bench)

    pl = sub.add_parser("plans", help="solve the shipped first plans from standing (config/plans), one per direction",
                        description="Cold-starts the planner from standing towards a goal 1 m away in each "
                                    "direction and keeps each converged plan that passes the walk's checks, "
                                    "keyed by the problem's fingerprint; the node, walk and replay warm-start "
                                    "their first solve from the nearest one.")
    pl.add_argument("--robot", default="icub", help="robot name (config/<robot>.yaml), default icub")
    pl.add_argument("--params", help="params file instead of config/<robot>.yaml")
    pl.add_argument("--direction", action="append",
                    help="only this direction (repeatable): ahead, ahead-left, left, back-left, back, "
                         "back-right, right, ahead-right (default: all)")
    pl.add_argument("--out", help="folder to write to (default: the package's config/plans)")
    pl.add_argument("--from", dest="guesses", metavar="FOLDER",
                    help="solve each direction from its entry in FOLDER (after a change of the NLP) "
                         "instead of the cold start")
    pl.add_argument("--mirror", action="store_true",
                    help="solve each right-hand direction from the mirror image of its left-hand entry "
                         "(in --from's FOLDER, else in --out's), and each left-hand one from its right-hand's")
    pl.add_argument("--guess-direction", metavar="D",
                    help="with --from, solve every direction from FOLDER's entry of direction D")
    pl.add_argument("--lift-off-grounded", action="store_true",
                    help="for a plan that takes no step, try the lift-off continuation of each foot from "
                         "every second knot, whatever its load, and keep the cheapest plan that passes "
                         "and lifts that foot "
                         "(by default only a foot the plan unloads under 10 %% of m|g|)")
    pl.add_argument("--distance", action="append", type=float, metavar="M",
                    help="solve the cold start towards a goal this far (repeatable) and record each distance, "
                         "without the lift-off continuations (default: the first of 1, 0.5 and 2 m that "
                         "converges, recorded alone)")
    pl.add_argument("--json", metavar="FILE", help="write one record per direction (and distance) as JSON to FILE")
    pl.set_defaults(func=cmd_plans)

    sub.add_parser("node", help="the planner node (also planner_node for ros2 run); takes --ros-args", add_help=False)
    sub.add_parser("mock-robot", help="a state publisher that integrates the planner's references; takes --ros-args",
                   add_help=False)

    d = sub.add_parser("demo", help="node + mock robot over real DDS on this machine, with a goal sent as RViz would",
                       description="Runs the planner node and the mock robot as two processes, sends the goal, "
                                   "prints each cycle, and writes demo.mcap, summary.json and demo.png.")
    d.add_argument("--goal", nargs=3, type=float, default=[1.0, 0.0, 0.0], metavar=("X", "Y", "YAW"),
                   help="goal in the world frame (default 1 0 0)")
    d.add_argument("--robot", default="icub", help="robot name (config/<robot>.yaml), default icub")
    d.add_argument("--params", help="params file instead of config/<robot>.yaml")
    d.add_argument("--time-limit", type=float, default=2400.0, help="wall-clock limit [s] (default 2400)")
    d.add_argument("--max-cycles", type=int, default=100, help="planning cycles before stopping (default 100)")
    d.add_argument("--physics", action="store_true",
                   help="the mock robot in MuJoCo, tracking the node's references with the whole-body QP controller "
                        "(as sim); summary.json then has the physics figures under 'physics'")
    d.add_argument("--domain-id", type=int, metavar="N",
                   help="ROS domain of the demo's processes (default: one of its own, 100-179, so that a robot on "
                        "another domain never sees the mock robot)")
    d.add_argument("--real-time", action="store_true",
                   help="the mock robot in real time (wall clock, no /clock): it moves on while the node solves; "
                        "summary.json adds the plans' ages, the publish interval and the wall time to the goal")
    d.add_argument("--out", help="run folder (default runs/demo-<date>)")
    d.set_defaults(func=cmd_demo)

    r = sub.add_parser("replay", help="a recorded bag's state and goal messages through the planner, offline",
                       description="Reads joint_states, odom and goal_pose from a rosbag2 bag (.mcap file, or a "
                                   "folder with metadata.yaml, MCAP or sqlite3) and writes inputs and plans to OUT.")
    r.add_argument("bag", help="the bag: a .mcap file or a rosbag2 folder")
    r.add_argument("--out", required=True, help="the MCAP file to write")
    r.add_argument("--topic", action="append", metavar="NAME:=RECORDED",
                   help="read topic NAME (joint_states, odom, goal_pose) from RECORDED (repeatable)")
    r.add_argument("--robot", default="icub", help="robot name (config/<robot>.yaml), default icub")
    r.add_argument("--params", help="params file instead of config/<robot>.yaml")
    r.add_argument("--max-plans", type=int, help="stop after this many planning cycles")
    r.set_defaults(func=cmd_replay)

    rc = sub.add_parser("recover", help="rebuild a finished, indexed MCAP file from a killed writer's log",
                        description="Keeps every complete record of IN and writes them, indexed, to OUT.")
    rc.add_argument("input", metavar="IN.mcap", help="the unfinished log")
    rc.add_argument("--out", required=True, help="the recovered file")
    rc.set_defaults(func=cmd_recover)
    return p


def main(argv: list[str] | None = None) -> int:
    from ..core.settings import SettingsError

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("node", "mock-robot"):
        return _ros_command(argv[0], argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = argv[1:]                  # the command's own arguments, as a results file quotes them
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
