"""`--routine.<field>` options: one per RoutineConfig field, converted to the field's type, bad values one line."""

import argparse
import dataclasses

import pytest

from olfc.errors import OlfcError
from stamp_task.cli import TaskConfig, task_main
from stamp_task.routine import RoutineConfig
from stamp_task.routine_options import add_routine_options, apply_routine_overrides, routine_overrides


def _parse(argv):
    p = argparse.ArgumentParser()
    add_routine_options(p)
    return routine_overrides(p.parse_args(argv))


def test_every_routine_field_is_an_option_that_round_trips():
    """Each field given as text (its default, written the CLI way) comes back as the same value."""
    for f in dataclasses.fields(RoutineConfig):
        if isinstance(f.default, bool):
            text = "true" if f.default else "false"
        else:
            text = "none" if f.default is None else str(f.default)
        ((name, value),) = _parse([f"--routine.{f.name.replace('_', '-')}", text])
        assert name == f.name and value == f.default
        assert getattr(apply_routine_overrides(RoutineConfig(), ((name, value),)), f.name) == f.default


def test_an_override_reaches_the_routine_config():
    overrides = _parse(["--routine.touchdown-retries", "0", "--routine.fine-placement", "false"])
    cfg = apply_routine_overrides(RoutineConfig(), overrides)
    assert cfg.touchdown_retries == 0 and cfg.fine_placement is False
    assert TaskConfig(routine=overrides).routine == overrides


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--routine.touchdown-retries", "abc"], "--routine.touchdown-retries must be an integer"),
        (["--routine.fine-placement", "maybe"], "--routine.fine-placement must be true or false"),
        (["--routine.c-length", "nan"], "--routine.c-length must be finite"),
        (["--routine.c-length", "-0.1"], "c_length must be a finite number >= 0"),
        (["--routine.press-mode", "hammer"], "press_mode must be 'force' or 'offset'"),
    ],
)
def test_bad_values_are_one_line_errors_with_exit_code_2(argv, message, tmp_path, capsys):
    assert task_main(["--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_unknown_settings_are_errors():
    with pytest.raises(OlfcError, match="unknown routine settings"):
        apply_routine_overrides(RoutineConfig(), (("warp_speed", 1.0),))
