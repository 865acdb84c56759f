"""`all`: every experiment of the product into one folder, with `report.md`.

report.md holds one table "paper finding → what we measured → reproduced: yes / partly / no"; the
verdicts are computed from the metrics by the rules written next to each row, never typed in.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.experiments import bench, bfc, hysteresis, losses, quantitative, situations, structures
from olfc.experiments.common import check_design, design_field
from olfc.experiments.harness import Run

__all__ = ["AllConfig", "run"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AllConfig:
    seed: int = field(default=0, metadata={"help": "seed of every experiment"})
    body_seed: int = field(default=0, metadata={"help": "seed of the simulated body's manufacturing errors"})
    target_deg: str = field(default="30,-30,30,-60,30", metadata={"help": "θ_ref 'S-r,S-p,S-y,E-p,E-y' [deg]"})
    cache_dir: str = field(default="runs/cache", metadata={"help": "where pretrained networks are cached"})
    stamp_metrics: str = field(
        default="runs/stamp_task/metrics.json",
        metadata={"help": "metrics.json of a `stamp-task` run (shown with finding 8; read if it exists)"},
    )
    sweep_metrics: str = field(
        default="runs/stamp_sweep/metrics.json",
        metadata={"help": "metrics.json of a `stamp-sweep` run: the verdict of finding 8 (read if it exists)"},
    )
    benchmark_metrics: str = field(
        default="runs/benchmark/metrics.json",
        metadata={"help": "metrics.json of `olfc-experiment benchmark`: its table in report.md (read if it exists)"},
    )
    design: str = design_field()

    def __post_init__(self) -> None:
        check_design(
            self.design, default_only="the paper's findings are about the left arm (the stamp task among them)"
        )


def _yn(ok: bool, partly: bool = False) -> str:
    return "yes" if ok else ("partly" if partly else "no")


def _fmt(values, n=6) -> str:
    return " / ".join(f"{v:.1f}" for v in list(values)[:n])


def run(config: AllConfig, out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    record = Run("all", config, out_dir)
    common = {"seed": config.seed, "body_seed": config.body_seed, "cache_dir": config.cache_dir}
    tgt = {"target_deg": config.target_deg}
    steps = [
        (
            "hysteresis",
            hysteresis.run,
            hysteresis.HysteresisConfig(seed=config.seed, body_seed=config.body_seed, cache_dir=config.cache_dir),
        ),
        ("bfc", bfc.run, bfc.BFCConfig(**common, **tgt)),
        ("structures", structures.run, structures.StructuresConfig(**common, **tgt)),
        ("losses", losses.run, losses.LossesConfig(**common, **tgt)),
        ("situations", situations.run, situations.SituationsConfig(**common, **tgt)),
        ("quantitative", quantitative.run, quantitative.QuantitativeConfig(**common)),
        ("bench", bench.run, bench.BenchConfig(**common)),
    ]
    results = {}
    for name, fn, cfg in steps:
        if progress:
            log.info("== %s", name)
        results[name] = fn(cfg, out_dir / name, progress)
    import json

    for key, path in (
        ("stamp", config.stamp_metrics),
        ("sweep", config.sweep_metrics),
        ("benchmark", config.benchmark_metrics),
    ):
        if Path(path).is_file():
            results[key] = json.loads(Path(path).read_text())
            results[key]["_path"] = str(path)
    report = _report(results)
    (out_dir / "report.md").write_text(report)
    metrics = {
        "parts": {k: f"{k}/metrics.json" for k in results},
    }
    metrics = record.write(metrics)
    return metrics


def _report(r: dict) -> str:
    h, b, s, lo, si, q, be = (
        r[k] for k in ("hysteresis", "bfc", "structures", "losses", "situations", "quantitative", "bench")
    )
    ep, sr = h["joints"]["E-p"], h["joints"]["S-r"]
    rows = []
    ok1 = (
        ep["loop_width_deg"] > 2
        and sr["loop_width_deg"] > 1
        and max(ep["cycle_spread_deg"], sr["cycle_spread_deg"]) < 0.5
    )
    rows.append(
        (
            "1. hysteresis exists, differs by joint, reproducible",
            f"loop E-p {ep['loop_width_deg']:.1f}°, S-r {sr['loop_width_deg']:.1f}°; cycle spread "
            f"{ep['cycle_spread_deg']:.3f}° / {sr['cycle_spread_deg']:.3f}°",
            _yn(ok1 and abs(ep["loop_width_deg"] - sr["loop_width_deg"]) >= 1),
            "yes if loops > 2°/1°, differ ≥ 1°, spread < 0.5°",
        )
    )
    bb, ba = np.array(b["before"]["mean_deg"]), np.array(b["after"]["mean_deg"])
    ratio = b["ratio_trial0_after_over_before"]
    faster = bool(np.mean(ba[1:4]) < np.mean(bb[1:4]))
    rows.append(
        (
            "2. trained JMM halves the N_trial=0 error, converges faster; both need many trials",
            f"t0 {bb[0]:.1f} → {ba[0]:.1f}° (ratio {ratio:.2f}); t1..3 mean {np.mean(bb[1:4]):.1f} → "
            f"{np.mean(ba[1:4]):.1f}°; t10 {bb[-1]:.1f} / {ba[-1]:.1f}°",
            _yn(ratio < 0.7 and faster, ratio < 0.9 or faster),
            "yes if ratio < 0.7 and t1..3 lower",
        )
    )
    A, B = s["A"], s["B"]
    a_after, b_after = np.array(A["after"]["mean_deg"]), np.array(B["after"]["mean_deg"])
    a_bef, b_bef = np.array(A["before"]["mean_deg"]), np.array(B["before"]["mean_deg"])
    both_better = a_after[1:6].mean() < a_bef[1:6].mean() and b_after[1:6].mean() < b_bef[1:6].mean()
    b_faster = b_after[1:6].mean() < a_after[1:6].mean()
    b_quick = B["episodes_to_converge"] is not None and B["episodes_to_converge"] <= 3
    rows.append(
        (
            "3. during learning Type B converges within a few episodes; after learning both converge far better "
            "than before; Type B faster than A",
            f"A t0..5 before {_fmt(a_bef)} / after {_fmt(a_after)}; B before {_fmt(b_bef)} / after "
            f"{_fmt(b_after)}; B episodes to ≤ 2°: {B['episodes_to_converge']}",
            _yn(both_better and b_faster and b_quick, sum([both_better, b_faster, b_quick]) >= 2),
            "yes if B reaches ≤ 2° within 3 learning episodes, both after < before (mean t1..5) and B < A; "
            "partly if two of the three hold",
        )
    )
    for key, reading in (("noise", "noise on the stored Δl"), ("noise_command", "noise on the executed command")):
        if key in A and key in B:
            an, bn = np.array(A[key]["after"]["mean_deg"]), np.array(B[key]["after"]["mean_deg"])
            a_deg = an[1:6].mean() - a_after[1:6].mean()
            b_deg = bn[1:6].mean() - b_after[1:6].mean()
            rows.append(
                (
                    f"4. 0–5 mm noise degrades Type A markedly, not Type B ({reading})",
                    f"mean t1..5 change with noise: A {a_deg:+.1f}°, B {b_deg:+.1f}°",
                    _yn(a_deg > 2 and abs(b_deg) < 1, a_deg > b_deg + 1 and abs(b_deg) < 2),
                    "yes if A +> 2° and |B| < 1°; partly if A degrades ≥ 1° more than B and |B| < 2°",
                )
            )
    l0, l1, l2 = (np.array(lo[k]["mean_deg"]) for k in ("L0", "L1", "L2"))
    f0, f1, f2 = (np.array(lo[k]["tension_norm_N"]) for k in ("L0", "L1", "L2"))
    m0, m1, m2 = l0[1:].mean(), l1[1:].mean(), l2[1:].mean()
    order = m0 <= m2 + 0.1 and m2 <= m1 + 0.1 and m0 < m1  # 0.1° margins: ties count as ordered
    rise1 = f1[-1] - f1[1] > 0.1 * f1[1]
    flat2 = abs(f2[-1] - f2[1]) <= 0.1 * f2[1]
    tension = rise1 and flat2
    rows.append(
        (
            "5. L1, L2 less accurate than L0, L2 better than L1; ‖f‖ rises with L1, flat with L2",
            f"mean t1..5: L0 {l0[1:].mean():.1f}, L1 {l1[1:].mean():.1f}, L2 {l2[1:].mean():.1f}°; ‖f‖ t1→t5: "
            f"L0 {f0[1]:.0f}→{f0[-1]:.0f}, L1 {f1[1]:.0f}→{f1[-1]:.0f}, L2 {f2[1]:.0f}→{f2[-1]:.0f} N",
            _yn(order and tension, order or tension),
            "yes if L0 ≤ L2 ≤ L1 (0.1° margins, L0 < L1), L1's ‖f‖ rises by > 10 % from t1 to the last trial and "
            "L2's stays within ± 10 % (flat); partly if either the order or the tension pattern holds",
        )
    )
    bef, lea, pay, ben = (np.array(si[k]["mean_deg"]) for k in ("before", "learned", "payload", "bent"))
    worse0 = pay[0] > lea[0] and ben[0] > lea[0]
    still_faster = pay[1:].mean() < bef[1:].mean() and ben[1:].mean() < bef[1:].mean()
    rows.append(
        (
            "6. payload / bent torso worsen N_trial=0 but still converge faster than before learning",
            f"t0 learned {lea[0]:.1f}, payload {pay[0]:.1f}, bent {ben[0]:.1f}°; mean t1..5 before "
            f"{bef[1:].mean():.1f}, payload {pay[1:].mean():.1f}, bent {ben[1:].mean():.1f}°",
            _yn(worse0 and still_faster, worse0 or still_faster),
            "yes if both hold",
        )
    )
    n1b, n1a = np.array(q["before"]["n1_mean_deg"]), np.array(q["after"]["n1_mean_deg"])
    n5b, n5a = np.array(q["before"]["n5_mean_deg"]), np.array(q["after"]["n5_mean_deg"])
    rows.append(
        (
            "7. over 5 random targets, N_trial=1 lower after learning for every target; N_trial=5 similar",
            f"N1 before {_fmt(n1b, 5)} / after {_fmt(n1a, 5)}; N5 before {_fmt(n5b, 5)} / after {_fmt(n5a, 5)}",
            _yn(
                bool(np.all(n1a < n1b)) and abs(np.mean(n5a) - np.mean(n5b)) <= 1.0,
                bool(np.mean(n1a) < np.mean(n1b)),
            ),
            "yes if every target's N1 is lower after learning and the mean N5 differs by ≤ 1°; partly if the mean "
            "N1 is lower",
        )
    )
    rows.append(_stamp_row(r.get("stamp"), r.get("sweep")))
    lines = [
        "# OLFC reproduction report",
        "",
        "Generated by `olfc-experiment all`; every figure comes from the metrics.json in the sub-folders.",
        "",
        "| paper finding | what we measured | reproduced | rule |",
        "|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |" for row in rows]
    if "benchmark" in r:
        from olfc.experiments.benchmark_report import goal_lines, summary_rows

        lines += [
            "",
            f"## Benchmark over bodies and targets (`{r['benchmark']['_path']}`, plain commands)",
            "",
            *goal_lines(r["benchmark"]),
            "",
            *summary_rows(r["benchmark"]),
        ]
    lines += [
        "",
        "## Variants beyond the paper (structures, after learning, mean error t0..t10, deg)",
        "",
        "| variant | after t0..t10 | peak tension N | never worse than BFC | peak ≤ BFC |",
        "|---|---|---|---|---|",
    ]
    lines.append(f"| BFC | {_fmt(s['BFC']['mean_deg'], 11)} | {s['BFC']['peak_tension_N']:.0f} | — | — |")
    for v in s:
        if isinstance(s[v], dict) and "after" in s[v] and v != "BFC":
            lines.append(
                f"| {v} | {_fmt(s[v]['after']['mean_deg'], 11)} | {s[v]['after']['peak_tension_N']:.0f} | "
                f"{s[v]['never_worse_than_BFC']} | {s[v]['peak_tension_at_or_below_BFC']} |"
            )
    lines += [
        "",
        f"Bench: Type B solve {be['type_b_solve_ms']:.2f} ms, online update {be['online_update_ms']:.2f} ms, "
        f"BFC step {be['bfc_step_ms']:.3f} ms (medians over {be['calls']} calls).",
        "",
        "Plots: "
        + ", ".join(f"`{k}/{k}.png`" for k in ("bfc", "structures", "losses", "situations", "quantitative"))
        + ", `hysteresis/hysteresis_loops.png`.",
        "",
    ]
    return "\n".join(lines)


def _stamp_row(m: dict | None, sweep: dict | None = None) -> tuple[str, str, str, str]:
    """Finding 8: the verdict from a `stamp-sweep` (curves padded to equal length over its runs); the single
    `stamp-task` run is shown next to it."""
    name = "8. stamp task: error per step converges better after learning; placement not exact"
    rule = (
        "over the stamp sweep (curves padded to equal length): yes if the median after curve ≤ the median before "
        "curve at every step from 1 and at least half of the runs are at or below their before curve at every "
        "step; partly if the median after curve is at or below before on most steps"
    )
    single = ""
    if m is not None:
        imp = m.get("imprint", {})
        ce = imp.get("center_error_mm")
        a = [v for v in (m.get("after") or {}).get("position_error_mm", []) if v is not None]
        b = [v for v in (m.get("before") or {}).get("position_error_mm", []) if v is not None]
        single = (
            f"single run (`{m.get('_path', '')}`): before {_fmt(b, 16)} mm; after {_fmt(a, 16)} mm; imprint centre "
            f"{'n/a' if ce is None else f'{ce:.1f}'} mm. "
        )
    if sweep is None or "median_curve_after_mm" not in sweep:
        return name, single + "no stamp-sweep metrics found (run `stamp-sweep`)", "no", rule
    B = np.array([np.nan if v is None else v for v in sweep["median_curve_before_mm"]], float)
    A = np.array([np.nan if v is None else v for v in sweep["median_curve_after_mm"]], float)
    ok = (A[1:] <= B[1:] + 1e-9) | np.isnan(A[1:]) | np.isnan(B[1:])
    runs_ok, n = sweep["runs_every_step_after_le_before"], sweep["n_runs"]
    text = (
        single + f"sweep (`{sweep.get('_path', '')}`, {n} runs): median after ≤ before at {int(ok.sum())} of "
        f"{ok.size} steps; {runs_ok} of {n} runs at or below before at every step"
    )
    return name, text, _yn(bool(ok.all()) and runs_ok >= n / 2, bool(ok.mean() > 0.5)), rule
