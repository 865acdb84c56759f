"""stamp-sweep's fan-out on a tiny sweep (one body, two desk offsets, no learning, 640 × 480): the per-run metrics
do not depend on --jobs, a rerun resumes, --merge rebuilds the summary without running."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from stamp_task import task_run
from stamp_task.sweep import sweep_main

TINY = ["--body-seeds", "0", "--marker-offsets-mm", "-15,0", "--no-learning", "--width", "640", "--height", "480"]
TINY += ["--routine.approach.max-steps=2", "--routine.descent.max-steps=2", "--routine.touchdown.final-steps=1"]
RUNS = ("body0_offset-15mm", "body0_offset+0mm")
#: Fields that say when, where and how fast a run ran, not what it computed.
VOLATILE = {"runtime_s", "provenance", "wall_s", "calibration_file", "fanout"}


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in VOLATILE}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _metrics(path: Path) -> dict:
    return _strip(json.loads(path.read_text()))


def _summary(out: Path) -> dict:
    m = _metrics(out / "metrics.json")
    m["config"].pop("out")
    return m


def _sweep(out: Path, cache: Path, *options: str) -> int:
    return sweep_main(["--out", str(out), "--cache-dir", str(cache), "--no-progress", *TINY, *options])


@pytest.fixture(scope="module")
def sequential(tmp_path_factory) -> Path:
    """The tiny sweep run one run after another (its calibration is reused by the other tests)."""
    out = tmp_path_factory.mktemp("sweep") / "sequential"
    assert _sweep(out, out.parent / "cache") == 0
    return out


def _with_calibration(sequential: Path, out: Path) -> Path:
    """`out` holding the sequential sweep's finished calibration (kept by the resume logic)."""
    shutil.copytree(sequential / "calibration_body0", out / "calibration_body0")
    return out


def _assert_same_runs(a: Path, b: Path) -> None:
    for name in ("calibration_body0", *RUNS):
        assert _metrics(a / name / "metrics.json") == _metrics(b / name / "metrics.json"), name
    assert _summary(a) == _summary(b)


def test_two_jobs_give_the_sequential_sweeps_metrics(sequential, tmp_path):
    out = _with_calibration(sequential, tmp_path / "jobs2")
    assert _sweep(out, sequential.parent / "cache", "--jobs", "2") == 0
    _assert_same_runs(sequential, out)
    assert json.loads((out / "metrics.json").read_text())["fanout"] == {"jobs": 2, "backend": "local"}


def test_an_interrupted_sweep_resumes_without_redoing_finished_runs(sequential, tmp_path, monkeypatch, capsys):
    """With one run's metrics.json gone (as after Ctrl-C in that run) only that run runs again; a run finished
    with other options (another config hash) runs again and is named. (The stamp task is replaced by a copy of
    the sequential run's metrics: which runs run is the point here.)"""
    out = tmp_path / "resumed"
    shutil.copytree(sequential, out)
    (out / RUNS[1] / "metrics.json").unlink()
    ran = []

    def run_task(config, run_dir, *args, **kwargs):
        ran.append(run_dir.name)
        shutil.copy(sequential / run_dir.name / "metrics.json", run_dir / "metrics.json")

    monkeypatch.setattr(task_run, "run_task", run_task)
    monkeypatch.setattr("stamp_task.sim_calibration.run_calibration", lambda *a, **k: pytest.fail("calibrated"))
    assert _sweep(out, sequential.parent / "cache") == 0
    assert ran == [RUNS[1]]
    assert "2 of 3 runs already finished" in capsys.readouterr().err  # the calibration and one run
    _assert_same_runs(sequential, out)
    stale = json.loads((out / RUNS[0] / "metrics.json").read_text()) | {"config_hash": "0" * 16}
    (out / RUNS[0] / "metrics.json").write_text(json.dumps(stale))
    assert _sweep(out, sequential.parent / "cache") == 0
    assert ran == [RUNS[1], RUNS[0]]
    assert f"config changed, running again: {RUNS[0]}" in capsys.readouterr().err


def test_merge_rebuilds_the_summary_without_running(sequential, tmp_path, monkeypatch, capsys):
    out = tmp_path / "merged"
    shutil.copytree(sequential, out)
    (out / "metrics.json").unlink()
    monkeypatch.setattr(task_run, "run_task", lambda *a, **k: pytest.fail("--merge ran a run"))
    monkeypatch.setattr("stamp_task.sim_calibration.run_calibration", lambda *a, **k: pytest.fail("calibrated"))
    assert sweep_main(["--merge", str(out), "--no-progress"]) == 0
    assert _summary(out) == _summary(sequential)
    shutil.rmtree(out / RUNS[0])
    assert sweep_main(["--merge", str(out), "--no-progress"]) == 0
    assert f"merging 1 of 2 runs; not finished: ['{RUNS[0]}']" in capsys.readouterr().err
    merged = json.loads((out / "metrics.json").read_text())
    assert merged["n_runs"] == 1 and merged["fanout"]["missing_runs"] == [RUNS[0]]
    assert sweep_main(["--merge", str(tmp_path / "nothing")]) == 2
    assert "no readable fanout.json" in capsys.readouterr().err
