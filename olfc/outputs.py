"""Output and cache folders, atomic text writes and the run status in metrics.json.

Command-line tools check (and create) every folder they will write into before any work starts,
so a bad `--out` or `--cache-dir` fails in milliseconds with exit code 2, not after a long run.
Exit codes of every tool: 0 done, 1 the run failed or aborted (the reason on stderr and in
`metrics.json` as `status` / `status_reason`), 2 bad input.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from olfc.errors import OlfcError

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_DONE",
    "EXIT_FAILED",
    "OutputError",
    "prepare_dir",
    "write_status",
    "write_text_atomic",
]

EXIT_DONE, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class OutputError(OlfcError):
    """An output or cache folder cannot be created or written."""


def prepare_dir(path: Path | str, option: str = "--out") -> Path:
    """Create folder `path` if needed and check that files can be written in it; `OutputError` names `option`."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} {path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write_check_", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"{option} {path} is not a writable folder: {exc.strerror or exc}") from exc
    return path


def write_text_atomic(path: Path | str, text: str) -> Path:
    """Write `text` to a temporary file beside `path`, then rename it onto `path` (never half-written)."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from exc
    return path


def write_status(out_dir: Path | str, status: str, reason: str = "", **fields) -> Path:
    """Record the run's `status` ("done" | "aborted" | "failed") and `reason` in `out_dir/metrics.json`.

    The fields are merged into an existing metrics.json written by this run (`fields` are added as they are);
    a failed run without one gets a metrics.json holding the status alone.
    """
    path = Path(out_dir) / "metrics.json"
    metrics: dict = {}
    if status == "done" or status == "aborted":
        try:
            loaded = json.loads(path.read_text(encoding="utf-8"))
            metrics = loaded if isinstance(loaded, dict) else {}
        except (OSError, ValueError):
            metrics = {}
    metrics.update(fields, status=status, status_reason=reason)
    return write_text_atomic(path, json.dumps(metrics, indent=2) + "\n")
