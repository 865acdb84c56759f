"""A body wrapper that counts the commands it passes on; the body clock comes from `BodyState.time`.

`MeteredBody(body)` is itself a `MusculoskeletalBody`: every `command` call is forwarded and counted, and
`mark()` / `since(mark)` give the commands and the body seconds (the simulated clock of a simulated body, the
robot's own clock on a real one) spent between two points of a run. Attributes the wrapper lacks are forwarded
(e.g. the simulated arm's `tick_observers`, a `DitheredBody`'s dither settings).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from olfc.body import BodyState, BodyWrapper, MusculoskeletalBody

__all__ = ["BodyMark", "BodyUse", "MeteredBody"]


@dataclass(frozen=True)
class BodyMark:
    """A point of a run: the body clock [s] and the commands sent so far."""

    time_s: float
    commands: int


@dataclass(frozen=True)
class BodyUse:
    """What a stretch of a run cost the body: body seconds [s] and length commands passed on (feedback steps,
    relief, press servo steps; a dithered command counts once when the meter wraps the `DitheredBody`)."""

    body_time_s: float
    commands: int

    def to_metrics(self) -> dict:
        return {"body_time_s": self.body_time_s, "commands": self.commands}


class MeteredBody(BodyWrapper):
    """`body` with a command count (see the module doc)."""

    def __init__(self, body: MusculoskeletalBody) -> None:
        self.body = body
        self.commands = 0  #: commands passed on since construction

    def __repr__(self) -> str:
        return f"MeteredBody({self.body!r}, commands={self.commands})"

    # -------------------------------------------------------------------- body interface
    def command(self, length_ref: np.ndarray, duration: float = 3.0, settle: bool = True) -> BodyState:
        self.commands += 1
        return self.body.command(length_ref, duration, settle)

    # -------------------------------------------------------------------- metering
    def mark(self) -> BodyMark:
        """The body clock [s] and the command count now."""
        return BodyMark(float(self.body.state().time), self.commands)

    def since(self, mark: BodyMark) -> BodyUse:
        """Body seconds and commands since `mark`."""
        now = self.mark()
        return BodyUse(now.time_s - mark.time_s, now.commands - mark.commands)
