"""Logging of the tools: `-q` keeps warnings and errors, the default adds info, `-v` adds debug; messages go to the
stderr of the moment as plain lines; the summary stays on stdout."""

import logging

import pytest

from olfc.log import add_verbosity_options, configure_logging, level_for, verbosity


@pytest.fixture(autouse=True)
def _restore_logging():
    yield
    configure_logging(0)


def _emit_all(name: str = "olfc.some.module") -> None:
    log = logging.getLogger(name)
    log.debug("a debug line")
    log.info("an info line")
    log.warning("a warning line")
    log.error("an error line")


@pytest.mark.parametrize(
    ("flags", "shown"),
    [
        (["-q"], ["a warning line", "an error line"]),
        ([], ["an info line", "a warning line", "an error line"]),
        (["-v"], ["a debug line", "an info line", "a warning line", "an error line"]),
        (["--quiet"], ["a warning line", "an error line"]),
        (["--verbose"], ["a debug line", "an info line", "a warning line", "an error line"]),
    ],
)
def test_verbosity_flags_choose_what_reaches_stderr(capsys, flags, shown):
    import argparse

    p = argparse.ArgumentParser()
    add_verbosity_options(p)
    configure_logging(verbosity(p.parse_args(flags)))
    _emit_all()
    _emit_all("stamp_task.routine.sequencer")
    out, err = capsys.readouterr()
    assert out == "" and err.splitlines() == shown + shown


def test_quiet_and_verbose_exclude_each_other():
    import argparse

    p = argparse.ArgumentParser()
    add_verbosity_options(p)
    with pytest.raises(SystemExit):
        p.parse_args(["-q", "-v"])


def test_levels():
    assert (level_for(-1), level_for(0), level_for(1)) == (logging.WARNING, logging.INFO, logging.DEBUG)


def test_configuring_twice_keeps_one_handler(capsys):
    configure_logging(0)
    configure_logging(0)
    logging.getLogger("olfc").warning("once")
    assert capsys.readouterr().err == "once\n"


@pytest.mark.parametrize("flag", ["-q", "-v"])
def test_every_tool_takes_the_verbosity_flags(flag):
    """Each console tool parses -q and -v (they reach the parser before any work; --help exits 0)."""
    from olfc.experiments.cli import build_parser
    from stamp_task.sim_calibration import build_parser as calibrate_parser

    assert getattr(build_parser().parse_args(["hysteresis", flag]), "quiet" if flag == "-q" else "verbose")
    assert getattr(calibrate_parser().parse_args(["--out", "x", flag]), "quiet" if flag == "-q" else "verbose")


def test_quiet_experiment_hides_info_but_keeps_the_summary_on_stdout(tmp_path, capsys, monkeypatch):
    """`olfc-experiment NAME -q`: the run's info messages are not printed, its summary lines on stdout are."""
    from olfc.experiments import cli
    from olfc.experiments.report import write_metrics

    def quick(config, out_dir, progress=True):
        logging.getLogger("olfc.experiments.quick").info("working on it")
        write_metrics(out_dir, {"experiment": "hysteresis", "value": 1.5})
        return {"value": 1.5}

    config_cls, _, desc = cli.EXPERIMENTS["hysteresis"]
    monkeypatch.setitem(cli.EXPERIMENTS, "hysteresis", (config_cls, quick, desc))
    out = tmp_path / "out"
    assert cli.main(["hysteresis", "-q", "--out", str(out), "--cache-dir", str(tmp_path / "c")]) == 0
    captured = capsys.readouterr()
    assert "working on it" not in captured.err
    assert captured.out.splitlines()[-1] == f"wrote {out}/metrics.json and plots"
    assert cli.main(["hysteresis", "--out", str(out), "--cache-dir", str(tmp_path / "c")]) == 0
    assert "working on it" in capsys.readouterr().err


def test_quiet_also_hides_the_progress_bars():
    import argparse

    from olfc.log import apply_verbosity

    quiet = argparse.Namespace(quiet=True, verbose=False, no_progress=False)
    loud = argparse.Namespace(quiet=False, verbose=True, no_progress=False)
    assert (apply_verbosity(quiet), quiet.no_progress) == (-1, True)
    assert (apply_verbosity(loud), loud.no_progress) == (1, False)
