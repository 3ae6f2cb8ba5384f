"""docs/results.md is the bench's: its tables have the columns the bench writes, and each section
names a bench command that the command line accepts for that suite, the commit and the machine."""

import json
import shlex
from pathlib import Path

from dcc_planner_ros.apps import results_markdown as rm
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


def test_the_tables_are_the_bench_cases_they_name(tmp_path):
    """Each table is made, row for row, from the cases the bench wrote beside it (docs/results.json);
    rendering them again gives the file, and writing one suite again keeps the others."""
    raw = json.loads(RESULTS.with_suffix(".json").read_text())
    assert rm.render(raw) == RESULTS.read_text()
    found = rm.tables(RESULTS.read_text())
    assert set(found) == set(raw)
    for suite, (header, rows) in found.items():
        assert rows == [rm.row(suite, c) for c in raw[suite]["cases"]], suite
        assert all(rm.suite_of(c) == suite for c in raw[suite]["cases"])
    # one suite measured again (its own cases, as a bench run returns them) replaces only its section
    suite = next(iter(raw))
    path = tmp_path / "docs" / "results.md"
    path.parent.mkdir()
    path.write_text(RESULTS.read_text())
    path.with_suffix(".json").write_text(RESULTS.with_suffix(".json").read_text())
    result = {"machine": raw[suite]["machine"], "commit": "0123456789", "cases": raw[suite]["cases"]}
    assert rm.write(path, result, ["--suite", suite, "--markdown", str(path)]) == [suite]
    after = rm.sections(path.read_text())
    for other, part in rm.sections(RESULTS.read_text()).items():
        assert (after[other] == part) == (other != suite)
    assert f"command: `dcc-planner bench --suite {suite}`" in after[suite]
    assert rm.tables(path.read_text())[suite] == found[suite]


def test_the_readme_table_is_the_results_files():
    """README's results at a glance are docs/results.md's scenarios, as the bench writes them."""
    readme = (RESULTS.parents[1] / "README.md").read_text()
    block = readme[readme.index(rm.GLANCE):readme.index(rm.GLANCE_END) + len(rm.GLANCE_END)]
    assert block == rm.glance(RESULTS.read_text())


def test_a_walk_suite_measured_in_parts_keeps_the_other_walks_and_names_each_rows_commit(tmp_path):
    """`bench --suite scenarios --case NAME --markdown FILE` replaces that walk's row and keeps the
    others', each row naming the commit it was measured at; the command is the whole suite's."""
    raw = json.loads(RESULTS.with_suffix(".json").read_text())
    path = tmp_path / "docs" / "results.md"
    path.parent.mkdir()
    path.write_text(RESULTS.read_text())
    path.with_suffix(".json").write_text(RESULTS.with_suffix(".json").read_text())
    old = raw["scenarios"]["cases"]
    again = dict(old[1], final_goal_error_m=0.001, commit="ignored")
    new = {"name": "scenario: a walk not measured before", **{k: v for k, v in old[0].items() if k != "name"}}
    result = {"machine": raw["scenarios"]["machine"], "commit": "abcdef0123", "cases": [again, new]}
    rm.write(path, result, ["--suite", "scenarios", "--case", "x", "--case", "y", "--markdown", str(path)])
    after = json.loads(path.with_suffix(".json").read_text())["scenarios"]
    names = [c["name"] for c in after["cases"]]
    assert names[:len(old)] == [c["name"] for c in old] and names[-1] == new["name"]
    assert after["cases"][1]["final_goal_error_m"] == 0.001 and after["cases"][1]["commit"] == "abcdef0123"
    first = old[0].get("commit", raw["scenarios"]["commit"])
    assert after["cases"][0]["commit"] == first                               # kept, with its own commit
    assert after["command"] == "dcc-planner bench --suite scenarios"
    header, rows = rm.tables(path.read_text())["scenarios"]
    column = header.index("commit")
    assert rows[1][column] == "`abcdef0`" and rows[0][column] == f"`{first[:7]}`"
