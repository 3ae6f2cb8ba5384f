"""docs/results.md is the bench's: its tables have the columns the bench writes, and each section
names a bench command that the command line accepts for that suite, the commit and the machine."""

import shlex
from pathlib import Path

import pytest

from dcc_planner_ros.apps import results_markdown as rm
from dcc_planner_ros.apps.bench import model_cases
from dcc_planner_ros.apps.cli import build_parser

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results.md"


def test_results_file_has_the_bench_columns():
    text = RESULTS.read_text()
    found = rm.tables(text)
    assert found, "docs/results.md has no suite section"
    assert set(found) <= set(rm.SUITES)
    for suite, (header, rows) in found.items():
        assert header == [h for h, _ in rm.COLUMNS[suite]], suite
        assert rows, f"{suite}: an empty table"
        for cells in rows:
            assert len(cells) == len(header), (suite, cells)


def test_each_section_names_its_command_commit_and_machine():
    parser = build_parser()
    for suite, part in rm.sections(RESULTS.read_text()).items():
        command = next(ln for ln in part.splitlines() if ln.startswith("- command: "))
        argv = shlex.split(command.split("`")[1])
        assert argv[:2] == ["dcc-planner", "bench"]
        args = parser.parse_args(argv[1:])
        assert args.suite == [suite]
        commit = next(ln for ln in part.splitlines() if ln.startswith("- commit: "))
        assert len(commit.split("`")[1].split()[0]) == 10, commit
        assert "+changes" not in commit, f"{suite} was measured on uncommitted code"
        assert any(ln.startswith("- machine: ") and "cores" in ln for ln in part.splitlines())


def test_a_bench_run_writes_its_section_and_keeps_the_others(tmp_path):
    """The model suite measured for real, written beside an existing file's sections, and read back."""
    path = tmp_path / "results.md"
    path.write_text(RESULTS.read_text())
    before = rm.sections(path.read_text())
    cases = model_cases("icub", batch=5, repeats=1)
    result = {"machine": {"cores": 2, "cpu": "test", "python": "3", "casadi": "x", "pinocchio": "y"},
              "cases": cases}
    assert rm.write(path, result, ["--suite", "model", "--markdown", "docs/results.md"]) == ["model"]
    after = rm.sections(path.read_text())
    for suite in before:
        if suite != "model":
            assert after[suite] == before[suite]
    header, rows = rm.tables(path.read_text())["model"]
    assert header == [h for h, _ in rm.COLUMNS["model"]]
    assert [r[1] for r in rows] == [c["name"].split(": ", 1)[1] for c in cases]
    for r, c in zip(rows, cases):
        assert float(r[2]) == pytest.approx(c["time_per_eval_us"], rel=0.01, abs=0.01)
        assert float(r[4]) == pytest.approx(c["ratio_to_compiled"], abs=0.01)
    compiled = [r for r in rows if r[1].endswith("compiled C")]
    assert compiled and all(float(r[4]) == 1.0 for r in compiled)   # the unit of the ratios
    assert "command: `dcc-planner bench --suite model`" in after["model"]
