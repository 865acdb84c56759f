"""The transition store: online samples (θ, θ', Δl, f), persisted append-only on disk.

File format (JSON lines): the first line is a header
``{"olfc_transition_store": 1, "joint_names": [...], "muscle_names": [...], "units": {...}}``;
every further line is one sample ``{"theta": [J], "theta_next": [J], "delta_length": [M],
"tension": [M]}`` in rad, rad, m, N (J joints, M muscles of the store's design). Each accepted sample
is written as one line, flushed and fsynced before `add` returns, so a killed run loses no stored sample.

Reopening (resume) keeps every complete sample whatever happened to the file:
- a cut-off last line (a write interrupted by a kill) is dropped and cut from the file before the
  next write, so a new sample never lands on a partial line (`dropped_lines`);
- a corrupt line elsewhere is skipped with a warning naming the line (`corrupt_lines`);
- a sample with NaN/inf or ‖Δl‖₂ ≥ C_length is skipped with a warning (`rejected_on_load`).

Samples are held in preallocated arrays that grow by doubling, so `add` and `take` cost O(1) and
O(k), not O(store size).
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np

from olfc.design import Design, get_design
from olfc.errors import OlfcError
from olfc.networks.transition import TransitionBatch

__all__ = ["SCHEMA_VERSION", "StoreError", "StoreWarning", "TransitionStore"]

#: Version of the file format written in the header line.
SCHEMA_VERSION = 1
_HEADER_KEY = "olfc_transition_store"
_FIELDS = ("theta", "theta_next", "delta_length", "tension")
_UNITS = {"theta": "rad", "theta_next": "rad", "delta_length": "m", "tension": "N"}


class StoreError(OlfcError):
    """The store file cannot be read or written, or a sample has the wrong form."""


class StoreWarning(UserWarning):
    """A stored line was skipped on load (cut off, corrupt, non-finite or ‖Δl‖₂ ≥ C_length)."""


def _header(design: Design) -> dict:
    return {
        _HEADER_KEY: SCHEMA_VERSION,
        "joint_names": list(design.joint_names),
        "muscle_names": list(design.muscle_names),
        "units": _UNITS,
    }


class TransitionStore:
    """Samples in memory, optionally mirrored to an append-only JSONL file.

    Args:
        c_length: keep a sample only if ‖Δl‖₂ < c_length [m] (paper: 0.1 m).
        path: JSONL file; existing complete samples are loaded (resume). Its folder is created.
        design: the design whose joint and muscle names the file's header holds (None: the default); a file
            of another design is refused.

    Attributes:
        rejected: samples refused by `add` (non-finite or ‖Δl‖₂ ≥ C_length).
        dropped_lines: cut-off last lines removed on load (0 or 1).
        corrupt_lines: 1-based line numbers skipped on load because they were unreadable.
        rejected_on_load: 1-based line numbers skipped on load (non-finite or ‖Δl‖₂ ≥ C_length).
    """

    def __init__(self, c_length: float = 0.1, path: Path | None = None, design: Design | str | None = None) -> None:
        self.design = get_design(design)
        self._sizes = {
            "theta": self.design.n_joints,
            "theta_next": self.design.n_joints,
            "delta_length": self.design.n_muscles,
            "tension": self.design.n_muscles,
        }
        try:
            c_length = float(c_length)
        except (TypeError, ValueError) as exc:
            raise StoreError(f"c_length must be a number of metres, got {c_length!r}") from exc
        if not (np.isfinite(c_length) and c_length > 0):
            raise StoreError(f"c_length must be a finite length > 0 m, got {c_length}")
        self.c_length = c_length
        self.path = None if path is None else Path(path)
        self._n = 0
        self._arrays = {k: np.empty((16, n)) for k, n in self._sizes.items()}
        self.rejected = 0
        self.dropped_lines = 0
        self.corrupt_lines: list[int] = []
        self.rejected_on_load: list[int] = []
        if self.path is not None:
            self._open()

    def __len__(self) -> int:
        return self._n

    def __repr__(self) -> str:
        return f"TransitionStore(n={len(self)}, c_length_mm={self.c_length * 1e3:.0f}, path={self.path})"

    # ----------------------------------------------------------------------------- samples
    def _row(self, values) -> dict[str, np.ndarray]:
        row = {}
        for k, v in zip(_FIELDS, values, strict=True):
            try:
                a = np.asarray(v, dtype=float)
            except (TypeError, ValueError) as exc:
                raise StoreError(f"{k} must be numeric [{_UNITS[k]}], got {v!r}") from exc
            if a.size != self._sizes[k]:
                raise StoreError(f"{k} must hold {self._sizes[k]} values [{_UNITS[k]}], got shape {a.shape}")
            row[k] = a.reshape(self._sizes[k])
        return row

    def _acceptable(self, row: dict[str, np.ndarray]) -> bool:
        finite = all(np.all(np.isfinite(v)) for v in row.values())
        return finite and float(np.linalg.norm(row["delta_length"])) < self.c_length

    def _append(self, row: dict[str, np.ndarray]) -> None:
        if self._n == len(self._arrays["theta"]):
            for k, a in self._arrays.items():
                grown = np.empty((2 * len(a), a.shape[1]))
                grown[: self._n] = a[: self._n]
                self._arrays[k] = grown
        for k, v in row.items():
            self._arrays[k][self._n] = v
        self._n += 1

    def add(self, theta, theta_next, delta_length, tension) -> bool:
        """Store one transition (θ, θ' [rad], (J,); Δl [m], f [N], (M,)).

        Returns False (and counts it in `rejected`) when a value is NaN/inf or ‖Δl‖₂ ≥ C_length;
        raises `StoreError` for a wrong shape or a file that cannot be written.
        """
        row = self._row((theta, theta_next, delta_length, tension))
        if not self._acceptable(row):
            self.rejected += 1
            return False
        if self.path is not None:
            line = json.dumps({k: v.tolist() for k, v in row.items()}) + "\n"
            self._write(line)
        self._append(row)
        return True

    def take(self, idx) -> TransitionBatch:
        """The samples at indices `idx` (copies), O(len(idx))."""
        idx = np.asarray(idx, dtype=int)
        if idx.size and (idx.min() < -self._n or idx.max() >= self._n):
            raise StoreError(f"sample index out of range for a store of {self._n} samples")
        return TransitionBatch(*(self._arrays[k][: self._n][idx] for k in _FIELDS))

    def batch(self) -> TransitionBatch:
        """Every stored sample as arrays (copies), (N, ·)."""
        return TransitionBatch(*(self._arrays[k][: self._n].copy() for k in _FIELDS))

    # --------------------------------------------------------------------------------- file
    def _write(self, text: str) -> None:
        try:
            with open(self.path, "a", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            raise StoreError(f"cannot write the transition store {self.path}: {exc}") from exc

    def _warn(self, message: str) -> None:
        warnings.warn(f"transition store {message}", StoreWarning, stacklevel=6)  # the caller of TransitionStore()

    def _open(self) -> None:
        """Create the folder and file (with its header) or load the existing file (resume)."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self.path.is_dir():
                raise StoreError(f"transition store path {self.path} is a folder, not a file")
            data = self.path.read_bytes() if self.path.exists() else b""
        except OSError as exc:
            raise StoreError(f"cannot open the transition store {self.path}: {exc}") from exc
        if not data.strip():
            try:
                self.path.write_text(json.dumps(_header(self.design)) + "\n", encoding="utf-8")
            except OSError as exc:
                raise StoreError(f"cannot create the transition store {self.path}: {exc}") from exc
            return
        self._load(data)

    def _load(self, data: bytes) -> None:
        lines = data.split(b"\n")
        complete, tail = lines[:-1], lines[-1]  # the bytes after the last newline are a cut-off write
        for n, raw in enumerate(complete, 1):
            if raw.strip():
                self._load_line(n, raw)
        if tail:  # any byte after the last newline, even whitespace, would join the next sample's line
            self._repair_tail(len(complete) + 1, tail, len(data) - len(tail))

    def _parse(self, raw: bytes) -> dict | None:
        try:
            obj = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            return None
        return obj if isinstance(obj, dict) else None

    def _load_line(self, n: int, raw: bytes) -> None:
        obj = self._parse(raw)
        if obj is not None and _HEADER_KEY in obj:
            if n != 1:
                self.corrupt_lines.append(n)
                self._warn(f"{self.path}:{n}: a header line in the middle of the file was skipped")
            else:
                self._check_header(obj)
            return
        row = self._sample(obj)
        if row is None:
            self.corrupt_lines.append(n)
            self._warn(f"{self.path}:{n}: unreadable line skipped ({raw[:60]!r})")
        elif not self._acceptable(row):
            self.rejected_on_load.append(n)
            self._warn(f"{self.path}:{n}: sample skipped: NaN/inf or ‖Δl‖₂ ≥ C_length = {self.c_length * 1e3:.0f} mm")
        else:
            self._append(row)

    def _sample(self, obj: dict | None) -> dict[str, np.ndarray] | None:
        if obj is None:
            return None
        try:
            return self._row(tuple(obj[k] for k in _FIELDS))
        except (KeyError, StoreError):
            return None

    def _check_header(self, header: dict) -> None:
        if header.get(_HEADER_KEY) != SCHEMA_VERSION:
            raise StoreError(
                f"{self.path}: store schema version {header.get(_HEADER_KEY)!r} is not supported "
                f"(expected {SCHEMA_VERSION})"
            )
        d = self.design
        for key, want in (("joint_names", list(d.joint_names)), ("muscle_names", list(d.muscle_names))):
            if header.get(key) != want:
                raise StoreError(f"{self.path}: header {key} is {header.get(key)!r}, expected {want!r}")

    def _repair_tail(self, n: int, tail: bytes, offset: int) -> None:
        """Keep a last line that is a whole sample without its newline; cut anything else off the file."""
        obj = self._parse(tail)
        row = self._sample(obj)
        if n == 1 and obj is not None and _HEADER_KEY in obj:  # a header without its newline
            self._check_header(obj)
            self._write("\n")
            return
        try:
            if row is not None:
                self._write("\n")
                if self._acceptable(row):
                    self._append(row)
                else:
                    self.rejected_on_load.append(n)
                return
            os.truncate(self.path, offset)
        except OSError as exc:
            raise StoreError(f"cannot repair the cut-off last line of {self.path}: {exc}") from exc
        if tail.strip():  # whitespace after the last newline is no sample: removed without a word
            self.dropped_lines += 1
            self._warn(f"{self.path}:{n}: cut-off last line removed ({len(tail)} bytes)")
