"""The benchmark's results page, generated from its `metrics.json` (never typed by hand).

`python -m olfc.experiments.benchmark_report runs/benchmark/metrics.json --out docs/benchmark.md`
(`make docs`) rewrites the page; `olfc-experiment benchmark` writes the same page as `benchmark.md`
next to its metrics, and `olfc-experiment all` puts its summary table into `report.md`. The page of
the default design ends with one generated block per other shipped design (`design_summary`, kind
`benchmark-summary` of `olfc.experiments.docs_tables`), read from `runs/benchmark_NAME/metrics.json`.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from olfc.log import add_verbosity_options, apply_verbosity

__all__ = ["design_summary", "goal_lines", "other_designs_section", "render_page", "summary_rows"]

_DEFAULT_DESIGN = "left_arm"  # metrics written before the design option hold no `design`

log = logging.getLogger(__name__)

_TRIALS = (1, 2, 5, 10)


def _f(v, fmt="{:.2f}") -> str:
    return "—" if v is None else fmt.format(v)


def _curve(mean, k) -> str:
    return _f(mean[k]) if k < len(mean) and mean[k] is not None else "—"


def summary_rows(m: dict) -> list[str]:
    """Markdown rows of the summary table: one per controller, setup-averaged."""
    s = m["summary"]
    head = " | ".join(f"t{k}" for k in _TRIALS)
    lines = [
        f"| controller | never worse than BFC | peak ≤ 1.05 × BFC | mean error {head} [deg] | "
        "trials to ≤ 1° (median) | learning episodes to ≤ 2° (median) |",
        "|---" * (5 + len(_TRIALS)) + "|",
    ]
    for name, row in s.items():
        if not isinstance(row, dict):
            continue
        label = f"**{name}** (default learned)" if name == s["default_learned"] else name
        if name == "oracle":
            label = "oracle (simulation only: one-step foresight)"
        mean = row["mean_deg"]
        cells = " | ".join(_curve(mean, k) for k in _TRIALS)
        lines.append(
            f"| {label} | {row['never_worse_setups']}/{row['n_setups']} | {row['tension_ok_setups']}/{row['n_setups']} "
            f"| {cells} | {_f(row['trials_to_1deg_median'], '{:.1f}')} | "
            f"{_f(row['learn_episodes_to_converge_median'], '{:.1f}')} |"
        )
    return lines


def setup_rows(m: dict) -> list[str]:
    """Markdown rows per setup and controller: errors at t1/t2/t5/t10 and peak tension."""
    lines = [
        "| body | θ_ref [deg] | controller | " + " | ".join(f"t{k}" for k in _TRIALS) + " | peak [N] | stops |",
        "|---" * (5 + len(_TRIALS)) + "|",
    ]
    for s in m["setups"]:
        target = ", ".join(f"{v:.0f}" for v in s["target_deg"])
        for name, row in s["controllers"].items():
            cells = " | ".join(_curve(row["mean_deg"], k) for k in _TRIALS)
            lines.append(
                f"| {s['body_seed']} | ({target}) | {name} | {cells} | {row['peak_tension_N']:.0f} "
                f"| {len(row['stops'])} |"
            )
    return lines


def goal_lines(m: dict) -> list[str]:
    """The goals of the default learned controller, each with met / not met and the figures."""
    s = m["summary"]
    name = s["default_learned"]
    me, ref = s[name], s["BFC"]
    n = me["n_setups"]
    t2_me, t2_ref = me["mean_deg"][2], ref["mean_deg"][2]
    ratio = t2_me / t2_ref if t2_ref else float("nan")
    out = [
        f"- Never worse than BFC (mean error ≤ BFC's + 0.1° at every N_trial = 1..10): "
        f"{me['never_worse_setups']} of {n} setups: **{'met' if me['never_worse_setups'] == n else 'not met'}**.",
        f"- Peak tension ≤ 1.05 × BFC's: {me['tension_ok_setups']} of {n} setups: "
        f"**{'met' if me['tension_ok_setups'] == n else 'not met'}**.",
        f"- Setup-averaged error at N_trial = 2 at most half of BFC's: {t2_me:.2f}° against {t2_ref:.2f}° "
        f"(ratio {ratio:.2f}): **{'met' if ratio <= 0.5 else 'not met'}**.",
    ]
    short = s.get(f"{name}@{m['config']['moonshot_episodes']}")
    if short is not None:
        t2 = short["mean_deg"][2]
        out.append(
            f"- Moonshot, ≤ 1° at N_trial = 2 after ≤ {m['config']['moonshot_episodes']} learning episodes: "
            f"{t2:.2f}° (setup average): **{'met' if t2 <= 1.0 else 'not met'}**."
        )
    return out


def _design(m: dict) -> str:
    return m["config"].get("design", _DEFAULT_DESIGN)


def _command(m: dict, source: str) -> str:
    design = _design(m)
    flag = "" if design == _DEFAULT_DESIGN else f" --design {design}"
    return f"olfc-experiment benchmark{flag} --out {Path(source).parent}"


def design_summary(m: dict, source: str) -> list[str]:
    """The goals and the summary table of one design's benchmark run (a generated block of the benchmark page)."""
    c = m["config"]
    return [
        f"Design `{_design(m)}`, from `{source}` (`{_command(m, source)}`: body seeds {c['body_seeds']}, "
        f"targets {c['targets'] or 'the design default'}, {c['learn_episodes']} learning episodes × 5 trials, "
        f"{c['eval_starts']} evaluation starts × {c['trials']} trials); {len(m['setups'])} setups, runtime "
        f"{m['runtime_s'] / 60:.1f} min.",
        "",
        *goal_lines(m),
        "",
        *summary_rows(m),
    ]


