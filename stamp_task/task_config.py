"""The options of `stamp-task` shared with `stamp-sweep`: `TaskConfig`, their help texts, the parser options and
the one construction of a `TaskConfig` from parsed options."""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from olfc.errors import OlfcError
from olfc.variants import DEFAULT_LEARNED
from stamp_task.outcome import check_common as _check_common
from stamp_task.routine_options import add_routine_options, routine_overrides

__all__ = [
    "CO_CONTRACTION_HELP",
    "DITHER_HELP",
    "GIMBAL_HELP",
    "PRESS_FORCE_HELP",
    "PRESS_HELP",
    "PRESS_MODES",
    "VARIANT_HELP",
    "TaskConfig",
    "add_mount_and_press_options",
    "task_config",
]

PRESS_MODES = ("force", "rotation")
PRESS_HELP = (
    "how the stamp presses once it touches: 'force' asks for the muscle tensions of a downward face force and "
    "rocking moments (the face stays where it touched); 'rotation' is the paper's press: the design-model length "
    "change of a pose 10 mm below the paper with the arm's rotation changed by +-3 deg about x and y in turn "
    "(default %(default)s)"
)
PRESS_FORCE_HELP = "face force [N] of the force press, 0-60 (default %(default)s)"
DITHER_HELP = (
    "first amplitude [deg] of the decaying per-joint dither after every free-space command, which erases the "
    "joint-friction history; each dithered command costs about 30 s of body time (default %(default)s = off, the "
    "paper's plain commands)"
)
VARIANT_HELP = (
    "the learned feedback controller: band_edge (the package's default learned controller) or a Type B variant "
    "(olfc-experiment structures --help lists them) (default %(default)s)"
)
CO_CONTRACTION_HELP = (
    "least tension [N] the band-edge controller plans for every muscle (co-contraction: stiffer joints, smaller "
    "stick-slip jumps); 0 = the controller's own setting (default %(default)s)"
)
GIMBAL_HELP = (
    "stiffness [N·m/rad] of the stamp face's self-aligning mount (two spring hinges, ±20 deg, like a stamp's foam "
    "cushion or a hand's grip); 0 = the face fixed rigidly to the forearm (default %(default)s)"
)


@dataclass(frozen=True)
class TaskConfig:
    """Options of `stamp-task` (CLI units: mm). Seeds, render size [px], desk-marker shift along x [mm],
    learning phase (episodes x trials), occluded fraction of frames, θ source, routine step limits."""

    seed: int = 0
    body_seed: int = 0
    width: int = 1280
    height: int = 960
    marker_offset_mm: float = 0.0
    learning: bool = True
    episodes: int = 10
    trials: int = 5
    occlude_fraction: float = 0.0
    joint_sensors: bool = False
    approach_steps: int = 8
    descend_max_steps: int = 30
    saved_frames: int = 6
    variant: str = DEFAULT_LEARNED
    slack_takeup: bool = False
    dither_deg: float = 0.0
    stamp_gimbal: float = 0.3
    press: str = "force"
    press_force_n: float = 20.0
    co_contraction_n: float = 100.0
    routine: tuple = ()  # ((RoutineConfig field, value), ...): the `--routine.<field>` overrides

    def __post_init__(self) -> None:
        from olfc.variants import VARIANTS
        from stamp_task.routine import RoutineConfig
        from stamp_task.routine_options import apply_routine_overrides

        _check_common(self)
        apply_routine_overrides(RoutineConfig(), self.routine)
        if self.press not in PRESS_MODES:
            raise OlfcError(f"--press must be one of {PRESS_MODES}, got {self.press!r}")
        if not 0.0 <= self.co_contraction_n <= 300.0:
            raise OlfcError(f"--co-contraction-N must be within [0, 300] N, got {self.co_contraction_n}")
        if not 0.0 < self.press_force_n <= 60.0:
            raise OlfcError(f"--press-force must be within (0, 60] N, got {self.press_force_n}")

        if not 0.0 <= self.stamp_gimbal <= 100.0:
            raise OlfcError(
                f"--stamp-gimbal must be within [0, 100] N·m/rad (0 = a rigid mount), got {self.stamp_gimbal}"
            )

        if not 0.0 <= self.dither_deg <= 30.0:
            raise OlfcError(f"--dither-deg must be within [0, 30] deg, got {self.dither_deg}")

        usable = [v for v in VARIANTS if v != "A"]
        if self.variant not in usable:
            raise OlfcError(f"--variant must be one of {usable}, got {self.variant!r}")
        if not 0.0 <= self.occlude_fraction <= 1.0:
            raise OlfcError(f"--occlude-fraction must be within [0, 1], got {self.occlude_fraction}")
        if not abs(self.marker_offset_mm) <= 100.0:
            raise OlfcError(f"--marker-offset-mm must be within ±100 mm, got {self.marker_offset_mm}")
        if self.episodes < 0 or self.trials < 1:
            raise OlfcError(f"--episodes must be >= 0 and --trials >= 1, got {self.episodes}, {self.trials}")
        if self.approach_steps < 1:
            raise OlfcError(f"--approach-steps must be >= 1, got {self.approach_steps}")


def add_mount_and_press_options(p: argparse.ArgumentParser) -> None:
    """The options `stamp-task` and `stamp-sweep` share after the controller's: the stamp mount's stiffness, the
    press and its force, the co-contraction and the `--routine.<field>` overrides."""
    p.add_argument("--stamp-gimbal", type=float, default=TaskConfig.stamp_gimbal, help=GIMBAL_HELP)
    p.add_argument("--press", choices=PRESS_MODES, default=TaskConfig.press, help=PRESS_HELP)
    p.add_argument("--press-force", type=float, default=TaskConfig.press_force_n, help=PRESS_FORCE_HELP)
    p.add_argument("--co-contraction-N", type=float, default=TaskConfig.co_contraction_n, help=CO_CONTRACTION_HELP)
    add_routine_options(p)


def task_config(args: argparse.Namespace, **fields) -> TaskConfig:
    """The `TaskConfig` of the options both `stamp-task` and `stamp-sweep` parse (`--no-learning`, `--variant`,
    `--dither-deg`, `--width`, `--height`, `--episodes`, `--trials`, `--occlude-fraction`, `--joint-sensors` and
    those of `add_mount_and_press_options`), with `fields` (TaskConfig fields: seeds, marker offset, ...) set on top.
    Raises `OlfcError` for values out of range."""
    shared = {
        "routine": routine_overrides(args),
        "learning": not args.no_learning,
        "variant": args.variant,
        "dither_deg": args.dither_deg,
        "stamp_gimbal": args.stamp_gimbal,
        "press": args.press,
        "press_force_n": args.press_force,
        "co_contraction_n": args.co_contraction_N,
        "width": args.width,
        "height": args.height,
        "episodes": args.episodes,
        "trials": args.trials,
        "occlude_fraction": args.occlude_fraction,
        "joint_sensors": args.joint_sensors,
    }
    return TaskConfig(**(shared | fields))
