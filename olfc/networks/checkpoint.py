"""Checkpoints: a torch state dict (`NAME.pt`) beside JSON metadata (`NAME.json`).

The metadata holds the format version, the network kind and sizes, the design's name and its joint
and muscle names, and the input/output scaling, so loading can check that a file belongs to this
design and this network before any number is used (a network trained for one design refuses to load
on another). Every problem is a `CheckpointError` naming the file and what is wrong.

Both files are written atomically (a temporary file in the same folder, then a rename), the `.pt`
first: a checkpoint interrupted while saving is either the old one, or a `.pt` without its `.json`,
which loading reports as missing.
"""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from olfc.design import Design, get_design
from olfc.errors import OlfcError
from olfc.networks.mlp import ScaledMLP

__all__ = [
    "FORMAT_VERSION",
    "CacheWarning",
    "CheckpointError",
    "atomic_write",
    "load_cached",
    "load_network",
    "save_network",
]

FORMAT_VERSION = 1


class CheckpointError(OlfcError):
    """A checkpoint is missing, corrupt or does not match the expected network/body."""


class CacheWarning(UserWarning):
    """A cache entry was unreadable and is rebuilt."""


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Call `write(tmp)` on a temporary file beside `path`, then rename it onto `path` (never half-written)."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise CheckpointError(f"cannot write {path}: {exc}") from exc
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except OSError as exc:
        raise CheckpointError(f"cannot write {path}: {exc}") from exc
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def load_cached(path: Path, load: Callable[[Path], object]):
    """`load(path)` for a cache entry; None (rebuild) if it is absent, or with a `CacheWarning` if it is corrupt."""
    path = Path(path).with_suffix(".pt")
    if not path.is_file() and not path.with_suffix(".json").is_file():
        return None
    try:
        return load(path)
    except CheckpointError as exc:
        warnings.warn(f"cache entry {path.name} is unusable and is rebuilt: {exc}", CacheWarning, stacklevel=3)
        return None


def save_network(
    model: ScaledMLP, path: Path, kind: str, extra: dict | None = None, design: Design | str | None = None
) -> Path:
    """Write `path` (.pt) and its metadata (.json) for a network of `design` (None: the default); returns the .pt
    path."""
    path = Path(path).with_suffix(".pt")
    design = get_design(design)
    meta = {
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "n_in": model.n_in,
        "n_out": model.n_out,
        "hidden": list(model.hidden),
        "design": design.name,
        "joint_names": list(design.joint_names),
        "muscle_names": list(design.muscle_names),
        "scaling": {k: getattr(model, k).tolist() for k in ("in_mean", "in_std", "out_mean", "out_std")},
        "extra": extra or {},
    }
    atomic_write(path, lambda tmp: torch.save(model.state_dict(), tmp))
    atomic_write(path.with_suffix(".json"), lambda tmp: tmp.write_text(json.dumps(meta, indent=1)))
    return path


def load_network(path: Path, kind: str, design: Design | str | None = None) -> tuple[ScaledMLP, dict]:
    """Load and validate a checkpoint of network `kind` for `design` (None: the default); returns (model,
    metadata)."""
    path = Path(path).with_suffix(".pt")
    meta_path = path.with_suffix(".json")
    for p in (path, meta_path):
        if not p.is_file():
            raise CheckpointError(f"checkpoint file {p} does not exist")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise CheckpointError(f"checkpoint metadata {meta_path} cannot be read: {exc}") from exc
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise CheckpointError(f"checkpoint metadata {meta_path} is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict):
        raise CheckpointError(f"checkpoint metadata {meta_path} must be a JSON object")
    design = get_design(design)
    _check_design(meta_path, meta, design)
    expected = {"format_version": FORMAT_VERSION, "kind": kind}
    for key, want in expected.items():
        if meta.get(key) != want:
            raise CheckpointError(f"checkpoint {meta_path}: field {key!r} is {meta.get(key)!r}, expected {want!r}")
    try:
        n_in, n_out, hidden = int(meta["n_in"]), int(meta["n_out"]), [int(h) for h in meta["hidden"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {meta_path}: n_in/n_out/hidden missing or invalid") from exc
    if min([n_in, n_out, *hidden]) < 1 or len(hidden) > 16 or max([n_in, n_out, *hidden]) > 4096:
        raise CheckpointError(f"checkpoint {meta_path}: sizes n_in={n_in}, n_out={n_out}, hidden={hidden} are invalid")
    if meta.setdefault("extra", {}) is None or not isinstance(meta["extra"], dict):
        raise CheckpointError(f"checkpoint {meta_path}: field 'extra' must be a JSON object, got {meta['extra']!r}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for corrupt files
        raise CheckpointError(f"checkpoint {path} is corrupt or not a torch state dict: {exc}") from exc
    model = ScaledMLP(n_in, n_out, hidden)
    try:
        model.load_state_dict(state)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"checkpoint {path} does not fit a {n_in}->{hidden}->{n_out} network: {exc}") from exc
    for name, t in model.state_dict().items():
        if not torch.isfinite(t).all():
            raise CheckpointError(f"checkpoint {path}: parameter {name!r} contains NaN/inf")
    if not np.all(model.in_std.numpy() > 0) or not np.all(model.out_std.numpy() > 0):
        raise CheckpointError(f"checkpoint {path}: scaling std must be > 0")
    _check_scaling(meta_path, meta.get("scaling"), model)
    return model, meta


def _check_design(meta_path: Path, meta: dict, design: Design) -> None:
    """One-line `CheckpointError` when the checkpoint was trained for another design (its name, or its joint and
    muscle names when the file predates the design field)."""
    joints, muscles = meta.get("joint_names"), meta.get("muscle_names")
    name = meta.get("design", design.name)
    if name == design.name and joints == list(design.joint_names) and muscles == list(design.muscle_names):
        return
    if name == design.name:
        key = "joint_names" if joints != list(design.joint_names) else "muscle_names"
        raise CheckpointError(f"checkpoint {meta_path}: field {key!r} does not match design {design.sizes()}")
    n_j = len(joints) if isinstance(joints, list) else "?"
    n_m = len(muscles) if isinstance(muscles, list) else "?"
    raise CheckpointError(
        f"checkpoint {meta_path} was trained for design {name!r} ({n_j} joints, {n_m} muscles), "
        f"not for {design.sizes()}"
    )


def _check_scaling(meta_path: Path, scaling, model: ScaledMLP) -> None:
    """The JSON `scaling` must equal the scaling buffers stored with the weights."""
    if not isinstance(scaling, dict):
        raise CheckpointError(f"checkpoint {meta_path}: field 'scaling' must be a JSON object, got {scaling!r}")
    for key in ("in_mean", "in_std", "out_mean", "out_std"):
        stored = getattr(model, key).numpy()
        try:
            value = np.asarray(scaling[key], dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"checkpoint {meta_path}: scaling {key!r} missing or not numeric") from exc
        if value.shape != stored.shape or not np.allclose(value, stored, rtol=1e-5, atol=1e-7):
            raise CheckpointError(f"checkpoint {meta_path}: scaling {key!r} does not match the weights file")
