"""`stamp-sweep --out DIR`: the stamp task over several bodies and desk placements, summarised.

One `stamp-task` run is one sample of a chaotic process (stick-slip in the joints decides where a step
lands), so a single imprint or error curve says little. The sweep runs the task for every (body seed,
marker offset) pair, each with its own calibration, and reports per run and as medians: the approach
error summed over the steps before and after learning, the fraction of steps where after ≤ before, the
final approach errors, the imprint (centre error [mm], peak force [N], coverage, smear [mm]) and the stray
marks (face–paper contact before the press with the face centre farther than 3 mm from x_place: body seconds
before and after learning; all contact before the press and its farthest point from x_place [mm]), the body time
[s] and command count of the before run, the learning phase and the after run. Units: mm, N, s.

Each body's calibration and each run is a run of `olfc.experiments.fanout` in its own folder (a run starts once
its body's calibration has finished): `--jobs N` runs N at a time (`--backend ray [--address ADDR]` on Ray), a
rerun keeps the runs finished with the same options, and `--merge DIR` rebuilds the summary from DIR's finished
runs (docs/parallel_runs.md).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import logging
import sys
from dataclasses import dataclass
from pathlib import Path

from olfc.design import DEFAULT_DESIGN
from olfc.errors import OlfcError
from olfc.experiments.fanout import (
    RunSpec,
    add_fanout_options,
    collect,
    fanout_options,
    read_plan,
    run_all,
    start_workers,
    write_plan,
)
from olfc.experiments.harness import Run, add_run_options, join_negative_values
from olfc.log import add_verbosity_options, apply_verbosity
from olfc.outputs import EXIT_BAD_INPUT, EXIT_FAILED, prepare_dir
from stamp_task.design_option import add_design_option, check_stamp_design
from stamp_task.sweep_summary import (
    curve_summary,
    padded_curves,
    plot_sweep,
    summarise_run,
    summarise_sweep,
    summary_line,
)

__all__ = ["SweepRun", "calibrate_body", "curve_summary", "stamp_run", "summarise_run", "sweep_main"]

#: Options that say how the runs run, not what they compute (kept out of the sweep's config).
_FANOUT_KEYS = ("jobs", "backend", "address", "merge")

#: What the sweep's runs import, for the fan-out's worker processes to import once.
_WORKER_IMPORTS = (__name__, "stamp_task.task_config", "stamp_task.task_run", "stamp_task.sim_calibration")

log = logging.getLogger(__name__)


def _comma_list(text: str, kind: type) -> list:
    """'a,b,c' as a list of `kind` (int or float); a clear error for anything else."""
    try:
        return [kind(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise OlfcError(f"expected a comma list of {kind.__name__} values, got {text!r}") from exc


@dataclass(frozen=True)
class SweepRun:
    """One run of the sweep: the stamp task's config and that of the body's calibration it uses (a new
    calibration runs the task again)."""

    task: object  # stamp_task.task_config.TaskConfig
    calibration: object  # stamp_task.sim_calibration.CalibrateConfig


def calibrate_body(config, run_dir: Path) -> None:
    """Fan-out run: `stamp-calibrate` with `config` (a `CalibrateConfig`) into `run_dir`."""
    from stamp_task.sim_calibration import run_calibration

    run_calibration(config, run_dir, progress=False)


def stamp_run(config: SweepRun, run_dir: Path, calibration_file: str, cache_dir: str | None) -> None:
    """Fan-out run: `stamp-task` with `config.task` into `run_dir`, with the calibration in `calibration_file`."""
    from stamp_task.task_run import run_task

    cache = None if cache_dir is None else Path(cache_dir)
    run_task(config.task, run_dir, Path(calibration_file), progress=False, cache_dir=cache)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="stamp-sweep", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, help="output directory (one sub-folder per run); required unless --merge")
    p.add_argument("--body-seeds", default="0,1,2", help="comma list of body seeds (default 0,1,2)")
    p.add_argument("--marker-offsets-mm", default="-15,0,15", help="comma list of desk shifts [mm] (default -15,0,15)")
    p.add_argument(
        "--seed",
        default="0",
        help="comma list of run seeds (learning-phase targets, occlusion draws); each (body, offset) pair runs once "
        "per seed, so several seeds show the spread that the learning phase alone causes (default 0)",
    )
    p.add_argument("--no-learning", action="store_true", help="before-learning runs only")
    # torch, MuJoCo etc.: after `start_workers`
    from stamp_task.task_config import DITHER_HELP, VARIANT_HELP, TaskConfig, add_mount_and_press_options

    p.add_argument("--variant", default=TaskConfig.variant, help=VARIANT_HELP)
    p.add_argument("--dither-deg", type=float, default=TaskConfig.dither_deg, help=DITHER_HELP)
    p.add_argument("--width", type=int, default=1280, help="render width [px] (default 1280)")
    p.add_argument("--height", type=int, default=960, help="render height [px] (default 960)")
    p.add_argument("--episodes", type=int, default=10, help="learning episodes per run (default 10)")
    p.add_argument("--trials", type=int, default=5, help="feedback trials per learning episode (default 5)")
    p.add_argument("--occlude-fraction", type=float, default=0.0, help="fraction of frames with the hand board hidden")
    p.add_argument("--joint-sensors", action="store_true", help="θ_cur from the joint sensors instead of vision")
    add_mount_and_press_options(p)
    add_run_options(p)
    add_design_option(p)
    add_verbosity_options(p)
    add_fanout_options(p)
    return p


def _specs(args: argparse.Namespace) -> tuple[list[RunSpec], list[RunSpec]]:
    """The calibration runs (one per body) and the task runs (body × offset × seed) of the sweep's options."""
    from stamp_task.sim_calibration import CalibrateConfig
    from stamp_task.task_config import task_config

    bodies, offsets = _comma_list(args.body_seeds, int), _comma_list(args.marker_offsets_mm, float)
    seeds = _comma_list(args.seed, int)
    if not bodies or not offsets or not seeds:
        raise OlfcError("--body-seeds, --marker-offsets-mm and --seed must not be empty")
    calibrations = {
        b: RunSpec(
            f"calibration_body{b}",
            calibrate_body,
            CalibrateConfig(seed=seeds[0], body_seed=b, width=args.width, height=args.height),
        )
        for b in dict.fromkeys(bodies)
    }
    out, cache = Path(args.out).resolve(), None if args.cache_dir is None else str(Path(args.cache_dir).resolve())
    runs = []
    for b in bodies:
        for o in offsets:
            for s in seeds:
                task = task_config(args, seed=s, body_seed=b, marker_offset_mm=o)
                name = f"body{b}_offset{o:+g}mm" + (f"_seed{s}" if len(seeds) > 1 else "")
                cal = calibrations[b]
                extra = {"calibration_file": str(out / cal.name / "calibration.json"), "cache_dir": cache}
                runs.append(RunSpec(name, stamp_run, SweepRun(task, cal.config), extra, after=(cal.name,)))
    return list(calibrations.values()), runs


