"""`stamp-sweep --out DIR`: the stamp task over several bodies and desk placements, summarised.

One `stamp-task` run is one sample of a chaotic process (stick-slip in the joints decides where a step
lands), so a single imprint or error curve says little. The sweep runs the task for every (body seed,
marker offset) pair, each with its own calibration, and reports per run and as medians: the approach
error summed over the steps before and after learning, the fraction of steps where after ≤ before, the
final approach errors, the imprint (centre error [mm], peak force [N], coverage, smear [mm]) and the stray
marks (face–paper contact before the press with the face centre farther than 3 mm from x_place: body seconds
before and after learning; all contact before the press and its farthest point from x_place [mm]), the body time
[s] and command count of the before run, the learning phase and the after run. Units: mm, N, s.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import logging
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.errors import OlfcError
from olfc.experiments.harness import Run, add_run_options, join_negative_values
from olfc.log import add_verbosity_options, apply_verbosity
from olfc.outputs import EXIT_BAD_INPUT, prepare_dir
from stamp_task.design_option import add_design_option, check_stamp_design
from stamp_task.routine_options import add_routine_options, routine_overrides

__all__ = ["curve_summary", "summarise_run", "sweep_main"]

log = logging.getLogger(__name__)


def _comma_list(text: str, kind: type) -> list:
    """'a,b,c' as a list of `kind` (int or float); a clear error for anything else."""
    try:
        return [kind(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise OlfcError(f"expected a comma list of {kind.__name__} values, got {text!r}") from exc


def _imprint_errors(rows: list[dict]) -> np.ndarray:
    """Imprint centre errors [mm] of the runs, NaN where the stamp made no contact."""
    return np.array([np.nan if r["imprint_center_error_mm"] is None else r["imprint_center_error_mm"] for r in rows])


def summarise_run(metrics: dict) -> dict:
    """Per-run figures from a `stamp-task` metrics dict (mm, N). Steps without a measurement are skipped."""
    before = metrics["before"]["position_error_mm"]
    after = metrics["after"]["position_error_mm"] if metrics.get("after") else []
    n = max(len(before), len(after))
    b, a = _padded_curves(metrics, n)
    imp = metrics["imprint"]
    row = {
        "approach_sum_before_mm": float(np.nansum(b)),
        "final_before_mm": float(b[-1]),
        "imprint_center_error_mm": imp["center_error_mm"],
        "imprint_peak_force_N": imp["peak_force_N"],
        "imprint_coverage": imp["coverage"],
        "imprint_goal_met": imp.get("goal_met"),
        "imprint_smear_mm": imp.get("smear_mm"),
        "before_stray_contact_s": metrics["before"].get("stray_contact_s"),
        "before_body_time_s": metrics["before"].get("body_time_s"),
        "before_commands": metrics["before"].get("commands"),
        "before_touchdown_misses": metrics["before"].get("touchdown_misses"),
        "all_contact_before_press_s": (imp.get("stray_marks") or {}).get("contact_s"),
        "stray_max_distance_mm": (imp.get("stray_marks") or {}).get("max_distance_mm"),
        "aborted": metrics["aborted"],
    }
    learning = metrics.get("learning")
    if learning:
        row.update(learning_body_time_s=learning.get("body_time_s"), learning_commands=learning.get("body_commands"))
    if a is not None:
        ok = ~np.isnan(a[1:]) & ~np.isnan(b[1:])
        after_run = metrics["after"]
        row.update(
            after_stray_contact_s=after_run.get("stray_contact_s"),
            after_body_time_s=after_run.get("body_time_s"),
            after_commands=after_run.get("commands"),
            after_touchdown_misses=after_run.get("touchdown_misses"),
            final_after_le_before=bool(a[-1] <= b[-1]) if not (np.isnan(a[-1]) or np.isnan(b[-1])) else None,
            approach_sum_after_mm=float(np.nansum(a)),
            final_after_mm=float(a[-1]),
            fraction_steps_after_le_before=float(np.mean(a[1:][ok] <= b[1:][ok])) if ok.any() else None,
            # how far the after curve rises above the before curve where it does (0 = never): a crossing of
            # 1-2 mm at the 3 mm tolerance is within the vision error, one of 6 mm is not
            max_after_above_before_mm=float(max(0.0, np.max(a[1:][ok] - b[1:][ok]))) if ok.any() else None,
        )
    return row


def _pad(curve: list, n: int) -> np.ndarray:
    """`curve` [mm] as `n` steps: holds (None) as NaN, cut at `n`, and a curve that stopped at the tolerance padded
    with its last value."""
    last = next((v for v in reversed(curve) if v is not None), np.nan)
    c = [np.nan if v is None else v for v in curve][:n]
    return np.array(c + [last] * (n - len(c)), float)


def _padded_curves(metrics: dict, n: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Before and after approach curves [mm] padded to `n` steps (see `_pad`)."""
    after = metrics.get("after")
    return _pad(metrics["before"]["position_error_mm"], n), None if not after else _pad(after["position_error_mm"], n)


