"""The press, feedback frozen, in one of two ways (`press.mode`).

"force" (`stamp_task.press`): tensions, not a pose. The tensions at contact plus those that make the face push down
with `force_N`, then the same with a moment of ± `rock_moment_Nm` about body x and y through the face centre
(rocking), then the force alone; each reached by `servo_steps` tension-servo commands at the joint angles estimated
at contact. In contact the arm cannot move, so a pose command's model error would become a sideways force.

"rotation" (the paper's press): the lengths at contact plus the design-model length change from the IK at the
contact height to the IK `depth_m` below the paper, with the arm's rotation at x_place changed by ± `rock_deg`
about body x and y in turn (`rock_cycles` times), then upright again.

The observer samples the imprint after every press command. Units m, rad, N, N·m.
"""

from __future__ import annotations

import numpy as np

from stamp_task.press import press_tensions
from stamp_task.routine.context import RunContext
from stamp_task.routine.sensing import Measurement

__all__ = ["force_press", "press", "rotation_press"]

_FROZEN = Measurement(None, "press (feedback frozen)", None)


def press(run: RunContext, observer) -> None:
    """The press of `run.config.press.mode`; the contact state (θ estimate, tensions, lengths) is kept in `run`."""
    run.theta_contact = run.m.theta if run.m.theta is not None else run.theta_ref
    run.tension_contact = run.state.tension.copy()
    run.lengths_contact = run.state.length_ref.copy()
    if run.config.press.mode == "force":
        force_press(run, observer)
    else:
        rotation_press(run, observer)


def force_press(run: RunContext, observer) -> None:
    """The force press (see the module doc)."""
    c = run.config.press
    force = np.array([0.0, 0.0, -c.force_N])
    mo = c.rock_moment_Nm
    rocks = [(mo, 0.0), (-mo, 0.0), (0.0, mo), (0.0, -mo)]
    moments = [(0.0, 0.0)] + [r for _ in range(c.rock_cycles) for r in rocks] + [(0.0, 0.0)]
    for k, (mx, my) in enumerate(moments):
        plan = press_tensions(
            run.geo,
            run.ik,
            run.theta_contact,
            run.tension_contact,
            force,
            np.array([mx, my, 0.0]),
            max_tension=c.max_tension_N,
        )
        stopped = run.servo_tensions(plan.tension)
        if observer is not None:
            observer.pressed()
        reason = f"press {c.force_N:.0f} N, moment {mx:+.2f}/{my:+.2f} N·m"
        run.recorder.record("press", k, True, reason, _FROZEN, run.targets.x_place, run.state, stopped)


def rotation_press(run: RunContext, observer) -> None:
    """The paper's press (see the module doc)."""
    c = run.config.press
    height = run.face_height()
    z_contact = 0.0 if height is None else float(np.clip(height, 0.0, run.config.touchdown.contact_margin_m))
    theta_surface = run.solve(run.place_at(z_contact), run.theta_ref)
    l_surface = run.geo.motor_lengths(theta_surface)
    x_press = run.place_at(-c.depth_m)
    r = np.deg2rad(c.rock_deg)
    rocks = [(r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r)]
    tilts = [(0.0, 0.0)] + [t for _ in range(c.rock_cycles) for t in rocks] + [(0.0, 0.0)]
    for k, dt in enumerate(tilts):
        theta_p = run.solve(x_press, theta_surface, tilt=run.tilt + np.array(dt))
        target = run.lengths_contact + run.geo.motor_lengths(theta_p) - l_surface
        stopped = run.execute(target - run.state.length_ref, free_space=False, duration_s=c.command_s)
        if observer is not None:
            observer.pressed()
        reason = f"rotation {np.rad2deg(dt[0]):+.0f}/{np.rad2deg(dt[1]):+.0f} deg"
        run.recorder.record("press", k, True, reason, _FROZEN, run.targets.x_place, run.state, stopped)
