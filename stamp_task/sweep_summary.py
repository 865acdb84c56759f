"""The summary of a `stamp-sweep`: per-run figures from each run's metrics, medians, counts, the plot.

Per run (`summarise_run`, units mm, N, s): the approach error summed over the steps before and after learning,
the fraction of steps where after ≤ before, the final approach errors, the imprint (centre error, peak force,
coverage, smear), the stray marks and the body time and command count of each phase. Over the runs
(`summarise_sweep`): medians of every figure, counts of runs meeting each goal, the median approach curves
(`curve_summary`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["curve_summary", "padded_curves", "plot_sweep", "summarise_run", "summarise_sweep", "summary_line"]


def _imprint_errors(rows: list[dict]) -> np.ndarray:
    """Imprint centre errors [mm] of the runs, NaN where the stamp made no contact."""
    return np.array([np.nan if r["imprint_center_error_mm"] is None else r["imprint_center_error_mm"] for r in rows])


def summarise_run(metrics: dict) -> dict:
    """Per-run figures from a `stamp-task` metrics dict (mm, N). Steps without a measurement are skipped."""
    before = metrics["before"]["position_error_mm"]
    after = metrics["after"]["position_error_mm"] if metrics.get("after") else []
    n = max(len(before), len(after))
    b, a = padded_curves(metrics, n)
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


def padded_curves(metrics: dict, n: int) -> tuple[np.ndarray, np.ndarray | None]:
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


def _fmt(v: float | None, digits: int = 0) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"


def _median(rows: list[dict], key: str) -> float | None:
    v = np.array([r[key] for r in rows if r.get(key) is not None], float)
    return float(np.median(v)) if v.size else None


def summarise_sweep(rows: list[dict], curves: list, learning: bool) -> dict:
    """The sweep's summary over its per-run `rows` (`summarise_run` with body_seed, marker_offset_mm, seed) and
    their padded approach `curves`: medians, goal counts and (with learning) the curve summary."""
    flags = ("body_seed", "marker_offset_mm", "seed", "aborted", "imprint_goal_met", "final_after_le_before")
    keys = [k for k in rows[0] if k not in flags]
    imprint = _imprint_errors(rows)
    return {
        "runs": rows,
        "median": {k: _median(rows, k) for k in keys},
        "imprint_within_2mm": int(np.sum(imprint <= 2.0)),
        "imprint_goal_met": int(sum(bool(r["imprint_goal_met"]) for r in rows)),
        "no_imprint": int(np.sum(np.isnan(imprint))),
        "after_sum_below_before": (
            int(sum(r["approach_sum_after_mm"] < r["approach_sum_before_mm"] for r in rows)) if learning else None
        ),
        **(curve_summary(curves) if learning else {}),
        "stray_free_before": int(sum(r["before_stray_contact_s"] == 0 for r in rows)),
        "stray_free_after": int(sum(r.get("after_stray_contact_s") == 0 for r in rows)) if learning else None,
        "final_after_le_before": int(sum(bool(r["final_after_le_before"]) for r in rows)) if learning else None,
        "n_runs": len(rows),
    }


def summary_line(summary: dict, learning: bool) -> str:
    """One line of the sweep's main figures (mm, s) from `summarise_sweep`'s dict."""
    med = summary["median"]
    return (
        f"{summary['n_runs']} runs: imprint centre median {_fmt(med['imprint_center_error_mm'], 1)} mm "
        f"({summary['imprint_within_2mm']} within 2 mm, {summary['imprint_goal_met']} meeting the goal with a firm "
        f"press, {summary['no_imprint']} without contact); "
        + (
            f"approach error sum before/after median {_fmt(med['approach_sum_before_mm'])}/"
            f"{_fmt(med['approach_sum_after_mm'])} mm, after < before in {summary['after_sum_below_before']}, "
            f"after <= before at every step in {summary.get('runs_every_step_after_le_before')}; "
            if learning
            else ""
        )
        + f"no stray contact before/after learning in {summary['stray_free_before']}/{summary['stray_free_after']}; "
        f"body time median before {_fmt(med['before_body_time_s'])} s, after {_fmt(med.get('after_body_time_s'))} s, "
        f"learning {_fmt(med.get('learning_body_time_s'))} s"
        + (f"; final after <= before in {summary['final_after_le_before']}" if learning else "")
    )


def plot_sweep(rows: list[dict], path: Path, learning: bool) -> None:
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
