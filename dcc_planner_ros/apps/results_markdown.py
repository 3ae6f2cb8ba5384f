"""docs/results.md from the benchmark suite (``dcc-planner bench --markdown FILE``).

Each suite the bench ran becomes one section of the file: the command that reproduces it, the
commit it was measured at, the machine, and one table whose columns are `COLUMNS[suite]`. A
section of a suite that was not run is kept as it was, so the long suites (the scenarios, the
physics walks) are measured apart from the short ones and still land in one file.
"""

from __future__ import annotations

import datetime
import json
import math
import re
import shlex
import subprocess
from pathlib import Path

SUITES = ("scenarios", "physics", "cold", "planner", "solvers", "model")
TITLES = {
    "scenarios": "Closed-loop walks (kinematic robot, lockstep)",
    "physics": "Physics walks (MuJoCo, the plan tracked by the whole-body QP controller)",
    "cold": "First plans from standing without the shipped plans (cold starts), each direction and distance",
    "planner": "Planner cycles from standing, per derivative strategy (lockstep: the robot waits for each plan)",
    "solvers": "Solvers from one warm-start point (one cycle, its wall time)",
    "model": "Model evaluation (CoM, CMM, feet and their Jacobians)",
}
PREFIX = {"scenario": "scenarios", "physics": "physics", "cold": "cold", "planner": "planner", "solver": "solvers"}


def _f(fmt: str, value) -> str:
    return "" if value is None else format(value, fmt)


def _split(per_iteration: float | None, function_share: float | None) -> str:
    """An iteration's milliseconds in the compiled functions / in the rest (Ipopt, mostly MUMPS)."""
    if per_iteration is None or function_share is None or not math.isfinite(function_share):
        return ""
    return f"{per_iteration * function_share:.0f} / {per_iteration * (1 - function_share):.0f}"


def _row_commit(c: dict) -> str:
    """A walk's own commit, where its suite was measured in parts (merged); else the section's."""
    return f"`{c['commit'].split()[0][:7]}`" if c.get("commit") else "the section's"


def _name(c: dict) -> str:
    return c["name"].split(": ", 1)[1] if ": " in c["name"] else c["name"]


