"""The command line: help, subcommands, one-line errors."""

import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "dcc_planner_ros.apps.cli", *args], capture_output=True, text=True)


def test_help_lists_subcommands():
    out = run("--help")
    assert out.returncode == 0
    for sub in ("model-check", "bench"):
        assert sub in out.stdout


def test_bad_argument_is_one_line_nonzero():
    out = run("model-check", "--samples", "many")
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and "--samples" in out.stderr


def test_unknown_robot_is_one_line_nonzero():
    out = run("model-check", "--robot", "r2d2")
    assert out.returncode == 2
    assert "r2d2" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_walk_from_a_missing_log_is_one_line_nonzero(tmp_path):
    out = run("walk", "--goal", "0", "0.3", "0", "--from-log", str(tmp_path / "none.mcap"), "--out", str(tmp_path))
    assert out.returncode == 2
    assert "none.mcap" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_plans_guess_direction_needs_a_folder_and_a_direction(tmp_path):
    for extra in ([], ["--from", str(tmp_path)]):
        bad = "sideways" if extra else "left"
        out = run("plans", "--guess-direction", bad, *extra, "--out", str(tmp_path))
        assert out.returncode == 2
        assert "--guess-direction" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())       # nothing solved, nothing written


def test_a_case_text_that_is_a_whole_name_selects_that_case_alone():
    # `bench --case "icub turning"` is the turning walk, whose name is inside the turn in place's
    from dcc_planner_ros.apps.bench import SCENARIOS, selected
    assert selected(SCENARIOS, ["icub turning"]) == ["icub turning"]
    assert selected(SCENARIOS, ["icub turning in place"]) == ["icub turning in place"]
    assert selected(SCENARIOS, ["icub turn"]) == ["icub turning in place", "icub turning"]
    assert selected(SCENARIOS, ["icub to the", "talos to the side"]) == ["icub to the left", "icub to the right",
                                                                      "talos to the side"]
    assert selected(SCENARIOS, None) == list(SCENARIOS)


def test_the_readme_synopses_are_the_parsers():
    """README's command-line block names every option of each subcommand, and no option it lacks."""
    import re
    from pathlib import Path

    from dcc_planner_ros.apps.cli import build_parser

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = readme.split("## The command line", 1)[1].split("```", 2)[1]
    synopses = {ln.split()[1]: ln for ln in block.splitlines() if ln.startswith("dcc-planner ")}
    parser = build_parser()
    subs = parser.subcommands
    ros = {"node", "mock-robot"}
    assert set(synopses) == set(subs) | ros
    for name, sub in subs.items():
        if name not in synopses:
            continue
        options = {o for strings, _ in sub.options for o in strings if o.startswith("--") and o != "--help"}
        named = set(re.findall(r"--[a-z][a-z-]*", synopses[name])) - {"--ros-args"}
        assert named == options, (name, named ^ options)


def test_every_subcommand_has_help_that_names_each_of_its_options():
    """`dcc-planner SUB --help` for every subcommand, through the installed entry point: exit 0, the
    subcommand's usage, every option it takes, and a description of each."""
    from dcc_planner_ros.apps.cli import build_parser

    parser = build_parser()
    subs = parser.subcommands
    assert {"walk", "sim", "demo", "bench", "replay", "plans"} <= set(subs)
    for name, sub in subs.items():     # node and mock-robot take ROS's arguments, not this parser's
        out = run(name, "--help")
        assert out.returncode == 0, (name, out.stderr)
        assert f"usage: dcc-planner {name}" in out.stdout, name
        for strings, help_text in sub.options:
            for option in strings:
                assert option in out.stdout, (name, option)
            if strings and "--help" not in strings:
                assert help_text, f"{name} {strings[0]} has no description"
