"""The package speaks of itself only: no word of how it was made (its tracker, its work sessions,
its submissions) in the code, the command line's help, the config, the launch files or the docs."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WORDS = re.compile(r"\bissues?\b|\bsession \d|last landing|\blandings?\b of|last code commit|\bhelper'?s\b"
                   r"|scratch cop", re.IGNORECASE)
FILES = ["README.md", "Makefile", "setup.py", "package.xml", "bags/README.md", "docs/*.md", "config/*.yaml",
         "launch/*", "rviz/*", "dcc_planner_ros/**/*.py", "msg_conversion/*.py"]


def test_no_file_speaks_of_how_the_package_was_made():
    found = []
    for pattern in FILES:
        for path in sorted(ROOT.glob(pattern)):
            for n, line in enumerate(path.read_text().splitlines(), 1):
                if WORDS.search(line):
                    found.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not found, "\n".join(found)


def test_no_subcommand_help_speaks_of_it():
    from dcc_planner_ros.apps.cli import build_parser
    parser = build_parser()
    texts = [parser.format_help()]
    texts += [sub.format_help() for sub in parser.subcommands.values()]
    assert len(texts) > 10
    for text in texts:
        assert not WORDS.search(text), WORDS.search(text).group(0)