# (header, the cell of one case) per suite; a case that could not run fills its first cells with its error
COLUMNS = {
    "scenarios": [
        ("scenario", _name),
        ("goal (x, y, yaw)", lambda c: "({:g}, {:g}, {:g})".format(*c["goal"])),
        ("normal/planar", lambda c: f"{c['complementarity']}/{c['planar']}"),
        ("reached", lambda c: "yes" if c["reached"] else "no"),
        ("goal error [m]", lambda c: _f(".3f", c["final_goal_error_m"])),
        ("yaw error [rad]", lambda c: _f(".3f", c["final_yaw_error_rad"])),
        ("touchdowns", lambda c: f"{c['touchdowns']}{' alternating' if c['touchdowns'] > 1 and c['alternating'] else ''}"),
        ("failed solves", lambda c: str(c["failed_solves"])),
        ("robot time [s]", lambda c: _f(".1f", c["sim_time_s"])),
        ("average speed [m/s]", lambda c: _f(".3f", c["average_speed_m_s"])),
        ("middle third [m/s]", lambda c: _f(".3f", c.get("middle_third_speed_m_s"))),
        ("longest stance without a step [s]", lambda c: _f(".1f", c.get("longest_stance_without_step_s"))),
        ("solve median [s]", lambda c: _f(".2f", c["warm_cycle_s"]["median"])),
        ("iterations", lambda c: _f(".0f", c["iterations_median"])),
        ("iterations, all cycles", lambda c: str(c["iterations_total"]) if c.get("iterations_total") is not None else ""),
        ("complementarity", lambda c: _f(".1e", c["max_complementarity_residual"])),
        ("loaded slip [m/s]", lambda c: _f(".1e", c["max_loaded_slip_speed_m_s"])),
        ("h n^T f [N m]", lambda c: _f(".1e", c["max_contact_product_N_m"])),
        ("CoM vs joints [m]", lambda c: _f(".1e", c["max_com_consistency_error"])),
        ("commit", lambda c: _row_commit(c)),
    ],
    "physics": [
        ("walk", _name),
        ("goal (x, y, yaw)", lambda c: "({:g}, {:g}, {:g})".format(*c["goal"])),
        ("reached", lambda c: "yes" if c["reached"] else "no"),
        ("goal error [m]", lambda c: _f(".3f", c["final_goal_error_m"])),
        ("fell", lambda c: "no" if not c["fell"] else f"at {c['fall_time_s']:.2f} s"),
        ("stance slip [mm]", lambda c: _f(".1f", 1e3 * c["stance_slip_max_m"])),
        ("normal force RMS, left/right [% weight]",
         lambda c: f"{100 * c['normal_force_rms_of_weight']['left']:.1f}/"
                   f"{100 * c['normal_force_rms_of_weight']['right']:.1f}"),
        ("simulated touchdowns", lambda c: str(c["touchdowns"])),
        ("failed solves", lambda c: f"{c['failed_solves']}/{c['cycles']}"),
        ("solve median [s]", lambda c: _f(".2f", c["solve_time_s_median"])),
        ("iterations", lambda c: _f(".0f", c.get("iterations_median"))),
        ("robot time [s]", lambda c: _f(".1f", c["sim_time_s"])),
        ("middle third [m/s]", lambda c: _f(".3f", c.get("middle_third_speed_m_s"))),
        ("longest stance without a step [s]", lambda c: _f(".1f", c.get("longest_stance_without_step_s"))),
        ("commit", lambda c: _row_commit(c)),
    ],
    "cold": [
        ("robot", lambda c: c["robot"]),
        ("params", lambda c: c["change"]),
        ("goal", lambda c: c["direction"] if c.get("summary") else f"{c['direction']}, {c['distance_m']:g} m"),
        ("converged", lambda c: f"{c['converged']}/{c['count']}" if c.get("summary") else
         ("yes" if c["success"] else f"no: {c['status']}")),
        ("steps", lambda c: f"{c['stepping']}/{c['count']}" if c.get("summary") else
         (", ".join(c["lifted"]) if c["lifted"] else "stands")),
        ("iterations", lambda c: f"median {c['iterations']['median']:.0f}, max {c['iterations']['max']:.0f}"
         if c.get("summary") else str(c["iterations"])),
        ("time [s]", lambda c: f"median {c['time_s']['median']:.1f}, max {c['time_s']['max']:.1f}"
         if c.get("summary") else f"{c['time_s']:.1f}"),
        ("attempts", lambda c: "" if c.get("summary") else "; ".join(c["attempts"])),
    ],
    "planner": [
        ("robot", lambda c: c["robot"]),
        ("case", _name),
        ("knots x dt", lambda c: f"{c['knots']} x {c['dt']:g} s"),
        ("variables / constraints", lambda c: f"{c['variables']} / {c['constraints']}"),
        ("start-up [s]", lambda c: _f(".1f", c["startup_s"])),
        ("first plan [s]", lambda c: _f(".1f", c["first_plan_s"])),
        ("first plan from", lambda c: "a shipped plan" if c["first_plan_attempts"]
         and c["first_plan_attempts"][0].startswith("library") else "cold start"),
        ("warm median [s]", lambda c: _f(".2f", c["warm_cycle_s"]["median"])),
        ("warm p95 [s]", lambda c: _f(".2f", c["warm_cycle_s"]["p95"])),
        ("iterations", lambda c: _f(".0f", c["iterations_median"])),
        ("real-time factor", lambda c: _f(".1f", c["real_time_factor"])),
        ("ms/iteration", lambda c: _f(".0f", c["time_per_iteration_ms"])),
        ("functions / linear algebra [ms/iteration]", lambda c: _split(c.get("time_per_iteration_ms"),
                                                                         c.get("function_time_share"))),
        ("failed", lambda c: f"{c['failed_solves']}/{c['cycles']}"),
    ],
    "solvers": [
        ("robot", lambda c: c["robot"]),
        ("solver", _name),
        ("median [s]", lambda c: _f(".3f", c["warm_cycle_s"]["median"])),
        ("iterations", lambda c: str(c["iterations_median"])),
        ("real-time factor", lambda c: _f(".2f", c["real_time_factor"])),
        ("functions / linear algebra [ms/iteration]",
         lambda c: "" if c.get("function_ms_per_iteration") is None else
         f"{c['function_ms_per_iteration']:.0f} / {c['linear_algebra_ms_per_iteration']:.0f}"),
        ("violation", lambda c: _f(".1e", c["constraint_violation"])),
        ("cost (converged)", lambda c: f"{c['cost']:.1f} ({c['reference_cost']:.1f})"),
        ("first control off by", lambda c: _f(".2f", c["first_control_difference"])),
        ("status", lambda c: str(c["status"])),
    ],
    "model": [
        ("robot", lambda c: c["robot"]),
        ("case", _name),
        ("time per evaluation [us]", lambda c: _f(".2f", c["time_per_eval_us"])),
        ("instructions", lambda c: str(c.get("instructions") or "")),
        ("x of compiled", lambda c: _f(".2f", c["ratio_to_compiled"])),
    ],
}


