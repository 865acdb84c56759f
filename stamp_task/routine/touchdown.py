"""The touchdown: from the hover straight down onto the paper, by controller steps, until contact.

Each step aims `step_m` below the lower of the measured face and the last aim (to at most `max_depth_m` below the
paper), so every step is a small move down and the outer loop corrects horizontally in between; a face that
drifted more than `tolerance_m` from x_place in the air goes back to the hover (`Touchdown.REPLACE`). Contact is
detected from body sensing only (`contact`): the vision-measured face within `contact_margin_m` of the paper, a
stall near the paper (a step that moved the face less than `stall_fraction` of the drop it asked for, with the face
within `stall_margin_m` of the paper: higher up a stall is joint friction, not contact) or a tension above
`contact_tension_N`. A contact with the measured face farther than `tolerance_m` from x_place is a miss
(`Touchdown.MISSED`): the lift takes the face off the paper and the hover places it again, at most `max_misses`
times. Once the descent's frame budget is spent the touchdown goes straight down (no more re-placement), for at most
`final_steps` further steps. Units m, N.
"""

from __future__ import annotations

import enum

import numpy as np

from stamp_task.routine.context import RunContext

__all__ = ["Touchdown", "contact", "touch_down"]


class Touchdown(enum.Enum):
    PRESS = "press"  #: in contact at x_place (or no retry left): press here
    MISSED = "missed"  #: in contact off x_place: lift and place again
    REPLACE = "replace"  #: drifted off x_place in the air: back to the hover, placed again


def contact(run: RunContext, prev_z: float | None, asked_drop: float) -> str:
    """Why the body is in contact with the paper ("" = it is not), from the present measurement and tensions;
    `prev_z` [m]: the measured face z before the last step, `asked_drop` [m]: how far that step aimed down."""
    c = run.config.touchdown
    height = run.face_height()
    if height is not None and height <= c.contact_margin_m:
        return f"measured face {height * 1e3:.1f} mm above the paper"
    if run.state.tension.max() > c.contact_tension_N:
        return f"tension {run.state.tension.max():.0f} N > {c.contact_tension_N:.0f} N"
    if prev_z is not None and height is not None and asked_drop > 0:
        drop = prev_z - float(run.m.x_face[2])
        if drop < c.stall_fraction * asked_drop and height <= c.stall_margin_m:
            return f"stall: face moved {drop * 1e3:.1f} mm on a {asked_drop * 1e3:.1f} mm step"
    return ""


def touch_down(run: RunContext) -> Touchdown:
    """Steps down until contact (see the module doc); the contact is kept in the record."""
    c = run.config.touchdown
    limit = run.config.descent.max_steps
    x_place = run.targets.x_place
    aim, prev_z, asked, k = run.level_m, None, 0.0, 0
    while True:
        run.sense("touchdown", k, x_place)
        height = run.face_height()
        aim = max(min(aim, aim if height is None else height) - c.step_m, -c.max_depth_m)
        x_aim = run.place_at(aim)
        why = contact(run, prev_z, asked)
        rec = run.recorder.record("touchdown", k, not why, why, run.m, x_aim, run.state)
        k += 1
        if why:
            error = run.horizontal_error(x_place)
            run.result.contact_step, run.result.contact_reason = len(run.result.steps) - 1, why
            if error > c.tolerance_m and run.result.touchdown_misses < c.max_misses:
                run.result.touchdown_misses += 1
                rec.reason = f"{why}, {error * 1e3:.1f} mm off x_place: missed, lifted and placed again"
                return Touchdown.MISSED
            return Touchdown.PRESS
        if run.descent_steps >= limit + c.final_steps:
            rec.commanded = False
            run.result.contact_reason = "no contact detected within the descent step limit (pressing anyway)"
            return Touchdown.PRESS
        if run.horizontal_error(x_place) > c.tolerance_m and run.descent_steps < limit:  # drifted in the air
            rec.commanded = False
            rec.reason = f"{run.horizontal_error(x_place) * 1e3:.1f} mm off x_place in the air: back to the hover"
            run.result.touchdown_replacements += 1
            return Touchdown.REPLACE
        run.descent_steps += 1
        prev_z = None if run.m.x_face is None else float(run.m.x_face[2])
        asked = np.inf if prev_z is None else prev_z - float(x_aim[2])
        run.outer(x_place, horizontal=True)
        rec.stopped = run.controller_step(x_aim)
