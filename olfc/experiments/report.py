"""Writing experiment results: metrics.json (JSON-safe numpy conversion) and PNG figures."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from olfc.outputs import write_text_atomic

__all__ = ["plt", "save_figure", "to_jsonable", "write_metrics"]


def to_jsonable(obj: Any) -> Any:
    """Recursively convert numpy scalars/arrays, tuples and dataclass dicts into JSON types.

    Non-finite floats become None (JSON has no NaN), so a reader never parses invalid JSON.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if hasattr(obj, "__dataclass_fields__"):
        from dataclasses import asdict

        return to_jsonable(asdict(obj))
    return obj


def write_metrics(out_dir: Path, metrics: dict) -> Path:
    """Write `metrics.json` into `out_dir` (created if missing) atomically; returns its path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(out_dir / "metrics.json", json.dumps(to_jsonable(metrics), indent=2) + "\n")


def save_figure(fig: plt.Figure, out_dir: Path, name: str) -> Path:
    """Save `fig` as `out_dir/name` (PNG, 120 dpi) and close it; returns the path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / name
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
