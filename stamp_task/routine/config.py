"""Settings of the stamp routine, nested by phase; units in the field names (m, rad, deg, N, N·m, s)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from olfc.errors import OlfcError

__all__ = [
    "ApproachConfig",
    "DescentConfig",
    "GuardConfig",
    "LiftConfig",
    "OuterLoopConfig",
    "PressConfig",
    "RoutineConfig",
    "TouchdownConfig",
    "VisionHoldConfig",
]

PRESS_MODES = ("force", "rotation")


def _check_numbers(obj) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if number and not (np.isfinite(value) and value >= 0):
            raise OlfcError(f"{type(obj).__name__}.{f.name} must be a finite number >= 0, got {value}")


@dataclass(frozen=True)
class ApproachConfig:
    """Feedback from the last waypoint to x_ref: at most `max_steps` controller steps, done once the vision-measured
    face is within `tolerance_m` of x_ref."""

    max_steps: int = 8
    tolerance_m: float = 0.005

    def __post_init__(self) -> None:
        _check_numbers(self)
        if self.max_steps < 1:
            raise OlfcError(f"approach.max_steps must be >= 1, got {self.max_steps}")


@dataclass(frozen=True)
class OuterLoopConfig:
    """The task-space loop around the controller: it moves the IK target by `gain` times the vision-measured face
    error (and the commanded tilt against the measured axis tilt) once the joints are within `joint_gate_rad` of
    θ_ref; the total shift stays within `max_shift_m`, the tilt within `max_tilt_deg`."""

    gain: float = 0.5
    max_shift_m: float = 0.03
    joint_gate_rad: float = float(np.deg2rad(3.0))
    max_tilt_deg: float = 5.0

    def __post_init__(self) -> None:
        _check_numbers(self)


@dataclass(frozen=True)
class DescentConfig:
    """Levels from x_ref down to the hover above x_place: every `step_m`, at most `level_max_steps` controller steps
    per level (the next level once the horizontal face error is within `level_tolerance_m`); the hover at
    `hover_height_m` above the paper, where up to `hover_max_steps` steps bring the face within `hover_tolerance_m`
    (horizontal) of x_place; `max_steps`: valid frames of the descent and touchdown together."""

    step_m: float = 0.01
    level_tolerance_m: float = 0.004
    level_max_steps: int = 1
    hover_height_m: float = 0.004
    hover_tolerance_m: float = 0.0012
    hover_max_steps: int = 6
    max_steps: int = 30

    def __post_init__(self) -> None:
        _check_numbers(self)
        if not self.step_m > 0 or not self.hover_height_m > 0 or min(self.level_max_steps, self.max_steps) < 1:
            raise OlfcError("descent needs step_m > 0, hover_height_m > 0, level_max_steps and max_steps >= 1")


@dataclass(frozen=True)
class TouchdownConfig:
    """From the hover onto the paper: controller steps, each toward the IK of x_place `step_m` below the lower of the
    measured face height and the last aim (down to `max_depth_m` below the paper), until contact; a face more than
    `tolerance_m` off x_place before contact goes back to the hover. Contact (body sensing only): the measured face
    within `contact_margin_m` of the paper, a stall (a step that moved the face less than `stall_fraction` of its
    drop with the face within `stall_margin_m` of the paper) or a tension above `contact_tension_N`. A contact with
    the measured face farther than `tolerance_m` (horizontal) from x_place is a miss: lifted back to the hover and
    counted, at most `max_misses` times (then pressed where it is). With the descent's frame budget spent, the
    touchdown goes straight down for at most `final_steps` more steps."""

    step_m: float = 0.0015
    max_depth_m: float = 0.01
    tolerance_m: float = 0.002
    max_misses: int = 2
    contact_margin_m: float = 0.0015
    stall_fraction: float = 0.3
    stall_margin_m: float = 0.003
    contact_tension_N: float = 700.0
    final_steps: int = 6

    def __post_init__(self) -> None:
        _check_numbers(self)
        if not self.step_m > 0:
            raise OlfcError(f"touchdown.step_m must be > 0, got {self.step_m}")


@dataclass(frozen=True)
class PressConfig:
    """The press, feedback frozen. `mode`: "force" (tensions for a downward face force `force_N` with rocking
    moments ± `rock_moment_Nm`, each pose `servo_steps` tension-servo commands) or "rotation" (the paper's: the
    lengths at contact plus the design-model change to the IK `depth_m` below the paper with the arm's rotation
    changed by ± `rock_deg` about body x and y); `rock_cycles` rocking cycles; each press command takes
    `command_s`; `max_tension_N` caps the force press's tensions."""

    mode: str = "force"
    force_N: float = 20.0
    rock_moment_Nm: float = 0.15
    servo_steps: int = 2
    max_tension_N: float = 400.0
    depth_m: float = 0.01
    rock_deg: float = 3.0
    rock_cycles: int = 1
    command_s: float = 1.0

    def __post_init__(self) -> None:
        _check_numbers(self)
        if self.mode not in PRESS_MODES:
            raise OlfcError(f"press.mode must be one of {PRESS_MODES}, got {self.mode!r}")
        if self.servo_steps < 1 or not self.command_s > 0:
            raise OlfcError("press.servo_steps must be >= 1 and press.command_s > 0")


