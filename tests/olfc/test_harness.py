"""The experiment harness: every tool's run record and its strict-JSON metrics.json."""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass

import numpy as np

from olfc.experiments.harness import Run, add_run_options, join_negative_values


@dataclass(frozen=True)
class _Config:
    seed: int = 3
    body_seed: int = 1
    target_deg: str = "30,-30,30,-60,30"


def _strict(text: str):
    def bad(name):
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=bad)


def test_a_run_records_name_seeds_config_runtime_and_provenance(tmp_path):
    """`Run.write` puts the run's name, seeds, config, wall time [s] and provenance around the results; the file
    is strict JSON (numpy converted, NaN/inf as null) and the returned dict holds the same record."""
    run = Run("demo", _Config(), tmp_path / "out")
    metrics = run.write({"error_deg": np.array([1.0, np.nan]), "peak_N": np.float64(np.inf)}, extra_key=2)
    data = _strict(run.path.read_text())
    assert data["experiment"] == "demo" and data["seed"] == 3 and data["body_seed"] == 1
    assert data["config"] == {"seed": 3, "body_seed": 1, "target_deg": "30,-30,30,-60,30"}
    assert data["error_deg"] == [1.0, None] and data["peak_N"] is None and data["extra_key"] == 2
    assert math.isfinite(data["runtime_s"]) and data["runtime_s"] >= 0
    prov = data["provenance"]
    assert {"packages", "git_commit", "python", "platform", "argv"} <= set(prov)
    assert {"numpy", "mujoco", "torch"} <= set(prov["packages"])
    assert next(iter(data)) == "experiment" and metrics["experiment"] == "demo"


def test_a_run_without_a_body_seed_records_only_its_seed(tmp_path):
    """Seeds are recorded only where the config has them; a namespace config (argparse) works too."""
    run = Run("tool", argparse.Namespace(seed=0, out="x"), tmp_path)
    run.write({})
    data = _strict(run.path.read_text())
    assert data["seed"] == 0 and "body_seed" not in data and data["config"] == {"seed": 0, "out": "x"}


def test_every_tool_takes_the_run_options_and_negative_values():
    """`--no-progress` and `--cache-dir` parse the same everywhere; `--opt -10,...` is a value, not a flag."""
    p = argparse.ArgumentParser()
    p.add_argument("--target-deg")
    add_run_options(p)
    args = p.parse_args(join_negative_values(["--target-deg", "-10,-60,0,-30,5", "--no-progress"]))
    assert args.target_deg == "-10,-60,0,-30,5" and args.no_progress and str(args.cache_dir) == "runs/cache"
    assert join_negative_values(["--seed", "-1"]) == ["--seed=-1"]
    assert join_negative_values(["--flag", "--other", "-x"]) == ["--flag", "--other", "-x"]
