"""Small checks shared by the configs' `__post_init__`: each raises `ConfigError` naming the field and value."""

from __future__ import annotations

import math

from olfc.errors import ConfigError

__all__ = ["check_int", "check_number", "check_range_pair", "check_sizes"]


def check_number(owner: str, name: str, value, lo: float | None = None, hi: float | None = None, open_lo=False):
    """`value` a finite real number with lo ≤ value ≤ hi (lo < value with `open_lo`)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{owner}.{name} must be a finite number, got {value!r}")
    if lo is not None and (value <= lo if open_lo else value < lo):
        raise ConfigError(f"{owner}.{name} must be {'>' if open_lo else '>='} {lo}, got {value!r}")
    if hi is not None and value > hi:
        raise ConfigError(f"{owner}.{name} must be <= {hi}, got {value!r}")
    return value


def check_int(owner: str, name: str, value, lo: int = 0, hi: int | None = None) -> int:
    """`value` an integer with lo ≤ value ≤ hi."""
    if isinstance(value, bool) or not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ConfigError(f"{owner}.{name} must be an integer {allowed}, got {value!r}")
    return value


def check_range_pair(owner: str, name: str, value, lo: float | None = None) -> tuple[float, float]:
    """`value` a pair (low, high) of finite numbers with lo ≤ low ≤ high."""
    try:
        low, high = value
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{owner}.{name} must be a pair (low, high), got {value!r}") from exc
    check_number(owner, name, low, lo)
    check_number(owner, name, high, lo)
    if low > high:
        raise ConfigError(f"{owner}.{name} must have low <= high, got {value!r}")
    return low, high


def check_sizes(owner: str, name: str, value) -> tuple[int, ...]:
    """`value` a non-empty sequence of layer widths, each an integer in [1, 4096]."""
    try:
        widths = tuple(value)
    except TypeError as exc:
        raise ConfigError(f"{owner}.{name} must be a sequence of layer widths, got {value!r}") from exc
    if not widths or len(widths) > 16:
        raise ConfigError(f"{owner}.{name} must hold 1 to 16 layer widths, got {value!r}")
    for w in widths:
        check_int(owner, name, w, 1, 4096)
    return widths
