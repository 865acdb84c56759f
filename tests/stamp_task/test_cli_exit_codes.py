"""Exit codes of stamp-task / stamp-estimate: 0 done, 1 failed or aborted (reason on stderr and in metrics.json),
2 bad input found before any work. The runs themselves are replaced by stubs (a real run takes minutes)."""

import json

import pytest

import stamp_task.cli as cli
import stamp_task.estimate_cli as estimate_cli
import stamp_task.task_run as task_run

GOAL = {"center_error_mm": 2.0, "min_coverage": 0.5, "min_peak_force_N": 10.0, "max_smear_mm": 2.0}


def _imprint(center=1.0, coverage=1.0, peak=25.0, smear=0.3):
    return {
        "center_error_mm": center,
        "coverage": coverage,
        "peak_force_N": peak,
        "mean_force_N": 20.0,
        "smear_mm": smear,
        "goal": GOAL,
        "goal_met": center is not None and center <= 2.0 and coverage >= 0.5 and peak >= 10.0 and smear <= 2.0,
    }


def _stub_task(monkeypatch, aborted=False, reason="", calls=None, **imprint):
    calls = [] if calls is None else calls

    def fake(cfg, out_dir, calibration=None, viewer=False, progress=True, cache_dir=None, observe=None):
        calls.append({"progress": progress, "cache_dir": cache_dir})
        m = {
            "before": {"final_position_error_mm": 3.0},
            "after": {"final_position_error_mm": 2.0},
            "imprint": _imprint(**imprint),
            "aborted": aborted,
            "abort_reason": reason,
            "runtime_s": 1.0,
        }
        (out_dir / "metrics.json").write_text(json.dumps(m))
        return m

    monkeypatch.setattr(cli, "run_task", fake)
    monkeypatch.setattr(cli, "TASK_CACHE_DIR", None)


def _status(out):
    return json.loads((out / "metrics.json").read_text())


def test_aborted_routine_exits_1_with_the_reason(tmp_path, capsys, monkeypatch):
    _stub_task(monkeypatch, aborted=True, reason="hand board not seen for 5 frames", center=None, smear=None)
    assert cli.task_main(["--out", str(tmp_path), "--occlude-fraction", "1.0"]) == 1
    assert "failed: the routine aborted: hand board not seen for 5 frames" in capsys.readouterr().err
    m = _status(tmp_path)
    assert m["status"] == "aborted" and m["status_reason"] == "hand board not seen for 5 frames"


def test_missed_goal_is_said_on_stderr(tmp_path, capsys, monkeypatch):
    _stub_task(monkeypatch, center=14.0)
    assert cli.task_main(["--out", str(tmp_path), "--occlude-fraction", "0.7"]) == 0
    err = capsys.readouterr().err
    assert "goal missed: imprint centre 14.0 mm from x_place (goal <= 2.0 mm)" in err
    m = _status(tmp_path)
    assert m["status"] == "done" and m["goal_met"] is False and "14.0 mm" in m["status_reason"]


def test_met_goal_is_silent_and_done(tmp_path, capsys, monkeypatch):
    _stub_task(monkeypatch)
    assert cli.task_main(["--out", str(tmp_path)]) == 0
    assert capsys.readouterr().err == ""
    assert _status(tmp_path)["goal_met"] is True


@pytest.mark.parametrize(
    ("imprint", "words"),
    [
        ({"coverage": 0.2}, "coverage 20 %"),
        ({"peak": 3.0}, "peak force 3.0 N"),
        ({"smear": 5.0}, "smear 5.0 mm"),
        ({"center": None, "smear": None}, "no imprint"),
    ],
)
def test_goal_missed_names_each_failed_part(imprint, words):
    assert words in cli.goal_missed(_imprint(**imprint))
    assert cli.goal_missed(_imprint()) == ""


def test_a_run_that_fails_exits_1(tmp_path, capsys, monkeypatch):
    from olfc.errors import OlfcError

    def fail(*args, **kwargs):
        raise OlfcError("the desk marker (id 0) is not visible")

    monkeypatch.setattr(cli, "run_task", fail)
    monkeypatch.setattr(cli, "TASK_CACHE_DIR", None)
    assert cli.task_main(["--out", str(tmp_path)]) == 1
    assert "failed: the desk marker" in capsys.readouterr().err
    assert _status(tmp_path) == {"status": "failed", "status_reason": "the desk marker (id 0) is not visible"}


