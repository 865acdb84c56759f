"""Waypoints and the approach: from the hanging pose over the desk, then feedback to x_ref.

The waypoints are fixed joint-space postures (feed-forward, no target information: the stamp would otherwise jam
under the desk edge). The approach is feedback only, as in the paper: each step θ_cur → one controller step toward
θ_ref (IK of x_ref moved by the outer loop) → re-measure, until the vision-measured face is within
`approach.tolerance_m` of x_ref or `approach.max_steps` steps were taken. Units m, rad.
"""

from __future__ import annotations

import numpy as np

from stamp_task.routine.context import RunContext

__all__ = ["WAYPOINTS_DEG", "approach", "reach_waypoints"]

#: Joint-space waypoints [deg] from the hanging pose: raise the arm sideways, bend the elbow, swing over the desk.
#: Fed forward through the design model, a waypoint lands up to 40 mm lower on a body (sag, friction); the last one
#: puts the face 83 mm above the paper on the design model (a last waypoint 48 mm above it touched the paper 118 mm
#: from x_place on body seed 2).
WAYPOINTS_DEG: tuple[tuple[float, ...], ...] = (
    (30.0, 0.0, 0.0, 0.0, 0.0),
    (60.0, 0.0, 0.0, 0.0, 0.0),
    (60.0, 0.0, 0.0, -60.0, 0.0),
    (60.0, 0.0, 0.0, -120.0, 0.0),
    (50.0, -5.0, -25.0, -130.0, 30.0),
)

#: Least height [m] of the face above the paper at every waypoint on the design model.
WAYPOINT_CLEARANCE_M = 0.07


def reach_waypoints(run: RunContext) -> None:
    """Feed-forward through `WAYPOINTS_DEG` (one guarded command each)."""
    for k, deg in enumerate(WAYPOINTS_DEG):
        run.execute(run.geo.motor_lengths(np.deg2rad(deg)) - run.state.length_ref)
        if run.recorder.progress is not None:
            run.recorder.progress("waypoint", k)


def approach(run: RunContext) -> None:
    """Feedback steps to x_ref (see the module doc); the approach error curve is recorded per step."""
    c = run.config.approach
    x_ref = run.targets.x_ref
    run.measure()
    for k in range(c.max_steps + 1):
        run.sense("approach", k, x_ref)
        last = k == c.max_steps
        rec = run.recorder.record("approach", k, not last, "", run.m, x_ref, run.state)
        if last or (rec.error_vision is not None and rec.error_vision <= c.tolerance_m):
            rec.commanded = False
            return
        run.outer(x_ref, horizontal=False)
        rec.stopped = run.controller_step(x_ref)
