"""`--routine.<phase>.<field> VALUE` options of the stamp CLIs, generated from `RoutineConfig`.

Every field of a phase section of `stamp_task.routine.RoutineConfig` (units in the field names) becomes an option
`--routine.<section>.<field-with-dashes>` (a top-level field: `--routine.<field>`); values are read as text and
converted to the field's type here, so a bad value is one line naming the option (`OlfcError`, exit code 2),
never an argparse usage dump. Booleans read true/false/1/0/yes/no; an optional number reads `none` as None.
Overrides are kept as ((dotted name, value), ...), e.g. (("touchdown.tolerance_m", 0.002),).
"""

from __future__ import annotations

import argparse
import dataclasses
import math

from olfc.errors import OlfcError
from stamp_task.routine import RoutineConfig

__all__ = ["add_routine_options", "apply_routine_overrides", "routine_fields", "routine_overrides"]

_PREFIX = "routine."
_TRUE, _FALSE = {"true", "1", "yes", "on"}, {"false", "0", "no", "off"}


def routine_fields() -> list[tuple[str, object]]:
    """(dotted name, default) of every leaf setting of `RoutineConfig`."""
    out = []
    for f in dataclasses.fields(RoutineConfig):
        default = f.default_factory() if f.default is dataclasses.MISSING else f.default
        if dataclasses.is_dataclass(default):
            out += [(f"{f.name}.{g.name}", getattr(default, g.name)) for g in dataclasses.fields(default)]
        else:
            out.append((f.name, default))
    return out


def _flag(name: str) -> str:
    return "--" + _PREFIX + name.replace("_", "-")


def add_routine_options(parser: argparse.ArgumentParser) -> None:
    """One `--routine.<section>.<field>` option per setting (default: the field's default)."""
    group = parser.add_argument_group("routine settings (units in the names; see stamp_task.routine.config)")
    for name, default in routine_fields():
        group.add_argument(_flag(name), dest=_PREFIX + name, default=None, metavar="V", help=f"(default: {default!r})")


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
    """The `--routine.*` values given on the command line, converted: ((dotted name, value), ...)."""
    out = []
    for name, default in routine_fields():
        text = getattr(args, _PREFIX + name, None)
        if text is not None:
            out.append((name, _convert(name, text, default)))
    return tuple(out)


def apply_routine_overrides(config: RoutineConfig, overrides) -> RoutineConfig:
    """`config` with `overrides` ((dotted name, value), ...) applied and validated (`OlfcError` naming the field)."""
    names = {n for n, _ in routine_fields()}
    unknown = [k for k, _ in overrides if k not in names]
    if unknown:
        raise OlfcError(f"unknown routine settings {unknown}; see `stamp-task --help`")
    top: dict[str, object] = {}
    sections: dict[str, dict[str, object]] = {}
    for name, value in overrides:
        section, _, field = name.rpartition(".")
        if section:
            sections.setdefault(section, {})[field] = value
        else:
            top[field] = value
    try:
        for section, values in sections.items():
            top[section] = dataclasses.replace(getattr(config, section), **values)
        return dataclasses.replace(config, **top)
    except OlfcError as exc:
        raise OlfcError(f"--routine settings: {exc}") from exc