def suite_of(case: dict) -> str:
    """The suite a case of ``run_bench`` belongs to, by its name's prefix (model cases have none)."""
    prefix = case["name"].split(":", 1)[0]
    return PREFIX.get(prefix, "model")


def row(suite: str, case: dict) -> list[str]:
    """One table row; a case that could not run says why in its last cells."""
    cells = []
    for header, cell in COLUMNS[suite]:
        try:
            cells.append(cell(case))
        except (KeyError, TypeError):
            cells.append("")
    if "error" in case:
        cells[-1] = f"error: {case['error']}"
    return [c.replace("|", "\\|") for c in cells]


CODE = ("dcc_planner_ros", "msg_conversion", "config", "setup.py", "requirements.txt")


def commit() -> str:
    """The commit the bench ran at, with '+changes' when the code or config in the work tree (not its
    docs or tests, which do not change a figure) differs from it."""
    here = Path(__file__).resolve().parent
    try:
        sha = subprocess.run(["git", "rev-parse", "--short=10", "HEAD"], cwd=here, capture_output=True,
                             text=True, check=True).stdout.strip()
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=here, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", *CODE], cwd=top,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return sha + (" +changes" if dirty else "")


def _instruction_sets(machine: dict) -> str:
    """' (x86_64: avx, avx2, fma)', or '' for a record made before machines named them."""
    if "architecture" not in machine:
        return ""
    return f" ({machine['architecture']}: {', '.join(machine.get('instruction_sets', [])) or 'none named'})"


def section(suite: str, cases: list[dict], command: str, machine: dict, at: str, revision: str) -> str:
    """One suite's section: heading, how to reproduce it, and its table."""
    heads = [h for h, _ in COLUMNS[suite]]
    lines = [f"<!-- suite: {suite} -->", f"## {TITLES[suite]}", "",
             f"- command: `{command}`",
             (f"- commit: each row's (the commit column); the last rows measured {at} at `{revision}`"
              if any(c.get("commit") for c in cases) else f"- commit: `{revision}`, measured {at}"),
             f"- machine: {machine['cores']} cores, {machine['cpu']}{_instruction_sets(machine)}; "
             f"Python {machine['python']}, CasADi {machine['casadi']}, Pinocchio {machine['pinocchio']}", "",
             "| " + " | ".join(heads) + " |",
             "|" + "|".join("---" for _ in heads) + "|"]
    lines += ["| " + " | ".join(row(suite, c)) + " |" for c in cases]
    return "\n".join(lines) + "\n"


HEADER = """# Results

Written by `dcc-planner bench --markdown docs/results.md`; each section is replaced when its suite
runs again and names the command that reproduces it, and docs/results.json holds the cases each
table was made from. Times are wall-clock medians on the machine named, whose 2 cores were shared
with other work: they vary by tens of percent from run to run. A cycle's budget is CPU time, which
sharing the cores also stretches, so a walk whose cycles come near it (the physics walks) can end
differently from one run to the next. What each column means is in docs/design.md, "Figures".
The compiled NLP functions are built for the architecture's baseline, without -march and with no
fused multiply-add (core/solvers/codegen.py): they compute the same doubles on every x86-64 CPU.
The machine line names the CPU's vector extensions; a table without them was measured before the
machines named them, on the same 2-core AMD EPYC (avx, avx2, fma; no AVX-512). The shipped first
plans (config/plans) were solved on a 2-core Intel Xeon at 2.6 GHz, their functions then built with
-march=native; they are a warm start, valid for the problem their fingerprint names on any CPU.
"""


def sections(text: str) -> dict[str, str]:
    """The suite sections of an existing results file, by suite."""
    found = {}
    parts = re.split(r"(?m)^(?=<!-- suite: )", text)
    for part in parts:
        m = re.match(r"<!-- suite: (\w+) -->", part)
        if m:
            found[m.group(1)] = part.rstrip() + "\n"
    return found


def tables(text: str) -> dict[str, tuple[list[str], list[list[str]]]]:
    """Each section's table as (header, rows of cells); what the results test reads back."""
    out = {}
    for suite, part in sections(text).items():
        rows = [ln for ln in part.splitlines() if ln.startswith("|")]
        split = [[c.strip() for c in re.split(r"(?<!\\)\|", ln)[1:-1]] for ln in rows]
        out[suite] = (split[0], split[2:]) if len(split) >= 2 else ([], [])
    return out


