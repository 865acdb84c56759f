"""The state of one routine run and the actions every phase uses: sense, hold, guarded commands, controller steps.

`RunContext` holds what the phases share (the body state, the last measurement, the outer loop's target shift and
tilt, the level the descent aims at, the hold counters, the record) instead of locals threaded through one long
function. Every free-space length command is `controller_step`: θ_ref from the stamp IK of the current target
(moved by the outer loop), then one step of the feedback controller toward it. The press and lift servo tensions
(`servo_tensions`) with the feedback frozen. The body is reached only through the body interface.
"""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np

from olfc.body import BodyState
from olfc.control.safety import SafetyGuard
from olfc.geometric import GeometricModel
from stamp_task.metering import MeteredBody
from stamp_task.press import tension_length_delta
from stamp_task.routine.config import RoutineConfig
from stamp_task.routine.records import Recorder, RoutineResult
from stamp_task.routine.sensing import Measurement
from stamp_task.targets import StampIK, StampTargets

__all__ = ["RoutineAbort", "RunContext"]


class RoutineAbort(Exception):
    """Raised inside a phase to stop the run; the sequencer relaxes the arm and records `reason`."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclasses.dataclass
class RunContext:
    """One run of the routine (see the module doc). `shift` [m] (3,) and `tilt` [rad] (2,): the outer loop's IK
    target correction; `level_m`: the height above the paper the descent aims at."""

    body: MeteredBody
    geo: GeometricModel
    controller: object
    source: object
    ik: StampIK
    targets: StampTargets
    config: RoutineConfig
    guard: SafetyGuard
    result: RoutineResult
    recorder: Recorder
    theta_ref: np.ndarray
    state: BodyState
    dither: object | None = None
    m: Measurement = dataclasses.field(default_factory=lambda: Measurement(None, "not measured yet", None))
    shift: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    tilt: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    level_m: float = 0.0
    descent_steps: int = 0
    holds: int = 0
    stuck: tuple[int, int] = (0, 0)
    valid_lengths: np.ndarray | None = None
    theta_contact: np.ndarray | None = None
    tension_contact: np.ndarray | None = None
    lengths_contact: np.ndarray | None = None

    # ------------------------------------------------------------------ geometry
    @property
    def surface_z(self) -> float:
        return float(self.targets.x_place[2])

    def place_at(self, height_m: float) -> np.ndarray:
        """x_place raised by `height_m` [m] (negative: below the paper)."""
        return self.targets.x_place + np.array([0.0, 0.0, height_m])

    def face_height(self) -> float | None:
        """Vision-measured face height above the paper [m], or None."""
        return None if self.m.x_face is None else float(self.m.x_face[2] - self.surface_z)

    def horizontal_error(self, x_target: np.ndarray) -> float:
        """Horizontal distance [m] of the measured face from `x_target` (inf when not observed)."""
        return np.inf if self.m.x_face is None else float(np.linalg.norm((x_target - self.m.x_face)[:2]))

    def solve(self, x: np.ndarray, theta0: np.ndarray, tilt=None) -> np.ndarray:
        """IK of the corrected target; the untilted one when the tilted solution jumps (> 20 deg) or misses badly."""
        t = tuple(self.tilt if tilt is None else tilt)
        r = self.ik.solve(x + self.shift, theta0, tilt=t, check=False)
        if r.position_error > 0.005 or np.abs(r.theta - theta0).max() > np.deg2rad(20.0):
            r = self.ik.solve(x + self.shift, theta0, tilt=(0.0, 0.0), check=False)
        return r.theta

    # ------------------------------------------------------------------ sensing and holds
    def measure(self) -> Measurement:
        self.m = self.source.measure(self.state)
        return self.m

    def sense(self, phase: str, k: int, x_target: np.ndarray) -> None:
        """Measure until the frame gives a valid estimate (holds in between, see `hold`)."""
        while not self.m.valid:
            self.hold(phase, k, x_target)
        self.holds, self.stuck, self.valid_lengths = 0, (0, 0), self.state.length_ref.copy()

    def hold(self, phase: str, k: int, x_target: np.ndarray) -> None:
        """A frame without a valid estimate: record a hold (no feedback command) and re-measure. After more than
        `max_holds` in a row: `RoutineAbort`. A view that keeps failing at one pose (board seen but rejected
        `recover_rejected` times, or not seen `recover_hidden` times in a row) is a property of the pose: the arm
        goes back to the lengths of the last pose with a valid estimate (with none, every muscle lengthened by the
        relief step) before re-measuring."""
        c = self.config.vision
        self.holds += 1
        self.recorder.record(phase, k, False, f"hold: {self.m.reason}", self.m, x_target, self.state)
        if self.holds > c.max_holds:
            raise RoutineAbort(f"no valid estimate in {self.holds} consecutive frames ({self.m.reason})")
        self.result.holds += 1
        seen = self.m.x_face is not None
        self.stuck = (self.stuck[0] + int(seen), self.stuck[1] + int(not seen))
        if self.stuck[0] >= c.recover_rejected or self.stuck[1] >= c.recover_hidden:
            self.stuck = (0, 0)
            back = self.valid_lengths
            if back is None or np.allclose(back, self.state.length_ref, atol=1e-6):
                delta = np.full(len(self.state.length_ref), self.config.guard.relief_step_m)
            else:
                delta = back - self.state.length_ref
            self.execute(delta)
            self.result.recoveries += 1
        self.measure()

    # ------------------------------------------------------------------ commands
    def execute(self, delta: np.ndarray, free_space: bool = True, duration_s: float | None = None) -> bool:
        """Guarded command of Δl [m]; in free space with the guard's slack take-up and the co-contraction relief
        after it (the press has neither). Returns True when the tension limit stopped it."""
        g = self.config.guard
        duration = self.config.command_s if duration_s is None else duration_s
        out = self.guard.execute(self.body, self.state, delta, duration, slack_take_up=free_space)
        if out.stopped:
            self.result.guard_stops.append(out.stop_reason)
        self.state = out.state
        if free_space:
            self.state = self.guard.relieve(self.body, self.state, g.relief_tension_N, g.relief_step_m)
        return out.stopped

    def controller_step(self, x_target: np.ndarray) -> bool:
        """One step of the feedback controller from θ_cur (the last valid measurement) toward θ_ref = IK(x_target +
        shift, tilt); then a new measurement. Returns True when the guard stopped the command."""
        self.theta_ref = self.solve(x_target, self.theta_ref)
        s = dataclasses.replace(self.state, theta=self.m.theta)
        stopped = self.execute(self.controller.delta_length(s, self.theta_ref))
        self.measure()
        return stopped

    def servo_tensions(self, tension: np.ndarray) -> bool:
        """Up to `press.servo_steps` guarded commands (feedback frozen, `press.command_s` each) that take the measured
        tensions to `tension` [N] (10,) at fixed joint angles; True when the guard stopped one."""
        p = self.config.press
        for _ in range(p.servo_steps):
            delta = tension_length_delta(self.state.tension, tension)
            if self.execute(delta, free_space=False, duration_s=p.command_s):
                return True
        return False

    def plain_commands(self):
        """Context in which the body's dithered settling (if any) is off: in contact a dither slides the stamp."""
        if self.dither is None:
            return contextlib.nullcontext()
        return self.dither.plain_commands()

    # ------------------------------------------------------------------ outer loop
    def outer(self, x_target: np.ndarray, horizontal: bool) -> None:
        """Move the IK target by the vision-measured face error (and the tilt against the measured axis), once the
        joints are within `joint_gate_rad` of θ_ref."""
        c = self.config.outer
        m = self.m
        if m.x_face is None or m.theta is None or np.linalg.norm(self.theta_ref - m.theta) >= c.joint_gate_rad:
            return
        e = x_target - m.x_face
        if horizontal:
            e[2] = 0.0
        shift = self.shift + c.gain * e
        n = float(np.linalg.norm(shift))
        self.shift = shift if n <= c.max_shift_m else shift * (c.max_shift_m / n)
        if m.axis is not None:  # axis ≈ (ry, −rx, 1): command the opposite tilt
            tilt = self.tilt - c.gain * np.array([-m.axis[1], m.axis[0]])
            limit = np.deg2rad(c.max_tilt_deg)
            self.tilt = np.clip(tilt, -limit, limit)
