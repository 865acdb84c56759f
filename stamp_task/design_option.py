"""`--design` of the stamp tools: the stamp scene (camera, desk, hand board, stamp) is built for the
default design, the 5-joint left arm, so every other design is refused with a one-line error (exit 2)."""

from __future__ import annotations

import argparse

from olfc.design import DEFAULT_DESIGN, Design, get_design
from olfc.errors import ConfigError, OlfcError

__all__ = ["add_design_option", "check_stamp_design"]


def add_design_option(parser: argparse.ArgumentParser) -> None:
    """Add `--design NAME` (default: the default design, the only one the stamp scene fits)."""
    parser.add_argument(
        "--design",
        default=DEFAULT_DESIGN,
        help=f"the arm's design (default {DEFAULT_DESIGN}; the stamp scene is built for it and takes no other)",
    )


def check_stamp_design(name: str) -> Design:
    """The default design if `name` names it; `ConfigError` for an unknown name or any other design."""
    try:
        design = get_design(name)
    except OlfcError as exc:
        raise ConfigError(f"--design: {exc}") from exc
    if design.name != DEFAULT_DESIGN:
        raise ConfigError(
            f"--design {name!r}: the stamp scene is built for the 5-joint {DEFAULT_DESIGN!r} arm; "
            f"only --design {DEFAULT_DESIGN} is supported"
        )
    return design
