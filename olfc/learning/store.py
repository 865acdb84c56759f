"""The transition store: online samples (θ, θ', Δl, f), persisted append-only on disk.

Each accepted sample is one JSON line, flushed and fsynced before `add` returns, so a killed run
loses no stored sample; reopening the file resumes with every complete line (a line cut off by the
kill is dropped and reported in `dropped_lines`). Only samples with ‖Δl‖₂ < C_length are kept.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from olfc.errors import OlfcError
from olfc.networks.transition import TransitionBatch

__all__ = ["StoreError", "TransitionStore"]

_FIELDS = ("theta", "theta_next", "delta_length", "tension")
_SIZES = {"theta": 5, "theta_next": 5, "delta_length": 10, "tension": 10}


class StoreError(OlfcError):
    """The store file is unreadable or holds an invalid sample."""


class TransitionStore:
    """Samples in memory, optionally mirrored to an append-only JSONL file.

    Args:
        c_length: keep a sample only if ‖Δl‖₂ < c_length [m] (paper: 0.1 m).
        path: JSONL file; existing complete lines are loaded (resume).
    """

    def __init__(self, c_length: float = 0.1, path: Path | None = None) -> None:
        self.c_length = c_length
        self.path = None if path is None else Path(path)
        self._rows: dict[str, list[np.ndarray]] = {k: [] for k in _FIELDS}
        self.rejected = 0
        self.dropped_lines = 0
        if self.path is not None and self.path.exists():
            self._load()

    def __len__(self) -> int:
        return len(self._rows["theta"])

    def __repr__(self) -> str:
        return f"TransitionStore(n={len(self)}, c_length_mm={self.c_length * 1e3:.0f}, path={self.path})"

    def add(self, theta, theta_next, delta_length, tension) -> bool:
        """Store one transition; returns False (and counts it) when ‖Δl‖₂ ≥ C_length or non-finite."""
        row = {
            k: np.asarray(v, dtype=float).reshape(_SIZES[k])
            for k, v in zip(_FIELDS, (theta, theta_next, delta_length, tension), strict=True)
        }
        finite = all(np.all(np.isfinite(v)) for v in row.values())
        if not finite or np.linalg.norm(row["delta_length"]) >= self.c_length:
            self.rejected += 1
            return False
        for k, v in row.items():
            self._rows[k].append(v)
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "a") as fh:
                fh.write(json.dumps({k: v.tolist() for k, v in row.items()}) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
        return True

    def batch(self) -> TransitionBatch:
        """Every stored sample as arrays."""
        if len(self) == 0:
            return TransitionBatch(np.zeros((0, 5)), np.zeros((0, 5)), np.zeros((0, 10)), np.zeros((0, 10)))
        return TransitionBatch(*(np.array(self._rows[k]) for k in _FIELDS))

    def _load(self) -> None:
        lines = self.path.read_text().split("\n")
        complete, tail = lines[:-1], lines[-1]  # the text after the last newline is a cut-off write
        if tail.strip():
            self.dropped_lines += 1
        for n, line in enumerate(complete, 1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
                values = {k: np.asarray(row[k], dtype=float).reshape(_SIZES[k]) for k in _FIELDS}
            except (json.JSONDecodeError, KeyError, ValueError, TypeError) as exc:
                raise StoreError(f"{self.path}:{n}: invalid transition sample ({exc})") from exc
            for k, v in values.items():
                self._rows[k].append(v)
