"""Measured tables in README.md and docs/ generated from the runs' report.md and metrics.json files.

A generated table sits between two markers in a Markdown file::

    <!-- generated: KIND SOURCE [SOURCE ...] -->
    ... (rewritten by `make docs`; never edited by hand)
    <!-- generated: end -->

KIND names a renderer (`KINDS`); each SOURCE is a file under the runs folder (`--runs`, default
`runs`), e.g. `all/report.md` (the output of `olfc-experiment all`) or `all/structures/metrics.json`.
`python -m olfc.experiments.docs_tables FILE...` rewrites every block whose sources exist and leaves
the others as they are; `--check` changes nothing and exits 1 if a block differs from what its sources
give. The tables themselves are rendered by `olfc.experiments.results_tables` (and, for the stamp task
and the vision, by `stamp_task.report`).
"""

from __future__ import annotations

import argparse
import json
import logging
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from olfc.experiments.benchmark_report import design_summary
from olfc.experiments.results_tables import (
    bench_table,
    finding2_table,
    paper_table,
    structures_columns,
    structures_table,
)
from olfc.log import add_verbosity_options, apply_verbosity

__all__ = ["KINDS", "Block", "Renderer", "find_blocks", "main", "regenerate"]

log = logging.getLogger(__name__)

_START = re.compile(r"<!-- generated: (?P<kind>[\w-]+)(?P<sources>(?: [^ >]+)+) -->\n")
_END = "<!-- generated: end -->"


@dataclass(frozen=True)
class Block:
    """A generated block: its renderer, its source files (relative to the runs folder) and its text span."""

    kind: str
    sources: tuple[str, ...]
    start: int  # index of the first character after the start marker's newline
    end: int  # index of the end marker


def find_blocks(text: str) -> list[Block]:
    """Every generated block of a Markdown text, in order; `ValueError` for a start marker without its end."""
    blocks = []
    for m in _START.finditer(text):
        end = text.find(_END, m.end())
        if end < 0:
            raise ValueError(f"generated block {m.group('kind')!r} has no end marker {_END!r}")
        blocks.append(Block(m.group("kind"), tuple(m.group("sources").split()), m.end(), end))
    return blocks


def _json(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


#: kind -> renderer(source paths, their names as written in the marker) -> table lines.
Renderer = Callable[[list[Path], tuple[str, ...]], list[str]]
KINDS: dict[str, Renderer] = {
    "paper": lambda paths, names: paper_table(paths[0].read_text(encoding="utf-8"), f"runs/{names[0]}"),
    "structures": lambda paths, names: structures_table(_json(paths[0]), f"runs/{names[0]}"),
    "structures-columns": lambda paths, names: structures_columns(
        [_json(p) for p in paths], tuple(f"runs/{n}" for n in names)
    ),
    "bench": lambda paths, names: bench_table(_json(paths[0]), f"runs/{names[0]}"),
    "finding2": lambda paths, names: finding2_table([_json(p) for p in paths], tuple(f"runs/{n}" for n in names)),
    "benchmark-summary": lambda paths, names: design_summary(_json(paths[0]), f"runs/{names[0]}"),
}


def regenerate(text: str, runs: Path, kinds: dict[str, Renderer] = KINDS) -> tuple[str, list[str]]:
    """`text` with every block whose sources exist under `runs` rewritten; also the notes of skipped blocks."""
    out, pos, notes = [], 0, []
    for b in find_blocks(text):
        if b.kind not in kinds:
            raise ValueError(f"unknown generated table {b.kind!r}; known: {sorted(kinds)}")
        paths = [runs / s for s in b.sources]
        missing = [str(p) for p in paths if not p.is_file()]
        out.append(text[pos : b.start])
        if missing:
            notes.append(f"{b.kind}: kept as it is (missing {', '.join(missing)})")
            out.append(text[b.start : b.end])
        else:
            out.append("\n".join(kinds[b.kind](paths, b.sources)) + "\n")
        pos = b.end
    out.append(text[pos:])
    return "".join(out), notes


def main(argv: list[str] | None = None, kinds: dict[str, Renderer] = KINDS) -> int:
    """Rewrite (or, with --check, compare) the generated blocks of FILE...; exit 0 done / unchanged, 1 a block
    differs under --check, 2 bad input."""
    p = argparse.ArgumentParser(prog="docs_tables", description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="+", type=Path, help="Markdown files with generated blocks")
    p.add_argument("--runs", type=Path, default=Path("runs"), help="folder the sources are read from (default runs)")
    p.add_argument("--check", action="store_true", help="change nothing; exit 1 if a block is out of date")
    add_verbosity_options(p)
    args = p.parse_args(argv)
    apply_verbosity(args)
    stale = []
    for path in args.files:
        try:
            text = path.read_text(encoding="utf-8")
            new, notes = regenerate(text, args.runs, kinds)
        except (OSError, ValueError, KeyError) as exc:
            log.error("docs_tables: error: %s: %s", path, exc)
            return 2
        for note in notes:
            log.warning("%s: %s", path, note)
        if new != text:
            stale.append(str(path))
            if not args.check:
                path.write_text(new, encoding="utf-8")
    verb = "out of date" if args.check else "rewritten"
    print(f"{verb}: {', '.join(stale) if stale else 'none'}")
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
