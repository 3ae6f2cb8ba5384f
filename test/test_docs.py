"""The docs' pictures and links: every image in docs/ is shown by a page, and every image or page a
page links to is there."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_every_image_in_docs_is_shown_and_every_link_resolves():
    shown, missing = set(), []
    for page in PAGES:
        for target in LINK.findall(page.read_text()):
            if target.startswith(("http://", "https://")):
                continue
            path = (page.parent / target).resolve()
            if not path.exists():
                missing.append(f"{page.relative_to(ROOT)}: {target}")
            shown.add(path)
    assert not missing, missing
    unshown = [p.name for p in sorted((ROOT / "docs").glob("*.png")) if p.resolve() not in shown]
    assert not unshown, f"images no page shows: {unshown}"


def test_design_has_a_table_of_contents_of_its_sections():
    text = (ROOT / "docs" / "design.md").read_text()
    sections = re.findall(r"(?m)^## (.+)$", text)
    contents = text.split("## Contents", 1)[1].split("\n## ", 1)[0]
    listed = re.findall(r"\[([^\]]+)\]\(#", contents)
    assert listed == [s for s in sections if s != "Contents"]


def test_readme_is_for_users_and_short():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 300
    assert text.count("```sh") >= 1 and "make run" in text and "make test" in text
