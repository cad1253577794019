"""The README is a newcomer's page and every link of it and of docs/ leads somewhere.

The README stays short (what it is, the two Quickstart lines, what is where, the command
table, links); the rest lives in ``docs/``.  Every relative link (file and ``#anchor``) of
README.md and docs/*.md resolves, so moving a section cannot leave a dangling link.
The Quickstart's main job runs as written (``tests/test_quickstart.py``).
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 300
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def _anchors(path: Path) -> set[str]:
    """GitHub's anchors of the headings of a markdown file."""
    out = set()
    in_code = False
    for line in path.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        m = re.match(r"^#{1,6} (.*)$", line)
        if m and not in_code:
            out.add(re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-"))
    return out


def _links(path: Path):
    text = re.sub(r"(?ms)^```.*?^```", "", path.read_text())  # not inside code blocks
    text = re.sub(r"`[^`\n]*`", "", text)
    return _LINK.findall(text)


def test_the_readme_is_short():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines (at most {README_MAX_LINES})"


def test_the_quickstart_has_exactly_two_command_lines_and_ci_runs_the_second():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"(?ms)^## Quickstart\n.*?^```sh\n(.*?)^```", text).group(1)
    lines = [line for line in block.splitlines() if line.strip()]
    assert len(lines) == 2 and "beamrig demo" in lines[0]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert lines[1] in ci, f".ci/run does not run the README's test command {lines[1]!r}"


@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(ROOT).as_posix() for p in PAGES])
def test_every_relative_link_resolves(page):
    broken = []
    for target in _links(page):
        if re.match(r"^[a-z]+:", target):  # https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        file = page if not path else (page.parent / path).resolve()
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif anchor and file.suffix == ".md" and anchor not in _anchors(file):
            broken.append(f"{target}: no heading #{anchor}")
    assert broken == []

