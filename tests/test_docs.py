"""The user's guide and the concept pages: links resolve, the README keeps its shape, no development diary."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
#: Generated from the benchmark's metrics.json (`make docs`); it may not exist in a checkout yet.
OPTIONAL_TARGETS = {ROOT / "docs" / "benchmark.md"}
#: Words about how the project was developed (split so that this file does not match itself).
HISTORY = re.compile("|".join(["stop [0-9]", "this" + " version", "until" + " stop"]), re.IGNORECASE)
TEXT_SUFFIXES = {".py", ".md", ".toml", ".xml", ".txt", ".cfg", ".yml", ".yaml", ""}
SKIP_DIRS = {".git", ".venv", "runs", "__pycache__", ".pytest_cache", ".ruff_cache"}

_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")  # links and images alike
_FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.MULTILINE | re.DOTALL)


def _strip_code(text: str) -> str:
    """The text without fenced blocks (a link-like string inside code is not a link)."""
    return _FENCE.sub("", text)


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation (backticks, dots, slashes) dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    return {_slug(h) for h in re.findall(r"^#{1,6} (.+)$", _strip_code(page.read_text()), re.MULTILINE)}


def links(page: Path) -> list[str]:
    """Relative link targets of a Markdown page (web links and mail addresses left out)."""
    return [t for t in _LINK.findall(_strip_code(page.read_text())) if not re.match(r"[a-z]+:", t)]


def broken_links(page: Path) -> list[str]:
    """Targets of `page` that name no file of the repository, or no heading of the linked page."""
    broken = []
    for target in links(page):
        path_part, _, anchor = target.partition("#")
        dest = (page.parent / path_part).resolve() if path_part else page
        if dest in OPTIONAL_TARGETS:
            continue
        if not dest.exists() or ROOT not in (dest, *dest.parents):
            broken.append(target)
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(target)
    return broken


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_resolves(page):
    """Each relative link of README.md and docs/ names a file of the repository (and an existing heading)."""
    assert broken_links(page) == []


def test_the_link_check_can_fail(tmp_path):
    """A link (or an image) to a missing file or a missing heading is reported; one to the optional benchmark page
    is not."""
    page = tmp_path / "page.md"
    (tmp_path / "other.md").write_text("# A heading\n")
    page.write_text(
        "[a](missing.md) [b](other.md#a-heading) [c](other.md#nope) [d](https://example.org/x.md) ![f](no.png)\n"
        "```\n[e](in_code.md)\n```\n"
    )
    global ROOT
    saved, ROOT = ROOT, tmp_path
    try:
        assert broken_links(page) == ["missing.md", "other.md#nope", "no.png"]
    finally:
        ROOT = saved


def test_the_concept_pages_exist_and_the_readme_links_them():
    """One page per concept under docs/, each linked from the README, and the benchmark page linked too."""
    targets = {(README.parent / t.partition("#")[0]).resolve() for t in links(README)}
    for name in ("body", "controllers", "experiments", "vision_calibration", "stamp_task", "design_decisions"):
        assert (ROOT / "docs" / f"{name}.md").exists(), name
        assert (ROOT / "docs" / f"{name}.md").resolve() in targets, name
    assert (ROOT / "docs" / "benchmark.md").resolve() in targets
    assert "benchmark.md" in " ".join(links(ROOT / "docs" / "controllers.md"))


def test_the_readme_is_a_short_guide():
    """README.md stays under 300 lines, shows one picture (a file of the repository); its quick start is one block
    of exactly `make demo` and `make test`."""
    text = README.read_text()
    assert len(text.splitlines()) <= 300
    pictures = re.findall(r"!\[[^\]]+\]\(([^)\s]+)\)", _strip_code(text))
    assert len(pictures) == 1 and (ROOT / pictures[0]).is_file()
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = _FENCE.findall(quick)
    assert len(blocks) == 1
    assert blocks[0].split("\n")[:-1] == ["make demo", "make test"]
    for section in ("## Install", "## Command-line tools", "## Known limits", "## How to cite", "## License"):
        assert section in text, section


def test_the_readme_example_is_the_quickstart_script():
    """The README's Python example is examples/quickstart.py (below its docstring), which the tests run."""
    block = re.search(r"```python\n(.*?)```", README.read_text(), re.DOTALL)
    assert block is not None
    script = (ROOT / "examples" / "quickstart.py").read_text()
    body = script.split('"""', 2)[2].lstrip("\n")
    assert block.group(1) == body


def project_text_files(root: Path = ROOT) -> list[Path]:
    """The project's own text files (sources, docs, configs), without virtualenvs, caches and run outputs."""
    files = []
    for path in root.rglob("*"):
        rel = path.relative_to(root)
        if any(part in SKIP_DIRS or part.endswith(".egg-info") for part in rel.parts) or not path.is_file():
            continue
        if path.suffix in TEXT_SUFFIXES:
            files.append(path)
    return files


def test_no_text_speaks_of_how_the_project_was_developed():
    """No source, doc, test or config file mentions development stops or versions of the project."""
    hits = [
        f"{p.relative_to(ROOT)}:{n}: {line.strip()}"
        for p in project_text_files()
        for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
        if HISTORY.search(line)
    ]
    assert hits == []


def test_the_history_check_can_fail():
    """The pattern catches the phrases it is meant to catch."""
    for phrase in ("measured in Stop " + "9", "what " + "this" + " version changed", "until" + " stop " + "8"):
        assert HISTORY.search(phrase)
    assert not HISTORY.search("the routine stops at 3 mm")


def test_the_readme_lists_every_command_line_tool():
    """Each console script of pyproject.toml has a row in the README's table of command-line tools."""
    tomllib = pytest.importorskip("tomllib")
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    table = README.read_text().split("## Command-line tools", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in table.splitlines() if line.startswith("| `")]
    assert sorted(scripts) == sorted(row.split("`")[1].split()[0] for row in rows)
