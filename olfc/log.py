"""Logging of the library and its tools: one `olfc` logger tree, one handler set up by each command-line tool.

Library modules log through `logging.getLogger(__name__)` (every name under `olfc`, `stamp_task`, `calibration`)
and never configure handlers. A tool calls `configure_logging(verbosity)` once from its `-v/--verbose` and
`-q/--quiet` options (`add_verbosity_options`): the messages go to stderr as plain lines (`%(message)s`, the
text the tools printed before), at WARNING and up with `-q`, INFO and up by default, DEBUG and up with `-v`.
The final summary line of every tool is not a log message: it stays on stdout.
"""

from __future__ import annotations

import argparse
import logging
import sys

__all__ = [
    "LOGGER_NAMES",
    "StderrHandler",
    "add_verbosity_options",
    "apply_verbosity",
    "configure_logging",
    "level_for",
    "verbosity",
]

#: The package loggers a tool configures.
LOGGER_NAMES = ("olfc", "stamp_task", "calibration")


class StderrHandler(logging.StreamHandler):
    """A stream handler that writes to the `sys.stderr` of the moment (so a replaced stderr, e.g. a test's
    captured one, receives the messages), one plain line per record."""

    def __init__(self) -> None:
        super().__init__(sys.stderr)
        self.setFormatter(logging.Formatter("%(message)s"))

    @property
    def stream(self):  # type: ignore[override]
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:  # the base class assigns it; the property always answers sys.stderr
        pass


def level_for(verbosity: int) -> int:
    """Logging level of a verbosity: < 0 (`-q`) WARNING, 0 INFO, > 0 (`-v`) DEBUG."""
    if verbosity < 0:
        return logging.WARNING
    return logging.INFO if verbosity == 0 else logging.DEBUG


def configure_logging(verbosity: int = 0) -> None:
    """Give each package logger (`LOGGER_NAMES`) one `StderrHandler` at `level_for(verbosity)`; repeated calls
    replace the handler (each tool's `main` calls it once, tests call mains many times)."""
    level = level_for(verbosity)
    for name in LOGGER_NAMES:
        logger = logging.getLogger(name)
        for handler in [h for h in logger.handlers if isinstance(h, StderrHandler)]:
            logger.removeHandler(handler)
        handler = StderrHandler()
        handler.setLevel(level)
        logger.addHandler(handler)
        logger.setLevel(level)
        logger.propagate = False


def add_verbosity_options(parser: argparse.ArgumentParser) -> None:
    """`-v/--verbose` (debug messages too) and `-q/--quiet` (warnings and errors only); read them back with
    `verbosity(args)`."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("-v", "--verbose", action="store_true", help="also print debug messages on stderr")
    group.add_argument(
        "-q", "--quiet", action="store_true", help="print only warnings and errors on stderr, no progress bars"
    )


def verbosity(args: argparse.Namespace) -> int:
    """-1 with `--quiet`, 1 with `--verbose`, else 0 (from `add_verbosity_options`)."""
    return -1 if getattr(args, "quiet", False) else int(bool(getattr(args, "verbose", False)))


def apply_verbosity(args: argparse.Namespace) -> int:
    """`configure_logging` from the parsed `-q` / `-v`; `-q` also hides the progress bars (sets
    `args.no_progress` where the tool has it). Returns the verbosity."""
    level = verbosity(args)
    configure_logging(level)
    if level < 0 and hasattr(args, "no_progress"):
        args.no_progress = True
    return level
