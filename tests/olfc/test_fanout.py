"""The fan-out of runs on toy runs: resume by config hash, seeding, processes, failures, a killed worker, plans."""

from __future__ import annotations

import importlib.util
import json
import os
import random
import time
from pathlib import Path

import numpy as np
import pytest

from olfc.experiments.fanout import (
    FanoutError,
    FanoutOptions,
    RunFailedError,
    RunSpec,
    collect,
    config_hash,
    read_plan,
    run_all,
    write_plan,
)
from olfc.log import configure_logging


def draw(config: dict, run_dir: Path) -> None:
    """A toy run: numbers from the global generators (seeded by the fan-out) and the thread settings it ran with."""
    import torch

    if config.get("fail"):
        raise ValueError(f"bad value {config['x']}")
    if config.get("slow"):
        time.sleep(config["slow"])
    if config.get("needs") and not _finished(run_dir.parent / config["needs"]):
        raise ValueError(f"{config['needs']} has not finished")
    if config.get("die_after"):  # a killed worker, once the other run has finished
        other = run_dir.parent / config["die_after"] / "metrics.json"
        for _ in range(600):
            if other.is_file() and "config_hash" in json.loads(other.read_text()):
                os._exit(3)
            time.sleep(0.05)
    values = {
        "x": config["x"],
        "numpy": float(np.random.random()),  # noqa: NPY002
        "python": random.random(),
        "torch": float(torch.rand(1)),
        "torch_threads": torch.get_num_threads(),
        "omp_threads": os.environ.get("OMP_NUM_THREADS"),
    }
    (run_dir / "metrics.json").write_text(json.dumps(values))
    with open(run_dir.parent / "calls.txt", "a") as fh:
        fh.write(run_dir.name + "\n")


def _finished(run_dir: Path) -> bool:
    path = run_dir / "metrics.json"
    return path.is_file() and "config_hash" in json.loads(path.read_text())


def other(config: dict, run_dir: Path) -> None:
    """Another toy run function (its hash differs from `draw`'s on the same config)."""


def _specs(n: int = 3, **extra_config) -> list[RunSpec]:
    return [RunSpec(f"run{i}", draw, {"x": i, **extra_config}) for i in range(n)]


def _calls(out: Path) -> list[str]:
    path = out / "calls.txt"
    return path.read_text().split() if path.exists() else []


def _results(metrics: list[dict]) -> list[dict]:
    return [{k: v for k, v in m.items() if k not in ("config_hash", "omp_threads")} for m in metrics]


def test_the_config_hash_depends_on_the_config_and_the_function_only():
    assert config_hash(draw, {"x": 1, "y": [1.0, 2]}) == config_hash(draw, {"y": (1.0, 2), "x": 1})
    assert config_hash(draw, {"x": 1}) != config_hash(draw, {"x": 2})
    assert config_hash(draw, {"x": 1}) != config_hash(other, {"x": 1})


def test_a_rerun_skips_finished_runs_and_reruns_missing_or_changed_ones(tmp_path, capsys):
    """Every run's metrics.json holds its config hash; a rerun runs only the run without one and the run whose
    config changed, and says so (on stderr, through the tools' logging)."""
    configure_logging()
    out = tmp_path / "out"
    first = run_all(_specs(), out, FanoutOptions(progress=False))
    assert _calls(out) == ["run0", "run1", "run2"]
    assert [m["config_hash"] for m in first] == [s.config_hash for s in _specs()]
    (out / "run1" / "metrics.json").unlink()
    again = run_all(_specs(), out, FanoutOptions(progress=False))
    assert _calls(out)[3:] == ["run1"] and _results(again) == _results(first)
    assert "2 of 3 runs already finished" in capsys.readouterr().err
    changed = [*_specs(2), RunSpec("run2", draw, {"x": 2, "new": True})]
    run_all(changed, out, FanoutOptions(progress=False))
    assert _calls(out)[4:] == ["run2"]
    assert "config changed, running again: run2" in capsys.readouterr().err


