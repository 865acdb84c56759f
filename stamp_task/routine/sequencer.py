"""The stamp routine (paper Fig. 10) as an explicit state machine over its phases.

    WAYPOINTS → APPROACH → DESCENT → TOUCHDOWN → PRESS → LIFT → DONE
                               ↑          │ drifted in the air: DESCENT (hover)
                               └──────────┤ missed (in contact off x_place): LIFT_OFF → DESCENT (hover)

Every length command from x_ref down to the touchdown is a step of the feedback controller toward θ_ref from the
5-constraint IK of the current target (`RunContext.controller_step`); the outer loop moves the target, it does not
replace the controller. The press and the lift off the paper servo tensions with the feedback frozen. The routine
reaches the body only through the body interface (wrapped in a `MeteredBody` for the body clock and command count)
and the image only through the measurement source; ground truth is the business of an optional observer handed in
from outside (`RoutineObserver`). Frames: body (torso) frame; SI units.
"""

from __future__ import annotations

import enum
from collections.abc import Callable

import numpy as np

from olfc.control.dither import DitheredBody
from olfc.control.safety import SafetyGuard
from olfc.geometric import GeometricModel
from stamp_task.metering import MeteredBody
from stamp_task.routine import approach, descent, lift, press, touchdown
from stamp_task.routine.config import RoutineConfig
from stamp_task.routine.context import RoutineAbort, RunContext
from stamp_task.routine.records import Recorder, RoutineObserver, RoutineResult
from stamp_task.targets import StampIK, StampTargets

__all__ = ["Phase", "StampRoutine"]


class Phase(enum.Enum):
    WAYPOINTS = "waypoints"
    APPROACH = "approach"
    DESCENT = "descent"
    TOUCHDOWN = "touchdown"
    LIFT_OFF = "lift_off"  #: a missed touchdown taken off the paper
    PRESS = "press"
    LIFT = "lift"
    DONE = "done"


class StampRoutine:
    """Runs the stamp routine on `body`.

    Args:
        body: a `MusculoskeletalBody` (optionally a `DitheredBody`; plain commands in contact either way).
        geo: geometric model (waypoints, press).
        controller: feedback controller (`delta_length(state, θ_ref)`, `reset()`), e.g. the band-edge controller.
        source: measurement source (`VisionSource` or `JointSensorSource`).
        ik: 5-constraint stamp IK; targets: x_place / x_ref from the desk marker.
        config: the routine's settings.
        observer: optional `RoutineObserver` (simulation ground truth: imprint, stray contacts, true face).
        on_frame: optional callback(phase, index, measurement) (e.g. to save annotated frames).
        progress: optional callback(phase, index) for a progress display.
    """

    def __init__(
        self,
        body,
        geo: GeometricModel,
        controller,
        source,
        ik: StampIK,
        targets: StampTargets,
        config: RoutineConfig | None = None,
        observer: RoutineObserver | None = None,
        on_frame: Callable | None = None,
        progress: Callable | None = None,
    ) -> None:
        self.body = body if isinstance(body, MeteredBody) else MeteredBody(body)
        inner = self.body.body
        self.dither = inner if isinstance(inner, DitheredBody) else None
        self.geo, self.controller, self.source, self.ik, self.targets = geo, controller, source, ik, targets
        self.config = config or RoutineConfig()
        self.observer, self.on_frame, self.progress = observer, on_frame, progress
        g = self.config.guard
        self.guard = SafetyGuard(g.c_length_m, slack_tension_N=g.slack_tension_N, slack_step_m=g.slack_step_m)
        # Reachability of every target before anything moves (raises UnreachableTargetError).
        self.theta_ref = ik.solve(targets.x_ref, np.deg2rad(approach.WAYPOINTS_DEG[-1])).theta
        self.theta_place = ik.solve(targets.x_place, self.theta_ref).theta
        ik.solve(targets.x_place - np.array([0.0, 0.0, self.config.press.depth_m]), self.theta_place)

    def new_run(self) -> RunContext:
        """A fresh run state from the body's present state (what `run` starts from; the phase functions of
        `stamp_task.routine.approach` … `lift` take it)."""
        result = RoutineResult(theta_ref=self.theta_ref)
        recorder = Recorder(result, self.ik, self.observer, self.on_frame, self.progress)
        run = RunContext(
            self.body,
            self.geo,
            self.controller,
            self.source,
            self.ik,
            self.targets,
            self.config,
            self.guard,
            result,
            recorder,
            self.theta_ref.copy(),
            self.body.state(),
            self.dither,
        )
        top = float(self.targets.x_ref[2] - self.targets.x_place[2])
        run.level_m = top - self.config.descent.step_m  # the approach ends at x_ref: the first level below it
        return run

    def run(self, waypoints: bool = True) -> RoutineResult:
        """The whole routine; returns the record (never raises on tension stops or lost frames)."""
        run = self.new_run()
        result = run.result
        if hasattr(self.controller, "reset"):
            self.controller.reset()
        if self.dither is not None:  # the dither's length patterns from the Jacobian at the working posture
            self.dither.reset(theta_hint=self.theta_ref)
        start = self.body.mark()
        phase = Phase.WAYPOINTS if waypoints else Phase.APPROACH
        self._tell("approach")
        try:
            while phase is not Phase.DONE:
                result.phases.append(phase.value)
                phase = self._step(phase, run)
        except RoutineAbort as a:
            result.aborted, result.abort_reason = True, a.reason
            with run.plain_commands():  # relax: lengthen every muscle until no tension is high
                g = self.config.guard
                self.guard.relieve(self.body, run.state, g.relief_tension_N, g.relief_step_m)
        finally:
            self._tell("done")
            result.outer_correction, result.tilt_correction = run.shift.copy(), run.tilt.copy()
            result.body_use = self.body.since(start)
        return result

    def _step(self, phase: Phase, run: RunContext) -> Phase:
        """Run one phase; returns the next."""
        if phase is Phase.WAYPOINTS:
            approach.reach_waypoints(run)
            return Phase.APPROACH
        if phase is Phase.APPROACH:
            approach.approach(run)
            return Phase.DESCENT
        if phase is Phase.DESCENT:
            descent.descend(run)
            return Phase.TOUCHDOWN
        if phase is Phase.TOUCHDOWN:
            with run.plain_commands():
                outcome = touchdown.touch_down(run)
            if outcome is touchdown.Touchdown.REPLACE:
                run.level_m = self.config.descent.hover_height_m
                return Phase.DESCENT
            return Phase.PRESS if outcome is touchdown.Touchdown.PRESS else Phase.LIFT_OFF
        if phase is Phase.LIFT_OFF:
            with run.plain_commands():
                lift.lift_off(run)
            run.theta_contact = None
            run.level_m = self.config.descent.hover_height_m
            return Phase.DESCENT
        if phase is Phase.PRESS:
            self._tell("press")
            with run.plain_commands():
                press.press(run, self.observer)
            return Phase.LIFT
        if phase is Phase.LIFT:
            self._tell("lift")
            with run.plain_commands():
                lift.lift(run)
            return Phase.DONE
        raise ValueError(f"no phase {phase!r}")

    def _tell(self, phase: str) -> None:
        if self.observer is not None:
            self.observer.phase(phase)
