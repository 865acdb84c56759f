"""The routine's record: one `StepRecord` per sensing step, the run's `RoutineResult`, and the observer protocol.

Ground truth (the simulated face position, contacts with the paper) is not the routine's: an optional
`RoutineObserver` handed in from outside (in simulation `stamp_task.sim_side.SimulationObserver`) is told the phase
changes and the press samples, and may supply the true face pose for the record. Errors [m], tilt [deg].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from stamp_task.metering import BodyUse
from stamp_task.routine.sensing import Measurement
from stamp_task.targets import StampIK

__all__ = ["Recorder", "RoutineObserver", "RoutineResult", "StepRecord"]


@runtime_checkable
class RoutineObserver(Protocol):
    """Told what the routine does (for measurements outside it, e.g. the simulation's imprint recorders)."""

    def phase(self, name: str) -> None:
        """A phase begins: "approach" (after the waypoints), "press", "lift", "done"."""

    def pressed(self) -> None:
        """A press command has come to rest (an imprint sample)."""

    def true_face(self) -> tuple[np.ndarray, float] | None:
        """Ground-truth face centre [m] (3,) (body frame) and stamp tilt [deg], or None when unknown."""


@dataclass
class StepRecord:
    """One routine step. Errors [m]: ‖x_target − x_cur‖ with x_cur from FK(θ_cur) (`error_fk`), from vision
    (`error_vision`) and from the observer's ground truth (`error_true`, NaN without one); `commanded` False = held
    (reason says why)."""

    phase: str
    index: int
    commanded: bool
    reason: str
    error_fk: float | None
    error_vision: float | None
    error_true: float
    height_true: float
    max_tension: float
    occluded: bool = False
    stopped: bool = False
    tilt_true_deg: float = float("nan")


@dataclass
class RoutineResult:
    """All steps, the approach error curves [m] per step, contact, misses, abort status, body use."""

    steps: list[StepRecord] = field(default_factory=list)
    approach_fk: list[float | None] = field(default_factory=list)
    approach_true: list[float] = field(default_factory=list)
    approach_vision: list[float | None] = field(default_factory=list)
    descent_true: list[float] = field(default_factory=list)
    contact_step: int | None = None
    contact_reason: str = ""
    aborted: bool = False
    abort_reason: str = ""
    holds: int = 0
    recoveries: int = 0
    touchdown_misses: int = 0
    touchdown_replacements: int = 0  #: touchdowns sent back to the hover before contact (drifted in the air)
    guard_stops: list[str] = field(default_factory=list)
    outer_correction: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tilt_correction: np.ndarray = field(default_factory=lambda: np.zeros(2))
    theta_ref: np.ndarray | None = None
    body_use: BodyUse = field(default_factory=lambda: BodyUse(0.0, 0))
    phases: list[str] = field(default_factory=list)  #: the phases in the order they ran


class Recorder:
    """Builds the step records of one run (FK and vision errors from the measurement, truth from the observer)."""

    def __init__(
        self,
        result: RoutineResult,
        ik: StampIK,
        observer: RoutineObserver | None,
        on_frame: Callable | None = None,
        progress: Callable | None = None,
    ) -> None:
        self.result, self.ik, self.observer = result, ik, observer
        self.on_frame, self.progress = on_frame, progress

    def record(self, phase, k, commanded, reason, m: Measurement, x_target, state, stopped=False) -> StepRecord:
        truth = None if self.observer is None else self.observer.true_face()
        x_true, tilt = (np.full(3, np.nan), float("nan")) if truth is None else truth
        e_fk = None if m.theta is None else float(np.linalg.norm(x_target - self.ik.face_pose(m.theta)[0]))
        e_vis = None if m.x_face is None else float(np.linalg.norm(x_target - m.x_face))
        rec = StepRecord(
            phase,
            k,
            commanded,
            reason,
            e_fk,
            e_vis,
            float(np.linalg.norm(x_target - x_true)),
            float(x_true[2]),
            float(state.tension.max()),
            m.occluded,
            stopped,
            float(tilt),
        )
        self.result.steps.append(rec)
        if phase == "approach" and not reason.startswith("hold"):  # one point per valid frame
            self.result.approach_fk.append(rec.error_fk)
            self.result.approach_true.append(rec.error_true)
            self.result.approach_vision.append(rec.error_vision)
        elif phase in ("descend", "touchdown"):
            self.result.descent_true.append(rec.error_true)
        if self.on_frame is not None:
            self.on_frame(phase, k, m)
        if self.progress is not None:
            self.progress(phase, k)
        return rec