def test_results_do_not_depend_on_the_number_of_processes(tmp_path, monkeypatch):
    """Each run seeds the global generators from its own hash and runs on one torch thread (and one OpenMP
    thread in a worker process): two spawned processes give the numbers one process gives, in spec order."""
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    one = run_all(_specs(4), tmp_path / "one", FanoutOptions(jobs=1, progress=False))
    two = run_all(_specs(4), tmp_path / "two", FanoutOptions(jobs=2, progress=False))
    assert _results(one) == _results(two)
    assert [m["x"] for m in two] == [0, 1, 2, 3] and {m["torch_threads"] for m in two} == {1}
    assert {m["omp_threads"] for m in two} == {"1"} and os.environ.get("OMP_NUM_THREADS") is None
    assert len({m["numpy"] for m in one}) == 4  # each run has its own seed


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed (pip install 'olfc[ray]')")
def test_the_ray_backend_gives_the_numbers_one_process_gives(tmp_path):
    """Two Ray tasks on a local Ray instance: the same numbers, seeds and thread settings as one process."""
    one = run_all(_specs(2), tmp_path / "one", FanoutOptions(progress=False))
    two = run_all(_specs(2), tmp_path / "ray", FanoutOptions(jobs=2, backend="ray", progress=False))
    assert _results(one) == _results(two) and {m["omp_threads"] for m in two} == {"1"}


def test_a_run_starts_only_once_the_runs_it_comes_after_have_finished(tmp_path):
    """On two processes run1 waits for the slow run0 while run2 takes the free process; a run may name only runs
    listed before it."""
    specs = [
        RunSpec("run0", draw, {"x": 0, "slow": 1.0}),
        RunSpec("run1", draw, {"x": 1, "needs": "run0"}, after=("run0",)),
        RunSpec("run2", draw, {"x": 2}),
    ]
    metrics = run_all(specs, tmp_path / "out", FanoutOptions(jobs=2, progress=False))
    assert [m["x"] for m in metrics] == [0, 1, 2]
    assert _calls(tmp_path / "out").index("run2") < _calls(tmp_path / "out").index("run1")
    with pytest.raises(FanoutError, match=r"run1 comes after runs not listed before it: \['run2'\]"):
        run_all([specs[0], RunSpec("run1", draw, {"x": 1}, after=("run2",)), specs[2]], tmp_path / "bad")


def test_a_failed_run_is_named_recorded_and_run_again(tmp_path):
    out = tmp_path / "out"
    specs = [*_specs(2), RunSpec("bad", draw, {"x": 7, "fail": True})]
    with pytest.raises(RunFailedError, match=r"ValueError: bad value 7 \(run bad\)"):
        run_all(specs, out, FanoutOptions(progress=False))
    failed = json.loads((out / "bad" / "metrics.json").read_text())
    assert failed["status"] == "failed" and "Traceback" in failed["traceback"]
    done, missing, _ = collect(specs, out)
    assert set(done) == {"run0", "run1"} and missing == ["bad"]
    fixed = [*_specs(2), RunSpec("bad", draw, {"x": 7})]
    run_all(fixed, out, FanoutOptions(progress=False))
    assert _calls(out) == ["run0", "run1", "bad"]


def test_a_killed_worker_loses_no_finished_run(tmp_path):
    """A worker process that dies ends the fan-out with a `FanoutError`; the run finished before is kept and
    not run again."""
    out = tmp_path / "out"
    specs = [RunSpec("run0", draw, {"x": 0}), RunSpec("run1", draw, {"x": 1, "die_after": "run0"})]
    with pytest.raises(FanoutError, match="worker process died"):
        run_all(specs, out, FanoutOptions(jobs=2, progress=False))
    assert set(collect(specs, out)[0]) == {"run0"}
    specs[1] = RunSpec("run1", draw, {"x": 1})
    run_all(specs, out, FanoutOptions(jobs=2, progress=False))
    assert _calls(out) == ["run0", "run1"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"jobs": -1}, "--jobs"), ({"backend": "slurm"}, "--backend"), ({"address": "auto"}, "--address needs")],
)
def test_bad_options_are_named(kwargs, message):
    with pytest.raises(FanoutError, match=message):
        FanoutOptions(**kwargs)


def test_run_names_must_be_unique(tmp_path):
    with pytest.raises(FanoutError, match="unique"):
        run_all([RunSpec("a", draw, {"x": 1}), RunSpec("a", draw, {"x": 2})], tmp_path)


def test_the_plan_is_read_back_only_by_its_tool(tmp_path):
    write_plan(tmp_path, "stamp-sweep", {"out": Path("x"), "seeds": (1, 2)})
    assert read_plan(tmp_path, "stamp-sweep") == {"out": "x", "seeds": [1, 2]}
    with pytest.raises(FanoutError, match="not olfc-experiment benchmark"):
        read_plan(tmp_path, "olfc-experiment benchmark")
    with pytest.raises(FanoutError, match=r"no readable fanout\.json"):
        read_plan(tmp_path / "missing", "stamp-sweep")