@pytest.mark.parametrize(
    "args",
    [
        ["--seed", "-1"],
        ["--body-seed", "-3"],
        ["--width", "0"],
        ["--marker-offset-mm", "nan"],
        ["--press-force", "inf"],
    ],
)
def test_bad_task_options_exit_2_before_any_work(tmp_path, capsys, monkeypatch, args):
    monkeypatch.setattr(cli, "run_task", lambda *a, **k: pytest.fail("ran with bad input"))
    assert cli.task_main(["--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("stamp-task: error: ") and len(err.strip().splitlines()) == 1


def test_unusable_out_or_calibration_exit_2_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "run_task", lambda *a, **k: pytest.fail("ran with bad input"))
    monkeypatch.setattr(estimate_cli, "run_estimation", lambda *a, **k: pytest.fail("ran with bad input"))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.task_main(["--out", str(blocker)]) == 2
    assert "--out" in capsys.readouterr().err
    bad = tmp_path / "cal.json"
    bad.write_bytes(b"\xff\xfe not json")
    assert estimate_cli.estimate_main(["--out", str(tmp_path / "o"), "--calibration", str(bad)]) == 2
    assert "not UTF-8" in capsys.readouterr().err


def test_estimate_with_no_valid_frame_exits_1(tmp_path, capsys, monkeypatch):
    def none_valid(cfg, out_dir, calibration=None, progress=True):
        m = {"commanded": 4, "postures": 4, "valid_fraction": 0.0}
        (out_dir / "metrics.json").write_text(json.dumps(m))
        return m

    monkeypatch.setattr(estimate_cli, "run_estimation", none_valid)
    assert estimate_cli.estimate_main(["--out", str(tmp_path), "--postures", "4"]) == 1
    assert "failed: no valid frame in 4 commanded postures" in capsys.readouterr().err
    assert _status(tmp_path)["status"] == "failed"


def test_calibrate_exit_codes(tmp_path, capsys, monkeypatch):
    import stamp_task.sim_calibration as cal_cli
    from olfc.errors import OlfcError

    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setattr(cal_cli, "run_calibration", lambda *a, **k: pytest.fail("ran with bad input"))
    assert cal_cli.main(["--out", str(blocker)]) == 2
    assert cal_cli.main(["--out", str(tmp_path / "o"), "--seed", "-1"]) == 2
    assert "--seed must be an integer >= 0" in capsys.readouterr().err

    def fail(config, out_dir, progress=True):
        raise OlfcError("the ChArUco board was seen in 3 views")

    monkeypatch.setattr(cal_cli, "run_calibration", fail)
    assert cal_cli.main(["--out", str(tmp_path / "o")]) == 1
    assert "failed: the ChArUco board was seen in 3 views" in capsys.readouterr().err
    assert _status(tmp_path / "o")["status"] == "failed"


def test_sweep_exit_codes(tmp_path, capsys, monkeypatch):
    from olfc.errors import OlfcError
    from stamp_task.sweep import sweep_main

    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert sweep_main(["--out", str(blocker / "sweep")]) == 2
    assert "--out" in capsys.readouterr().err

    def fail(*args, **kwargs):
        raise OlfcError("the desk marker (id 0) is not visible")

    def calibrate(config, out_dir, progress=True):
        (out_dir / "metrics.json").write_text('{"experiment": "stamp-calibrate"}')

    monkeypatch.setattr("stamp_task.sim_calibration.run_calibration", calibrate)
    monkeypatch.setattr(task_run, "run_task", fail)
    out = tmp_path / "sweep"
    (out / "calibration_body0").mkdir(parents=True)
    assert sweep_main(["--out", str(out), "--body-seeds", "0", "--marker-offsets-mm", "0"]) == 1
    assert "stamp-sweep: failed: the desk marker" in capsys.readouterr().err
    assert _status(out)["status"] == "failed"


def test_progress_and_cache_options_reach_the_run(tmp_path, monkeypatch):
    """`--no-progress` and `--cache-dir` (every tool takes them) reach the stamp task's run; the cache folder is
    checked (created) before any work."""
    calls: list[dict] = []
    _stub_task(monkeypatch, calls=calls, center=1.0)
    cache = tmp_path / "cache"
    assert cli.task_main(["--out", str(tmp_path / "out"), "--no-progress", "--cache-dir", str(cache)]) == 0
    assert calls == [{"progress": False, "cache_dir": cache}] and cache.is_dir()
