"""`stamp-task --out DIR`: the stamp task (paper Fig. 10) in simulation; its options, exit codes and summary line."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import logging
import sys
from pathlib import Path

from olfc.errors import OlfcError
from olfc.experiments.harness import DEFAULT_CACHE_DIR, add_run_options, join_negative_values
from olfc.log import add_verbosity_options, apply_verbosity
from olfc.observing.session import add_observe_options, observe_options
from olfc.outputs import EXIT_BAD_INPUT, EXIT_DONE, EXIT_FAILED, write_status
from stamp_task.calibration_input import preflight
from stamp_task.design_option import add_design_option, check_stamp_design
from stamp_task.outcome import failed as _failed
from stamp_task.outcome import goal_missed
from stamp_task.task_config import DITHER_HELP, VARIANT_HELP, TaskConfig, add_mount_and_press_options, task_config
from stamp_task.task_run import run_task

log = logging.getLogger(__name__)

__all__ = ["task_main"]

#: Where `stamp-task` caches the pretrained networks.
TASK_CACHE_DIR = Path(DEFAULT_CACHE_DIR)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="stamp-task", description="The stamp task (paper Fig. 10) in simulation.")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--seed", type=int, default=0, help="seed of learning targets, occlusion, sensors (default 0)")
    p.add_argument("--body-seed", type=int, default=0, help="seed of the body's manufacturing errors (default 0)")
    p.add_argument("--calibration", type=Path, default=None, help="calibration.json (default: calibrate first)")
    p.add_argument("--marker-offset-mm", type=float, default=0.0, help="shift desk marker and paper along x [mm]")
    p.add_argument("--no-learning", action="store_true", help="skip the learning phase and the after run")
    p.add_argument("--episodes", type=int, default=10, help="learning episodes (default 10)")
    p.add_argument("--trials", type=int, default=5, help="feedback trials per learning episode (default 5)")
    p.add_argument("--occlude-fraction", type=float, default=0.0, help="fraction of frames with the hand board hidden")
    p.add_argument("--joint-sensors", action="store_true", help="θ_cur from the joint sensors instead of vision")
    steps_help = "approach step limit (default %(default)s)"
    p.add_argument("--approach-steps", type=int, default=TaskConfig.approach_steps, help=steps_help)
    p.add_argument("--width", type=int, default=1280, help="render width [px] (default 1280)")
    p.add_argument("--height", type=int, default=960, help="render height [px] (default 960)")
    p.add_argument(
        "--viewer", action="store_true", help="open the MuJoCo viewer, refreshed every control tick (needs a display)"
    )
    add_observe_options(p)
    add_verbosity_options(p)
    p.add_argument(
        "--slack-takeup",
        action="store_true",
        help="the simulated muscle drivers wind slack wires to 5 N (default off: the paper's pure length control)",
    )
    p.add_argument("--dither-deg", type=float, default=TaskConfig.dither_deg, help=DITHER_HELP)
    p.add_argument("--variant", default=TaskConfig.variant, help=VARIANT_HELP)
    add_mount_and_press_options(p)
    add_run_options(p, cache_default=TASK_CACHE_DIR)
    add_design_option(p)
    return p


def task_main(argv: list[str] | None = None) -> int:
    """`stamp-task`: the stamp routine before/after online learning. Exit 0 done (a missed imprint goal is said on
    stderr), 1 the routine aborted or the run failed (the reason on stderr and in metrics.json), 2 bad input."""
    args = _parser().parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    apply_verbosity(args)
    try:
        check_stamp_design(args.design)
        observe = observe_options(args)
        cfg = task_config(
            args,
            seed=args.seed,
            body_seed=args.body_seed,
            marker_offset_mm=args.marker_offset_mm,
            approach_steps=args.approach_steps,
            slack_takeup=args.slack_takeup,
        )
        preflight(cfg, args.out, args.calibration, args.cache_dir)
    except (OlfcError, ValueError, OSError) as exc:
        log.error("stamp-task: error: %s", exc)
        return EXIT_BAD_INPUT
    try:
        m = run_task(
            cfg,
            args.out,
            args.calibration,
            viewer=args.viewer,
            progress=not args.no_progress,
            cache_dir=args.cache_dir,
            observe=observe,
        )
    except (OlfcError, ValueError, OSError) as exc:
        return _failed("stamp-task", args.out, exc)

    def last(run):
        v = None if run is None else run["final_position_error_mm"]
        return "n/a" if v is None else f"{v:.1f}"

    imp = m["imprint"]
    ce = "n/a" if imp["center_error_mm"] is None else f"{imp['center_error_mm']:.1f}"
    sm = "n/a" if imp.get("smear_mm") is None else f"{imp['smear_mm']:.1f}"
    print(
        f"approach error before {last(m['before'])} mm, after {last(m['after'])} mm; imprint centre {ce} mm from "
        f"x_place, peak {imp['peak_force_N']:.1f} N, mean {imp['mean_force_N']:.1f} N, coverage "
        f"{imp['coverage'] * 100:.0f} %, smear {sm} mm; {_stray_and_time(m)}; "
        f"{m['runtime_s']:.0f} s -> {args.out / 'metrics.json'}"
        + (f" (aborted: {m['abort_reason']})" if m["aborted"] else "")
    )
    if m["aborted"]:
        log.error("stamp-task: failed: the routine aborted: %s", m["abort_reason"])
        write_status(args.out, "aborted", str(m["abort_reason"]))
        return EXIT_FAILED
    missed = goal_missed(imp)
    if missed:
        log.warning("stamp-task: goal missed: %s", missed)
    write_status(args.out, "done", missed, goal_met=not missed)
    return EXIT_DONE


def _stray_and_time(m: dict) -> str:
    """The summary line's stray contact (> 3 mm from x_place, before the press) and body time of each phase."""

    def s(v) -> str:
        return "n/a" if v is None else f"{v:.1f}"

    runs = [(name, m[name]) for name in ("before", "after") if m.get(name)]
    stray = ", ".join(f"{name} {s(r.get('stray_contact_s'))} s" for name, r in runs)
    parts = [f"{name} {s(r.get('body_time_s'))} s ({r.get('commands')} commands)" for name, r in runs]
    if m.get("learning"):
        lr = m["learning"]
        parts.insert(1, f"learning {s(lr.get('body_time_s'))} s ({lr.get('body_commands')} commands)")
    return f"stray contact {stray}; body time {', '.join(parts)}"
