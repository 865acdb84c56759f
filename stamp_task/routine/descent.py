"""The descent: from x_ref down to the hover above x_place, one level every `descent.step_m`.

A fixed command drifts 30–80 mm on the way down, so every level is reached by controller steps toward the IK of
x_place raised to that level; the outer loop moves the IK target by the horizontal face error measured by vision.
A level is left once the horizontal error is within `level_tolerance_m` or after `level_max_steps` steps. The last
level is the hover, `hover_height_m` above the paper: the face stays there until it is within `hover_tolerance_m`
of x_place (after `hover_max_steps` steps, within the touchdown's tolerance), so that the touchdown only has to go
down (plain commands there even on a dithered body); a face seen on the paper during the descent ends it (the
touchdown judges that contact). Units m.
"""

from __future__ import annotations

from stamp_task.routine.context import RunContext

__all__ = ["descend"]


def descend(run: RunContext) -> None:
    """Controller steps from `run.level_m` down to the hover (see the module doc); `run.level_m` ends at the hover.
    Returns early when the descent's frame budget (`descent.max_steps`) is spent or when vision sees the face on the
    paper (within `touchdown.contact_margin_m`): the touchdown then judges that contact."""
    c = run.config.descent
    hover = c.hover_height_m
    h, at_level, k = max(run.level_m, hover), 0, 0
    while run.descent_steps < c.max_steps:
        x_level = run.place_at(h)
        run.sense("descend", k, x_level)
        height = run.face_height()
        if height is not None and height <= run.config.touchdown.contact_margin_m:
            break
        run.descent_steps += 1
        at_hover = h <= hover + 1e-9
        error = run.horizontal_error(x_level)
        rec = run.recorder.record("descend", k, True, f"level {h * 1e3:.0f} mm", run.m, x_level, run.state)
        k += 1
        loose = at_level >= c.hover_max_steps and error <= run.config.touchdown.tolerance_m
        if at_hover and at_level >= 1 and (error <= c.hover_tolerance_m or loose):
            rec.commanded = False  # placed: the touchdown from here
            rec.reason = f"hover {h * 1e3:.1f} mm: {error * 1e3:.1f} mm from x_place"
            break
        if not at_hover and at_level >= 1 and (error <= c.level_tolerance_m or at_level >= c.level_max_steps):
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
