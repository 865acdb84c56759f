"""Checkpoints: a torch state dict (`NAME.pt`) beside JSON metadata (`NAME.json`).

The metadata holds the format version, the network kind and sizes, the joint and muscle names and
the input/output scaling, so loading can check that a file belongs to this body and this network
before any number is used. Every problem is a `CheckpointError` naming the file and what is wrong.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from olfc.body import JOINT_NAMES, MUSCLE_NAMES
from olfc.errors import OlfcError
from olfc.networks.mlp import ScaledMLP

__all__ = ["FORMAT_VERSION", "CheckpointError", "load_network", "save_network"]

FORMAT_VERSION = 1


class CheckpointError(OlfcError):
    """A checkpoint is missing, corrupt or does not match the expected network/body."""


def save_network(model: ScaledMLP, path: Path, kind: str, extra: dict | None = None) -> Path:
    """Write `path` (.pt) and its metadata (.json); returns the .pt path."""
    path = Path(path).with_suffix(".pt")
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(model.state_dict(), path)
    meta = {
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "n_in": model.n_in,
        "n_out": model.n_out,
        "hidden": list(model.hidden),
        "joint_names": list(JOINT_NAMES),
        "muscle_names": list(MUSCLE_NAMES),
        "scaling": {k: getattr(model, k).tolist() for k in ("in_mean", "in_std", "out_mean", "out_std")},
        "extra": extra or {},
    }
    path.with_suffix(".json").write_text(json.dumps(meta, indent=1))
    return path


def load_network(path: Path, kind: str) -> tuple[ScaledMLP, dict]:
    """Load and validate a checkpoint of network `kind`; returns (model, metadata)."""
    path = Path(path).with_suffix(".pt")
    meta_path = path.with_suffix(".json")
    for p in (path, meta_path):
        if not p.is_file():
            raise CheckpointError(f"checkpoint file {p} does not exist")
    try:
        meta = json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"checkpoint metadata {meta_path} is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict):
        raise CheckpointError(f"checkpoint metadata {meta_path} must be a JSON object")
    expected = {
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "joint_names": list(JOINT_NAMES),
        "muscle_names": list(MUSCLE_NAMES),
    }
    for key, want in expected.items():
        if meta.get(key) != want:
            raise CheckpointError(f"checkpoint {meta_path}: field {key!r} is {meta.get(key)!r}, expected {want!r}")
    try:
        n_in, n_out, hidden = int(meta["n_in"]), int(meta["n_out"]), [int(h) for h in meta["hidden"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {meta_path}: n_in/n_out/hidden missing or invalid") from exc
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
    return model, meta
