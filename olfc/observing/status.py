"""What a run is doing, for the observers: `RunStatus`, kept up to date by `ObservedController` and the tools.

The recorders read it after every tick to caption the video (label, phase, episode, trial, error) and to log
θ_ref, Δl and θ_est on their step. Controllers never read it: `ObservedController` wraps one transparently (every
attribute but `delta_length` and `reset` is the wrapped controller's, its answers are unchanged).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["ObservedController", "RunStatus", "StepRecord"]


@dataclass
class StepRecord:
    """One controller step as the observers see it: θ_ref [rad] (5,), the proposed Δl [m] (10,) and the θ the
    controller was handed [rad] (5,) (sensors or θ_est; None when unknown)."""

    theta_ref: np.ndarray
    delta_length: np.ndarray
    theta_in: np.ndarray | None


@dataclass
class RunStatus:
    """The run's present state for the captions (mutable; simulation side).

    label: what runs (an experiment's sweep, a controller's name, "before learning").
    phase: the routine's phase or the sweep's branch ("" when none).
    episode: episodes begun (counted by `ObservedController.reset`).
    trial: controller steps in this episode (None before the first).
    theta_ref: the posture the run aims at [rad] (5,), or None; the video shows ‖θ_ref − θ_true‖ [deg] from it.
    error_text: a caption that replaces the θ error (e.g. the stamp face's distance to x_place); "" = none.
    """

    label: str = ""
    phase: str = ""
    episode: int = 0
    trial: int | None = None
    theta_ref: np.ndarray | None = None
    error_text: str = ""

    @property
    def heading(self) -> str:
        """The heading "label | phase" (the phase left out when empty or the same as the label)."""
        phase = "" if self.phase == self.label else self.phase
        return " | ".join(t for t in (self.label, phase) if t)

    def caption(self, theta_true: np.ndarray | None) -> list[str]:
        """The overlay lines: label and phase, episode and trial, error."""
        lines = [self.heading]
        counts = []
        if self.episode:
            counts.append(f"episode {self.episode}")
        if self.trial is not None:
            counts.append(f"trial {self.trial}")
        lines.append(", ".join(counts))
        if self.error_text:
            lines.append(self.error_text)
        elif self.theta_ref is not None and theta_true is not None:
            err = float(np.rad2deg(np.linalg.norm(np.asarray(self.theta_ref) - theta_true)))
            lines.append(f"|theta_ref - theta| {err:.2f} deg")
        return [line for line in lines if line]


class ObservedController:
    """A feedback controller that tells `status` about its episodes and steps (and `on_step(StepRecord)`).

    `reset()` begins an episode (episode + 1, trial 0); `delta_length(state, θ_ref)` counts a trial, records
    θ_ref and passes the wrapped controller's Δl through unchanged.
    """

    def __init__(self, inner, status: RunStatus, on_step: Callable[[StepRecord], None] | None = None) -> None:
        object.__setattr__(self, "inner", inner)
        object.__setattr__(self, "status", status)
        object.__setattr__(self, "on_step", on_step)

    def __repr__(self) -> str:
        return f"ObservedController({self.inner!r})"

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def __setattr__(self, name: str, value) -> None:
        setattr(self.inner, name, value)

    def reset(self) -> None:
        self.status.episode += 1
        self.status.trial = 0
        if hasattr(self.inner, "reset"):
            self.inner.reset()

    def delta_length(self, state, theta_ref: np.ndarray) -> np.ndarray:
        delta = self.inner.delta_length(state, theta_ref)
        self.status.trial = (self.status.trial or 0) + 1
        self.status.theta_ref = np.array(theta_ref, dtype=float)
        if self.on_step is not None:
            theta = None if state.theta is None else np.array(state.theta, dtype=float)
            self.on_step(StepRecord(self.status.theta_ref, np.array(delta, dtype=float), theta))
        return delta