def curve_summary(curves: list[tuple[np.ndarray, np.ndarray | None]]) -> dict:
    """Per approach step: median before / after curve [mm] and the fraction of runs with after ≤ before; the
    number of runs whose after curve is at or below the before curve at every step from 1 on."""
    B = np.array([b for b, a in curves if a is not None])
    A = np.array([a for b, a in curves if a is not None])
    if not len(A):
        return {}
    le = (A <= B + 1e-9) | np.isnan(A) | np.isnan(B)  # a hold in either run is not counted against it
    return {
        "median_curve_before_mm": np.round(np.nanmedian(B, axis=0), 2).tolist(),
        "median_curve_after_mm": np.round(np.nanmedian(A, axis=0), 2).tolist(),
        "step_fraction_after_le_before": np.round(le.mean(axis=0), 3).tolist(),
        "runs_every_step_after_le_before": int(le[:, 1:].all(axis=1).sum()),
    }


def _fmt(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.0f}"


def _median(rows: list[dict], key: str) -> float | None:
    v = np.array([r[key] for r in rows if r.get(key) is not None], float)
    return float(np.median(v)) if v.size else None


def sweep_main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="stamp-sweep", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True, help="output directory (one sub-folder per run)")
    p.add_argument("--body-seeds", default="0,1,2", help="comma list of body seeds (default 0,1,2)")
    p.add_argument("--marker-offsets-mm", default="-15,0,15", help="comma list of desk shifts [mm] (default -15,0,15)")
    p.add_argument(
        "--seed",
        default="0",
        help="comma list of run seeds (learning-phase targets, occlusion draws); each (body, offset) pair runs once "
        "per seed, so several seeds show the spread that the learning phase alone causes (default 0)",
    )
    p.add_argument("--no-learning", action="store_true", help="before-learning runs only")
    from stamp_task.cli import DITHER_HELP, VARIANT_HELP, TaskConfig

    p.add_argument("--variant", default=TaskConfig.variant, help=VARIANT_HELP)
    p.add_argument("--dither-deg", type=float, default=TaskConfig.dither_deg, help=DITHER_HELP)
    p.add_argument("--width", type=int, default=1280, help="render width [px] (default 1280)")
    p.add_argument("--height", type=int, default=960, help="render height [px] (default 960)")
    p.add_argument("--episodes", type=int, default=10, help="learning episodes per run (default 10)")
    p.add_argument("--trials", type=int, default=5, help="feedback trials per learning episode (default 5)")
    p.add_argument("--occlude-fraction", type=float, default=0.0, help="fraction of frames with the hand board hidden")
    p.add_argument("--joint-sensors", action="store_true", help="θ_cur from the joint sensors instead of vision")
    from stamp_task.cli import (
        CO_CONTRACTION_HELP,
        GIMBAL_HELP,
        PRESS_FORCE_HELP,
        PRESS_HELP,
        PRESS_MODES,
        TaskConfig,
        run_task,
    )
    from stamp_task.outcome import failed

    p.add_argument("--stamp-gimbal", type=float, default=TaskConfig.stamp_gimbal, help=GIMBAL_HELP)
    p.add_argument("--press", choices=PRESS_MODES, default=TaskConfig.press, help=PRESS_HELP)
    p.add_argument("--press-force", type=float, default=TaskConfig.press_force_n, help=PRESS_FORCE_HELP)
    p.add_argument("--co-contraction-N", type=float, default=TaskConfig.co_contraction_n, help=CO_CONTRACTION_HELP)
    add_routine_options(p)
    add_run_options(p)
    add_design_option(p)
    add_verbosity_options(p)
    args = p.parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    apply_verbosity(args)
    from stamp_task.sim_calibration import CalibrateConfig, run_calibration

    record = Run("stamp-sweep", args, args.out)
    try:
        check_stamp_design(args.design)
        bodies, offsets = _comma_list(args.body_seeds, int), _comma_list(args.marker_offsets_mm, float)
        seeds = _comma_list(args.seed, int)
        if not bodies or not offsets or not seeds:
            raise OlfcError("--body-seeds, --marker-offsets-mm and --seed must not be empty")
        routine = routine_overrides(args)
        configs = [
            TaskConfig(
                routine=routine,
                seed=s,
                body_seed=b,
                marker_offset_mm=o,
                learning=not args.no_learning,
                variant=args.variant,
                dither_deg=args.dither_deg,
                stamp_gimbal=args.stamp_gimbal,
                press=args.press,
                press_force_n=args.press_force,
                co_contraction_n=args.co_contraction_N,
                width=args.width,
                height=args.height,
                episodes=args.episodes,
                trials=args.trials,
                occlude_fraction=args.occlude_fraction,
                joint_sensors=args.joint_sensors,
            )
            for b in bodies
            for o in offsets
            for s in seeds
        ]
        prepare_dir(args.out, "--out")
        prepare_dir(args.cache_dir, "--cache-dir")
    except (OlfcError, ValueError, OSError) as exc:
        log.error("stamp-sweep: error: %s", exc)
        return EXIT_BAD_INPUT
    try:
        rows, curves = [], []
        for cfg in tqdm(configs, desc="stamp sweep", disable=args.no_progress):
            cal_dir = args.out / f"calibration_body{cfg.body_seed}"
            if not (cal_dir / "calibration.json").exists():
                run_calibration(
                    CalibrateConfig(seed=seeds[0], body_seed=cfg.body_seed, width=cfg.width, height=cfg.height),
                    cal_dir,
                    progress=not args.no_progress,
                )
            run_dir = args.out / f"body{cfg.body_seed}_offset{cfg.marker_offset_mm:+.0f}mm"
            if len(seeds) > 1:
                run_dir = run_dir.with_name(run_dir.name + f"_seed{cfg.seed}")
            m = run_task(cfg, run_dir, cal_dir / "calibration.json", progress=False, cache_dir=args.cache_dir)
            curves.append(_padded_curves(m, cfg.approach_steps + 1))
            rows.append(
                {"body_seed": cfg.body_seed, "marker_offset_mm": cfg.marker_offset_mm, "seed": cfg.seed}
                | summarise_run(m)
            )
    except (OlfcError, ValueError, OSError) as exc:
        return failed("stamp-sweep", args.out, exc)
    flags = ("body_seed", "marker_offset_mm", "seed", "aborted", "imprint_goal_met", "final_after_le_before")
    keys = [k for k in rows[0] if k not in flags]
    imprint = _imprint_errors(rows)
    summary = {
        "runs": rows,
        "median": {k: _median(rows, k) for k in keys},
        "imprint_within_2mm": int(np.sum(imprint <= 2.0)),
        "imprint_goal_met": int(sum(bool(r["imprint_goal_met"]) for r in rows)),
        "no_imprint": int(np.sum(np.isnan(imprint))),
        "after_sum_below_before": (
            None
            if args.no_learning
            else int(sum(r["approach_sum_after_mm"] < r["approach_sum_before_mm"] for r in rows))
        ),
        **({} if args.no_learning else curve_summary(curves)),
        "stray_free_before": int(sum(r["before_stray_contact_s"] == 0 for r in rows)),
        "stray_free_after": None if args.no_learning else int(sum(r.get("after_stray_contact_s") == 0 for r in rows)),
        "final_after_le_before": None if args.no_learning else int(sum(bool(r["final_after_le_before"]) for r in rows)),
        "n_runs": len(rows),
        "config": vars(args) | {"out": str(args.out), "cache_dir": str(args.cache_dir)},
        "runtime_s": record.runtime_s,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    summary = record.write(summary, config=summary["config"])
    _plot(rows, args.out / "sweep.png", learning=not args.no_learning)
    med = summary["median"]
    print(
        f"{len(rows)} runs: imprint centre median {med['imprint_center_error_mm']:.1f} mm "
        f"({summary['imprint_within_2mm']} within 2 mm, {summary['imprint_goal_met']} meeting the goal with a firm "
        f"press, {summary['no_imprint']} without contact); "
        + (
            ""
            if args.no_learning
            else f"approach error sum before/after median {med['approach_sum_before_mm']:.0f}/"
            f"{med['approach_sum_after_mm']:.0f} mm, after < before in {summary['after_sum_below_before']}, "
            f"after <= before at every step in {summary.get('runs_every_step_after_le_before')}; "
        )
        + f"no stray contact before/after learning in {summary['stray_free_before']}/{summary['stray_free_after']}; "
        f"body time median before {_fmt(med['before_body_time_s'])} s, after {_fmt(med.get('after_body_time_s'))} s, "
        f"learning {_fmt(med.get('learning_body_time_s'))} s; "
        + ("" if args.no_learning else f"final after <= before in {summary['final_after_le_before']}; ")
        + f"{summary['runtime_s']:.0f} s -> {args.out / 'metrics.json'}"
    )
    return 0


def _plot(rows: list[dict], path: Path, learning: bool) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    seeds = len({r.get("seed") for r in rows}) > 1
    labels = [f"b{r['body_seed']}\n{r['marker_offset_mm']:+.0f}" + (f"\ns{r['seed']}" if seeds else "") for r in rows]
    x = np.arange(len(rows))
    axes[0].bar(x - 0.2, [r["approach_sum_before_mm"] for r in rows], 0.4, label="before learning")
    if learning:
        axes[0].bar(x + 0.2, [r["approach_sum_after_mm"] for r in rows], 0.4, label="after learning")
    axes[0].set(xticks=x, xticklabels=labels, ylabel="Σ approach error [mm]", title="approach (body / offset mm)")
    axes[0].legend()
    axes[1].bar(x, _imprint_errors(rows), color="gray")
    axes[1].axhline(2.0, color="r", ls="--", label="goal 2 mm")
    axes[1].set(xticks=x, xticklabels=labels, ylabel="imprint centre error [mm]", title="imprint (final run)")
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(sweep_main())