def other_designs_section() -> list[str]:
    """A section with one generated block per shipped design other than the default (`make docs` fills them)."""
    from olfc.design import designs

    others = designs()[1:]
    if not others:
        return []
    lines = [
        "## Other designs",
        "",
        "The same benchmark on the other shipped designs ([designs](designs.md)), with each design's default "
        "targets; `make docs` fills each block from its run.",
        "",
    ]
    for name in others:
        source = f"benchmark_{name}/metrics.json"
        lines += [
            f"<!-- generated: benchmark-summary {source} -->",
            f"Not generated yet: run `olfc-experiment benchmark --design {name} --out runs/benchmark_{name}`, "
            "then `make docs`.",
            "<!-- generated: end -->",
            "",
        ]
    return lines


def render_page(
    m: dict, source: str = "runs/benchmark/metrics.json", title: str = "Benchmark: learned controllers against BFC"
) -> str:
    """The whole results page as Markdown."""
    c = m["config"]
    n_setups = len(m["setups"])
    design = _design(m)
    joints = "five joints" if design == _DEFAULT_DESIGN else f"joints of the `{design}` design"
    default_targets = "θ_0 and two drawn from the start box" if design == _DEFAULT_DESIGN else "the design's default"
    lines = [
        f"# {title} with plain commands",
        "",
        f"Generated from `{source}` by `python -m olfc.experiments.benchmark_report` (`make docs`); "
        f"do not edit by hand. Command: `{_command(m, source)}` "
        f"(body seeds {c['body_seeds']}, targets {c['targets'] or default_targets}, "
        f"seed {c['seed']}, {c['learn_episodes']} learning episodes × 5 trials, {c['eval_starts']} evaluation "
        f"starts × {c['trials']} trials, dither {c['dither_deg']}°); {n_setups} setups, runtime "
        f"{m['runtime_s'] / 60:.1f} min.",
        "",
        f"Error = ‖θ_ref − θ‖₂ over the {joints} after N_trial feedback commands, mean over the evaluation "
        "starts, then over the setups. N_trial = 0 is the geometric feed-forward move (the same for every "
        "controller). The oracle tries its commands on the simulated body before it sends them "
        f"({c['oracle_rollouts']} rollouts per step, {c['oracle_starts']} starts): perfect one-step foresight, "
        "a greedy search rather than a proven bound, and not a controller a robot could run. `NAME@k` is NAME "
        "after only k learning episodes.",
        "",
        "## Goals of the default learned controller",
        "",
        *goal_lines(m),
        "",
        "## Summary over the setups",
        "",
        *summary_rows(m),
        "",
        "## Per setup",
        "",
        *setup_rows(m),
        "",
        "The run also writes `benchmark.png` (one panel per setup) next to its `metrics.json`.",
        "",
        *(other_designs_section() if _design(m) == _DEFAULT_DESIGN else []),
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write the benchmark results page from a benchmark metrics.json.")
    parser.add_argument("metrics", type=Path, nargs="?", default=Path("runs/benchmark/metrics.json"))
    parser.add_argument("--out", type=Path, default=Path("docs/benchmark.md"), help="page to write")
    parser.add_argument("--title", default="Benchmark: learned controllers against BFC", help="page title")
    add_verbosity_options(parser)
    args = parser.parse_args(argv)
    apply_verbosity(args)
    try:
        m = json.loads(args.metrics.read_text())
        page = render_page(m, str(args.metrics), args.title)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        log.error("benchmark_report: error: no benchmark metrics.json at %s: %s", args.metrics, exc)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(page)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
