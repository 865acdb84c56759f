"""Writing results: metrics.json (strict JSON, with the run's provenance) and PNG figures.

Every tool's metrics.json goes through `write_metrics`: the OLFC experiments, the stamp task, the sweep,
the estimation and the simulated calibration.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from olfc.outputs import write_text_atomic

__all__ = ["plt", "provenance", "save_figure", "to_jsonable", "write_metrics"]

#: Distributions whose versions a result depends on: key in `provenance()["packages"]` → distribution name.
PACKAGES = {
    "numpy": "numpy",
    "mujoco": "mujoco",
    "pin": "pin",
    "opencv": "opencv-python-headless",
    "torch": "torch",
    "pink": "pin-pink",
    "daqp": "daqp",
}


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


def _version(distribution: str) -> str | None:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    """Output of `git args` in the source tree of this package, or None (no git, not a checkout)."""
    try:
        done = subprocess.run(
            ["git", *args], cwd=Path(__file__).resolve().parent, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def _provenance() -> dict:
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {
        "packages": {key: _version(dist) for key, dist in PACKAGES.items()},
        "git_commit": commit,
        "git_dirty": None if status is None else bool(status),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "argv": list(sys.argv),
    }


def provenance() -> dict:
    """Where a result comes from: package versions (numpy, mujoco, pin, opencv, torch; None if missing),
    the git commit and whether tracked files differ from it (None outside a checkout), python, platform, argv."""
    return copy.deepcopy(_provenance())


def write_metrics(out_dir: Path, metrics: dict) -> Path:
    """Write `metrics.json` into `out_dir` (created if missing) with a `provenance` block, atomically;
    returns its path.

    The file is strict JSON: numpy values are converted and non-finite floats become null. `metrics` itself
    is not changed; a `provenance` key it already has is kept.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "metrics.json"
    data = to_jsonable({**metrics, "provenance": metrics.get("provenance", provenance())})
    return write_text_atomic(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def save_figure(fig: plt.Figure, out_dir: Path, name: str) -> Path:
    """Save `fig` as `out_dir/name` (PNG, 120 dpi) and close it; returns the path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / name
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