def write(path: Path, result: dict, argv: list[str], order: list[str] | None = None, merge: bool = False) -> list[str]:
    """Replace the sections of the suites in `result` in the file at `path`, and their cases in the
    JSON file beside it (``results.json``: what each table was made from); returns the suites written.
    A walk suite run in part (MERGED: `--case` in argv, or `merge`, a run's walks so far) keeps its
    other rows, in `order` (case names) where given."""
    path = Path(path)
    raw_path = path.with_suffix(".json")
    raw = json.loads(raw_path.read_text()) if raw_path.exists() else {}
    by_suite: dict[str, list[dict]] = {}
    for case in result["cases"]:
        by_suite.setdefault(suite_of(case), []).append(case)
    at = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    revision = result.get("commit") or commit()
    for suite, cases in by_suite.items():
        if suite in MERGED and (merge or "--case" in argv) and suite in raw:
            raw[suite] = merged(raw[suite], cases, _command_for(_without_cases(argv), suite), revision, at,
                                result["machine"], order)
            continue
        raw[suite] = {"command": _command_for(argv, suite), "commit": revision, "at": at,
                      "machine": result["machine"], "cases": cases}
    path.parent.mkdir(parents=True, exist_ok=True)
    raw_path.write_text(json.dumps({s: raw[s] for s in SUITES if s in raw}, indent=1, default=float) + "\n")
    path.write_text(render(raw))
    readme = path.resolve().parent.parent / "README.md"
    if "scenarios" in by_suite and readme.exists() and GLANCE in readme.read_text():
        readme.write_text(with_glance(readme.read_text(), path.read_text()))
    return list(by_suite)


MERGED = ("scenarios", "physics")
"""The walk suites, each walk minutes to an hour of planning: a run of some of their cases (``--case``)
replaces those rows and keeps the others, each row naming the commit it was measured at."""


def merged(old: dict, cases: list[dict], command: str, revision: str, at: str, machine: dict,
           order: list[str] | None = None) -> dict:
    """A walk suite's record with `cases` in place of the old cases of the same names, the others
    kept; each case carries its commit and time (an old one without them, its suite's). The rows in
    `order` (case names) come first, in it; then the others, old before new."""
    rows = {c["name"]: {"commit": old["commit"], "at": old["at"], **c} for c in old["cases"]}
    rows.update({c["name"]: {**c, "commit": revision, "at": at} for c in cases})
    order = order or []
    ranked = sorted(rows.values(), key=lambda c: order.index(c["name"]) if c["name"] in order else len(order))
    return {"command": command, "commit": revision, "at": at, "machine": machine, "cases": ranked}


def _without_cases(argv: list[str]) -> list[str]:
    """The command line without its --case selections (the whole suite's)."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] == "--case":
            i += 2
            continue
        out.append(argv[i])
        i += 1
    return out


def render(raw: dict) -> str:
    """The results file from results.json's suites."""
    return HEADER + "".join("\n" + section(s, raw[s]["cases"], raw[s]["command"], raw[s]["machine"], raw[s]["at"],
                                            raw[s]["commit"]) for s in SUITES if s in raw)


GLANCE, GLANCE_END = "<!-- results-at-a-glance -->", "<!-- /results-at-a-glance -->"
GLANCE_COLUMNS = ["scenario", "reached", "goal error [m]", "touchdowns", "failed solves", "loaded slip [m/s]",
                  "h n^T f [N m]"]


def glance(results_text: str) -> str:
    """The README's results table: the scenarios section's walks, a few of its columns, its provenance."""
    part = sections(results_text)["scenarios"]
    header, rows = tables(results_text)["scenarios"]
    keep = [header.index(c) for c in GLANCE_COLUMNS]
    prov = [ln for ln in part.splitlines() if ln.startswith("- ")]
    lines = [GLANCE, "Walks from standing with the shipped configs (kinematic robot, lockstep):", "", *prov, "",
             "| " + " | ".join(GLANCE_COLUMNS) + " |", "|" + "|".join("---" for _ in keep) + "|"]
    lines += ["| " + " | ".join(r[i] for i in keep) + " |" for r in rows]
    return "\n".join(lines + [GLANCE_END])


def with_glance(readme: str, results_text: str) -> str:
    """The README with its results-at-a-glance block rewritten from the results file."""
    start = readme.index(GLANCE)
    end = readme.index(GLANCE_END) + len(GLANCE_END) if GLANCE_END in readme else start + len(GLANCE)
    return readme[:start] + glance(results_text) + readme[end:]


def _command_for(argv: list[str], suite: str) -> str:
    """The bench command line, narrowed to `suite`, without the options that only name outputs."""
    kept, i = [], 0
    while i < len(argv):
        if argv[i] in ("--json", "--out", "--markdown", "--suite"):
            i += 2
            continue
        kept.append(argv[i])
        i += 1
    return " ".join(shlex.quote(a) for a in ["dcc-planner", "bench", "--suite", suite, *kept])