@dataclass(frozen=True)
class LiftConfig:
    """After the press: the press force ramped to zero in `release_steps` tension-servo commands, then an upward face
    force ramped to `lift_force_N` in at most `ramp_steps` commands until vision sees the face `clear_height_m`
    above the paper (the face leaves the paper before any sideways move), then controller steps up from the
    hover, then every `step_m`, to x_ref. A missed touchdown is lifted off the same way."""

    release_steps: int = 2
    lift_force_N: float = 30.0
    ramp_steps: int = 4
    clear_height_m: float = 0.0015
    step_m: float = 0.025

    def __post_init__(self) -> None:
        _check_numbers(self)


@dataclass(frozen=True)
class GuardConfig:
    """The safety guard and relief around every free-space command: length clip `c_length_m`, co-contraction relief
    of muscles above `relief_tension_N` by `relief_step_m`, optional slack take-up (`slack_tension_N`, None = off)."""

    c_length_m: float = 0.1
    relief_tension_N: float = 700.0
    relief_step_m: float = 0.003
    slack_tension_N: float | None = None
    slack_step_m: float = 0.002

    def __post_init__(self) -> None:
        _check_numbers(self)


@dataclass(frozen=True)
class VisionHoldConfig:
    """Frames without a valid estimate: at most `max_holds` in a row, then abort; after `recover_rejected` frames in
    a row whose board was seen but rejected (or `recover_hidden` not seen) the arm goes back to the last pose with
    a valid estimate."""

    max_holds: int = 10
    recover_rejected: int = 2
    recover_hidden: int = 5

    def __post_init__(self) -> None:
        _check_numbers(self)


@dataclass(frozen=True)
class RoutineConfig:
    """The routine's settings by phase; `command_s`: the ramp of every free-space length command [s], each then held
    until the body rests (2 s; the paper's 3 s took a third more body time on three measured scenes)."""

    approach: ApproachConfig = field(default_factory=ApproachConfig)
    outer: OuterLoopConfig = field(default_factory=OuterLoopConfig)
    descent: DescentConfig = field(default_factory=DescentConfig)
    touchdown: TouchdownConfig = field(default_factory=TouchdownConfig)
    press: PressConfig = field(default_factory=PressConfig)
    lift: LiftConfig = field(default_factory=LiftConfig)
    guard: GuardConfig = field(default_factory=GuardConfig)
    vision: VisionHoldConfig = field(default_factory=VisionHoldConfig)
    command_s: float = 2.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.command_s) and self.command_s > 0):
            raise OlfcError(f"command_s must be > 0 s, got {self.command_s}")
