"""The metrics of a `stamp-task` run as JSON-ready dicts: one routine run's summary and the whole run's metrics.
Units in the keys' names: lengths in mm, angles in deg, forces in N, times in s."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

__all__ = ["RunOutcome", "learning_metrics", "run_summary", "task_metrics"]

#: Step fields that are lengths [m], written in mm.
_STEP_LENGTHS = ("error_fk", "error_vision", "error_true", "height_true")


@dataclass(frozen=True)
class RunOutcome:
    """One routine run: its summary (`run_summary`), its `RoutineResult` and the imprint its observer recorded."""

    summary: dict
    result: object
    imprint: object


def _mm_list(values) -> list:
    return [None if v is None else float(v) * 1e3 for v in values]


def run_summary(result, imprint, wall: float) -> tuple[dict, list[str]]:
    """One routine run: its `RoutineResult`, the `imprint` its observer recorded and its wall time `wall` [s] as
    a dict (errors per step [mm], body time [s], the imprint, every step), and the messages for stderr."""
    stderr_msgs = []
    if result.aborted:
        stderr_msgs.append(f"routine aborted: {result.abort_reason}")
    stray = imprint.stray
    return {
        "body_time_s": result.body_use.body_time_s,
        "commands": result.body_use.commands,
        "stray_contact_s": None if stray is None else stray.far_contact_s,
        "stray_face_max_distance_mm": None
        if stray is None or stray.far_max_distance is None
        else stray.far_max_distance * 1e3,
        "touchdown_misses": result.touchdown_misses,
        "touchdown_replacements": result.touchdown_replacements,
        "phases": result.phases,
        "position_error_mm": _mm_list(result.approach_true),
        "position_error_fk_mm": _mm_list(result.approach_fk),
        "position_error_vision_mm": _mm_list(result.approach_vision),
        "final_position_error_mm": float(result.approach_true[-1]) * 1e3 if result.approach_true else None,
        "descent_error_mm": _mm_list(result.descent_true),
        "contact_step": result.contact_step,
        "contact_reason": result.contact_reason,
        "holds": result.holds,
        "recoveries": result.recoveries,
        "guard_stops": result.guard_stops,
        "aborted": result.aborted,
        "abort_reason": result.abort_reason,
        "outer_correction_mm": (result.outer_correction * 1e3).tolist(),
        "tilt_correction_deg": np.rad2deg(result.tilt_correction).tolist(),
        "imprint": imprint.to_metrics(),
        "wall_s": wall,
        "steps": [
            {
                k: (float(v) * 1e3 if k in _STEP_LENGTHS and v is not None else v)
                for k, v in dataclasses.asdict(r).items()
            }
            for r in result.steps
        ],
    }, stderr_msgs


def learning_metrics(summary, config) -> dict:
    """The learning phase's `summary` (a `LearningSummary`) with its `config`'s target offset and box [mm]."""
    return dataclasses.asdict(summary) | {
        "target_offset_mm": [1e3 * v for v in config.target_offset],
        "target_box_mm": [1e3 * v for v in config.target_box],
    }


def _dither_metrics(plant) -> dict | None:
    """The dithered settling's settings and counts, or None for plain commands."""
    from olfc.control.dither import DitheredBody

    if not isinstance(plant, DitheredBody):
        return None
    c = plant.config
    return {
        **{k: float(v) for k, v in dataclasses.asdict(c).items()},
        "amplitude_deg": float(np.rad2deg(c.amplitude)),
        "dithered_commands": plant.dithers,
        "body_time_per_dithered_command_s": 2 * c.cycles * c.half_cycle_s + c.half_cycle_s,
        "stopped_by_tension_limit": plant.dither_stops,
    }


def task_metrics(
    config, setup, calibration_file, routine, before: RunOutcome, after: RunOutcome | None, learning, saved: list[str]
) -> dict:
    """The metrics of a run of `config` (a `TaskConfig`) with the parts `setup` (a `TaskSetup`): `routine` the
    before run's `StampRoutine` (θ_ref, θ_place), the before and after runs (after: None without learning),
    `learning` the learning phase's metrics or None, `saved` the annotated frames written. The imprint and abort
    reported are the last run's. Without the run record's runtime and provenance."""
    final = before if after is None else after
    targets, x_place_true, source = setup.targets, setup.x_place_true, setup.source
    return {
        "config": config.__dict__,
        "seed": config.seed,
        "body_seed": config.body_seed,
        "calibration_file": str(calibration_file),
        "theta_source": "joint_sensors" if config.joint_sensors else "vision",
        "routine_config": {
            k: (float(v) if isinstance(v, float | np.floating) else v)
            for k, v in dataclasses.asdict(setup.routine).items()
        },
        "targets": {
            "x_place_mm": (targets.x_place * 1e3).tolist(),
            "x_ref_mm": (targets.x_ref * 1e3).tolist(),
            "x_place_true_mm": (x_place_true * 1e3).tolist(),
            "x_place_estimate_error_mm": float(np.linalg.norm(targets.x_place - x_place_true) * 1e3),
            "theta_ref_deg": np.rad2deg(routine.theta_ref).tolist(),
            "theta_place_deg": np.rad2deg(routine.theta_place).tolist(),
        },
        "before": before.summary,
        "after": None if after is None else after.summary,
        "learning": learning,
        "imprint": final.imprint.to_metrics(),
        "imprint_run": "before" if after is None else "after",
        "aborted": final.result.aborted,
        "abort_reason": final.result.abort_reason,
        "frames": {
            "saved": saved,
            "rendered": getattr(source, "frames", 0),
            "occluded": getattr(source, "occluded_frames", 0),
        },
        "dither": _dither_metrics(setup.plant),
    }
