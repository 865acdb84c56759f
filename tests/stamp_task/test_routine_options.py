"""`--routine.<section>.<field>` options: one per RoutineConfig setting, converted to its type, bad values one line."""

import argparse

import pytest

from olfc.errors import OlfcError
from stamp_task.cli import task_main
from stamp_task.routine import RoutineConfig
from stamp_task.routine_options import add_routine_options, apply_routine_overrides, routine_fields, routine_overrides
from stamp_task.task_config import TaskConfig


def _parse(argv):
    p = argparse.ArgumentParser()
    add_routine_options(p)
    return routine_overrides(p.parse_args(argv))


def test_every_routine_field_is_an_option_that_round_trips():
    """Each field given as text (its default, written the CLI way) comes back as the same value."""
    fields = routine_fields()
    assert len(fields) > 40 and ("touchdown.tolerance_m", 0.002) in fields and ("command_s", 2.0) in fields
    for dotted, default in fields:
        if isinstance(default, bool):
            text = "true" if default else "false"
        else:
            text = "none" if default is None else str(default)
        ((name, value),) = _parse([f"--routine.{dotted.replace('_', '-')}", text])
        assert name == dotted and value == default
        cfg = apply_routine_overrides(RoutineConfig(), ((name, value),))
        section, _, field = dotted.rpartition(".")
        assert getattr(getattr(cfg, section) if section else cfg, field) == default


def test_an_override_reaches_the_routine_config():
    overrides = _parse(["--routine.touchdown.max-misses", "0", "--routine.press.mode", "rotation"])
    cfg = apply_routine_overrides(RoutineConfig(), overrides)
    assert cfg.touchdown.max_misses == 0 and cfg.press.mode == "rotation"
    assert cfg.descent == RoutineConfig().descent  # the other sections untouched
    assert TaskConfig(routine=overrides).routine == overrides


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--routine.touchdown.max-misses", "abc"], "--routine.touchdown.max-misses must be an integer"),
        (["--routine.guard.c-length-m", "nan"], "--routine.guard.c-length-m must be finite"),
        (["--routine.guard.c-length-m", "-0.1"], "c_length_m must be a finite number >= 0"),
        (["--routine.press.mode", "hammer"], "press.mode must be one of"),
    ],
)
def test_bad_values_are_one_line_errors_with_exit_code_2(argv, message, tmp_path, capsys):
    assert task_main(["--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_unknown_settings_are_errors():
    with pytest.raises(OlfcError, match="unknown routine settings"):
        apply_routine_overrides(RoutineConfig(), (("warp_speed", 1.0),))
