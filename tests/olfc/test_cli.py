import pytest

from olfc.experiments.cli import main


def test_help_lists_experiments(capsys):
    """`olfc-experiment --help` exits 0 and names the hysteresis experiment."""
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    assert "hysteresis" in capsys.readouterr().out


def test_bad_config_is_a_clear_error(tmp_path, capsys):
    """An invalid option value ends with exit code 2 and a one-line error, no traceback."""
    assert main(["hysteresis", "--cycles", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "cycles must be >= 2" in err and "Traceback" not in err


def test_negative_seed_is_bad_input(tmp_path, capsys):
    assert main(["hysteresis", "--seed", "-1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--seed must be an integer >= 0, got -1" in err and "Traceback" not in err


def test_non_finite_option_is_bad_input(tmp_path, capsys):
    assert main(["structures", "--dither-deg", "nan", "--out", str(tmp_path)]) == 2
    assert "--dither-deg must be" in capsys.readouterr().err


def _never_run(*args, **kwargs):
    raise AssertionError("the experiment ran although its output folder is unusable")


@pytest.mark.parametrize("which", ["out_file", "out_under_file", "cache_under_file"])
def test_unusable_output_or_cache_folder_is_refused_before_any_work(tmp_path, capsys, monkeypatch, which):
    from olfc.experiments import cli

    config_cls, _, desc = cli.EXPERIMENTS["hysteresis"]
    monkeypatch.setitem(cli.EXPERIMENTS, "hysteresis", (config_cls, _never_run, desc))
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    out, cache = tmp_path / "out", tmp_path / "cache"
    if which == "out_file":
        out = blocker
    elif which == "out_under_file":
        out = blocker / "out"
    else:
        cache = blocker / "cache"
    assert main(["hysteresis", "--out", str(out), "--cache-dir", str(cache)]) == 2
    err = capsys.readouterr().err
    flag = "--cache-dir" if which == "cache_under_file" else "--out"
    assert f"error: {flag} " in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_failed_run_exits_1_with_the_reason_on_stderr_and_in_metrics(tmp_path, capsys, monkeypatch):
    import json

    from olfc.errors import OlfcError
    from olfc.experiments import cli

    def failing(config, out_dir, progress=True):
        raise OlfcError("the body stopped responding")

    config_cls, _, desc = cli.EXPERIMENTS["hysteresis"]
    monkeypatch.setitem(cli.EXPERIMENTS, "hysteresis", (config_cls, failing, desc))
    assert main(["hysteresis", "--out", str(tmp_path / "out"), "--cache-dir", str(tmp_path / "c")]) == 1
    assert "failed: the body stopped responding" in capsys.readouterr().err
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["status"] == "failed" and metrics["status_reason"] == "the body stopped responding"


def test_a_completed_run_records_status_done(tmp_path, monkeypatch):
    import json

    from olfc.experiments import cli
    from olfc.experiments.report import write_metrics

    def quick(config, out_dir, progress=True):
        write_metrics(out_dir, {"experiment": "hysteresis", "value": 1.5})
        return {"value": 1.5}

    config_cls, _, desc = cli.EXPERIMENTS["hysteresis"]
    monkeypatch.setitem(cli.EXPERIMENTS, "hysteresis", (config_cls, quick, desc))
    assert main(["hysteresis", "--out", str(tmp_path / "out"), "--cache-dir", str(tmp_path / "c")]) == 0
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert "packages" in metrics.pop("provenance")
    assert metrics == {"experiment": "hysteresis", "value": 1.5, "status": "done", "status_reason": ""}
