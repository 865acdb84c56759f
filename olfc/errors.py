"""Exception hierarchy of the `olfc` package.

Every error a user can provoke with bad input is an `OlfcError`; messages name the bad value,
the expected form and, where there are any, the valid choices.
"""

from __future__ import annotations

__all__ = [
    "BodyHealthError",
    "ConfigError",
    "InvalidCommandError",
    "InvalidInputError",
    "InvalidTargetError",
    "OlfcError",
    "TensionLimitError",
]


class OlfcError(Exception):
    """Root of every error raised on purpose by `olfc`.

    Its text is always one line (whitespace and line breaks of the message, e.g. of an array's repr,
    collapse to single spaces) of at most `MAX_MESSAGE_CHARS` characters, so a command-line tool can print
    it as its one-line error.
    """

    MAX_MESSAGE_CHARS = 600

    def __str__(self) -> str:
        text = " ".join(super().__str__().split())
        limit = self.MAX_MESSAGE_CHARS
        return text if len(text) <= limit else text[: limit - 3] + "..."


class ConfigError(OlfcError, ValueError):
    """A configuration value is outside its valid range."""


class InvalidCommandError(OlfcError, ValueError):
    """A body command was rejected before anything moved (NaN/inf, wrong shape, out of range)."""


class InvalidInputError(OlfcError, ValueError):
    """An argument has the wrong type or shape, or holds NaN/inf."""


class InvalidTargetError(ConfigError):
    """A target posture θ_ref is not a finite (n_joints,) vector inside the joint limits."""


class BodyHealthError(OlfcError):
    """The body stopped behaving like a healthy body (a muscle does not respond, a joint does not follow)."""


class TensionLimitError(OlfcError):
    """A muscle exceeded its hard tension limit; the body stopped and relaxed.

    Attributes:
        muscle: name of the first muscle over its limit.
        tension: its tension when the command was stopped [N].
        limit: the limit it exceeded [N].
        state: the body state after relaxing (a `BodyState`).
    """

    def __init__(self, muscle: str, tension: float, limit: float, state: object) -> None:
        super().__init__(
            f"muscle {muscle!r} reached {tension:.0f} N, above its limit of {limit:.0f} N: "
            "command stopped and the body relaxed to the last safe lengths"
        )
        self.muscle = muscle
        self.tension = tension
        self.limit = limit
        self.state = state
