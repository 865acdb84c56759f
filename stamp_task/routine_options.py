"""`--routine.<field> VALUE` options of the stamp CLIs, generated from `RoutineConfig`.

Every field of `stamp_task.routine.RoutineConfig` (SI units, as its docstring says) becomes an option
`--routine.<field-with-dashes>`; values are read as text and converted to the field's type here, so
a bad value is one line naming the option (`OlfcError`, exit code 2), never an argparse usage dump.
Booleans read true/false/1/0/yes/no; an optional number reads `none` as None.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

from olfc.errors import OlfcError
from stamp_task.routine import RoutineConfig

__all__ = ["add_routine_options", "apply_routine_overrides", "routine_overrides"]

_PREFIX = "routine."
_TRUE, _FALSE = {"true", "1", "yes", "on"}, {"false", "0", "no", "off"}


def _flag(name: str) -> str:
    return "--" + _PREFIX + name.replace("_", "-")


def add_routine_options(parser: argparse.ArgumentParser) -> None:
    """One `--routine.<field>` option per `RoutineConfig` field (default: the field's default)."""
    group = parser.add_argument_group("routine settings (SI units; see stamp_task.routine.RoutineConfig)")
    for f in dataclasses.fields(RoutineConfig):
        group.add_argument(
            _flag(f.name), dest=_PREFIX + f.name, default=None, metavar="V", help=f"(default: {f.default!r})"
        )


def _convert(name: str, text: str, default):
    flag = _flag(name)
    if isinstance(default, bool):
        low = text.strip().lower()
        if low in _TRUE | _FALSE:
            return low in _TRUE
        raise OlfcError(f"{flag} must be true or false, got {text!r}")
    if isinstance(default, str):
        return text
    if default is None and text.strip().lower() == "none":
        return None
    try:
        value = int(text) if isinstance(default, int) else float(text)
    except ValueError as exc:
        kind = "an integer" if isinstance(default, int) else "a number"
        raise OlfcError(f"{flag} must be {kind}, got {text!r}") from exc
    if not math.isfinite(value):
        raise OlfcError(f"{flag} must be finite, got {text!r}")
    return value


def routine_overrides(args: argparse.Namespace) -> tuple[tuple[str, object], ...]:
    """The `--routine.*` values given on the command line, converted: ((field, value), ...)."""
    out = []
    for f in dataclasses.fields(RoutineConfig):
        text = getattr(args, _PREFIX + f.name, None)
        if text is not None:
            out.append((f.name, _convert(f.name, text, f.default)))
    return tuple(out)


def apply_routine_overrides(config: RoutineConfig, overrides) -> RoutineConfig:
    """`config` with `overrides` ((field, value), ...) applied and validated (`OlfcError` naming the field)."""
    names = {f.name for f in dataclasses.fields(RoutineConfig)}
    unknown = [k for k, _ in overrides if k not in names]
    if unknown:
        raise OlfcError(f"unknown routine settings {unknown}; see `stamp-task --help`")
    try:
        return dataclasses.replace(config, **dict(overrides))
    except OlfcError as exc:
        raise OlfcError(f"--routine settings: {exc}") from exc
