"""The lift: the face off the paper without a sideways move, then feedback steps up to x_ref.

After the force press its force is ramped down to zero over the tensions at contact (`release_steps` tension-servo
steps; the rotation press goes back to the lengths at contact in one command). Then an upward face force is ramped
up to `lift_force_N` in at most `ramp_steps` steps, each followed by a frame, until the face is measured
`clear_height_m` above the paper: the face leaves the paper before anything moves it sideways (a plain command up
dragged it over the paper). Then controller steps toward the IK of x_place raised to the hover, then every
`step_m`, then x_ref. A missed touchdown is taken off the paper the same way (`lift_off`) and placed again from the
hover. Units m, N.
"""

from __future__ import annotations

import numpy as np

from stamp_task.press import press_tensions
from stamp_task.routine.context import RunContext
from stamp_task.routine.sensing import Measurement

__all__ = ["lift", "lift_off", "release"]

_FROZEN = Measurement(None, "lift (feedback frozen)", None)


def _face_force(run: RunContext, base: np.ndarray, fz: float) -> bool:
    """Servo to the tensions that add a vertical face force `fz` [N] (+ up) to `base` [N] at the contact θ."""
    c = run.config.press
    theta = run.theta_contact if run.theta_contact is not None else run.m.theta
    plan = press_tensions(run.geo, run.ik, theta, base, np.array([0.0, 0.0, fz]), max_tension=c.max_tension_N)
    return run.servo_tensions(plan.tension)


def release(run: RunContext) -> None:
    """Take the press off (see the module doc)."""
    c = run.config
    stopped = False
    if c.press.mode == "force" and c.lift.release_steps > 0:
        for fz in -c.press.force_N * np.linspace(1.0, 0.0, c.lift.release_steps + 1)[1:]:
            stopped = _face_force(run, run.tension_contact, float(fz))
            if stopped:
                break
    else:
        stopped = run.execute(run.lengths_contact - run.state.length_ref, free_space=False)
    run.recorder.record("lift", 0, True, "release the press", _FROZEN, run.targets.x_place, run.state, stopped)


def lift_off(run: RunContext, base: np.ndarray | None = None) -> None:
    """An upward face force ramped up over `base` tensions [N] (default: the present ones) until vision sees the
    face clear of the paper (see the module doc); ends with a fresh measurement."""
    c = run.config.lift
    if run.theta_contact is None:
        run.theta_contact = run.m.theta
    base = run.state.tension.copy() if base is None else base
    stopped = False
    for fz in c.lift_force_N * np.linspace(0.0, 1.0, c.ramp_steps + 1)[1:]:
        stopped = _face_force(run, base, float(fz))
        run.measure()
        height = run.face_height()
        if stopped or (height is not None and height >= c.clear_height_m):
            break
    reason = f"lift off: up to {c.lift_force_N:.0f} N up"
    run.recorder.record("lift", 1, True, reason, run.m, run.targets.x_place, run.state, stopped)


def lift(run: RunContext) -> None:
    """Release, lift off, then controller steps up to x_ref (see the module doc)."""
    release(run)
    if run.config.lift.lift_force_N > 0:
        lift_off(run, base=run.tension_contact if run.config.press.mode == "force" else None)
    else:
        run.measure()
    top = float(run.targets.x_ref[2] - run.surface_z)
    step = run.config.lift.step_m
    levels = [run.config.descent.hover_height_m, *np.arange(step, top, step), top]
    for k, h in enumerate(sorted({round(float(v), 6) for v in levels if v <= top})):
        x_level = run.place_at(h)
        run.sense("lift", k + 2, x_level)
        height = run.face_height()
        if height is not None and h < height and h < top:  # already above this level
            continue
        run.outer(x_level, horizontal=True)
        stopped = run.controller_step(x_level)
        run.recorder.record("lift", k + 2, True, f"up to {h * 1e3:.0f} mm", run.m, x_level, run.state, stopped)
