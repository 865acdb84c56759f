"""The descent: from x_ref down to the hover above x_place, one level every `descent.step_m`.

A fixed command drifts 30–80 mm on the way down, so every level is reached by controller steps toward the IK of
x_place raised to that level; the outer loop moves the IK target by the horizontal face error measured by vision.
A level is left once the horizontal error is within `level_tolerance_m` or after `level_max_steps` steps. The last
level is the hover, `hover_height_m` above the paper: up to `hover_max_steps` steps bring the face within
`hover_tolerance_m` of x_place there, so that the touchdown only has to go down (plain commands there even on a
dithered body). Units m.
"""

from __future__ import annotations

from stamp_task.routine.context import RunContext

__all__ = ["descend"]


def descend(run: RunContext) -> None:
    """Controller steps from `run.level_m` down to the hover (see the module doc); `run.level_m` ends at the hover.
    Returns early when the descent's frame budget (`descent.max_steps`) is spent."""
    c = run.config.descent
    hover = c.hover_height_m
    h, at_level, k = max(run.level_m, hover), 0, 0
    while run.descent_steps < c.max_steps:
        x_level = run.place_at(h)
        run.sense("descend", k, x_level)
        run.descent_steps += 1
        at_hover = h <= hover + 1e-9
        tol, limit = (c.hover_tolerance_m, c.hover_max_steps) if at_hover else (c.level_tolerance_m, c.level_max_steps)
        error = run.horizontal_error(x_level)
        rec = run.recorder.record("descend", k, True, f"level {h * 1e3:.0f} mm", run.m, x_level, run.state)
        k += 1
        if at_level >= 1 and (error <= tol or at_level >= limit):  # this level is done
            if at_hover:
                rec.commanded = False
                rec.reason = f"hover {h * 1e3:.1f} mm: {error * 1e3:.1f} mm from x_place"
                break
            h, at_level = max(h - c.step_m, hover), 0
            x_level = run.place_at(h)
        run.outer(x_level, horizontal=True)
        if h <= hover + 1e-9:  # a dither this close would swing the face into the paper
            with run.plain_commands():
                rec.stopped = run.controller_step(x_level)
        else:
            rec.stopped = run.controller_step(x_level)
        at_level += 1
    run.level_m = h