def _summary(args: argparse.Namespace, specs: list[RunSpec], metrics: list[dict]) -> dict:
    rows, curves = [], []
    for spec, m in zip(specs, metrics, strict=True):
        task = spec.config.task
        curves.append(padded_curves(m, task.approach_steps + 1))
        rows.append({"body_seed": task.body_seed, "marker_offset_mm": task.marker_offset_mm, "seed": task.seed})
        rows[-1].update(summarise_run(m))
    return summarise_sweep(rows, curves, learning=not args.no_learning)


def _config(args: argparse.Namespace) -> dict:
    """The sweep's options as JSON (paths as text), without how the runs run."""
    return {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items() if k not in _FANOUT_KEYS}


def _from_plan(merge_dir: Path, no_progress: bool) -> argparse.Namespace:
    args = argparse.Namespace(**read_plan(merge_dir, "stamp-sweep"))
    args.out, args.no_progress = merge_dir, no_progress
    args.design = getattr(args, "design", DEFAULT_DESIGN)
    args.cache_dir = None if args.cache_dir is None else Path(args.cache_dir)
    return args


def sweep_main(argv: list[str] | None = None) -> int:
    """`stamp-sweep`: exit 0 done, 1 a run failed or the sweep was interrupted, 2 bad input."""
    from stamp_task.outcome import failed

    argv = join_negative_values(sys.argv[1:] if argv is None else list(argv))
    start_workers(argv, _WORKER_IMPORTS)  # importing while this process imports the task's modules
    args = _parser().parse_args(argv)
    apply_verbosity(args)
    merge = args.merge
    try:
        options = fanout_options(args)
        if merge is not None:
            args = _from_plan(merge, args.no_progress)
        elif args.out is None:
            raise OlfcError("--out DIR is required (or --merge DIR)")
        check_stamp_design(args.design)
        calibrations, runs = _specs(args)
        if merge is None:
            prepare_dir(args.out, "--out")
            prepare_dir(args.cache_dir, "--cache-dir")
            write_plan(args.out, "stamp-sweep", _config(args))
    except (OlfcError, ValueError, OSError) as exc:
        log.error("stamp-sweep: error: %s", exc)
        return EXIT_BAD_INPUT
    record = Run("stamp-sweep", args, args.out)
    fanout: dict = {"jobs": options.jobs, "backend": options.backend}
    try:
        if merge is None:
            specs = [*calibrations, *runs]  # a run starts once its body's calibration has finished
            metrics = run_all(specs, args.out, options, desc="stamp sweep", preload=_WORKER_IMPORTS)
            metrics = metrics[len(calibrations) :]
        else:
            done, missing, _ = collect(runs, args.out)
            if not done:
                raise OlfcError(f"--merge {merge}: no finished run to merge (of {len(runs)})")
            if missing:
                log.warning("stamp-sweep: merging %d of %d runs; not finished: %s", len(done), len(runs), missing)
            runs = [r for r in runs if r.name in done]
            metrics, fanout = [done[r.name] for r in runs], {"merged": True, "missing_runs": missing}
    except KeyboardInterrupt:
        log.error("stamp-sweep: interrupted; the finished runs in %s are kept (the same command resumes)", args.out)
        return EXIT_FAILED
    except (OlfcError, ValueError, OSError) as exc:
        return failed("stamp-sweep", args.out, exc)
    summary = _summary(args, runs, metrics)
    summary = record.write(summary, config=_config(args), fanout=fanout)
    plot_sweep(summary["runs"], args.out / "sweep.png", learning=not args.no_learning)
    print(f"{summary_line(summary, not args.no_learning)}; {summary['runtime_s']:.0f} s -> {args.out / 'metrics.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(sweep_main())
