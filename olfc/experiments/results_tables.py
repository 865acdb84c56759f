"""The OLFC results as Markdown tables: README's paper table from report.md, the experiments' tables from metrics.json.

Each function takes what a run wrote (report.md text or a metrics.json dict) and returns the table's lines;
`olfc.experiments.docs_tables` puts them into the docs. Figures as in report.md: errors [deg] with one
decimal, tensions [N] without, timings [ms] with two.
"""

from __future__ import annotations

import re

__all__ = [
    "VERDICTS",
    "bench_table",
    "finding2_table",
    "paper_table",
    "parse_report",
    "structures_columns",
    "structures_table",
]

#: The verdicts of report.md.
VERDICTS = ("yes", "partly", "no")


def _cells(row: str) -> list[str]:
    """The cells of a Markdown table row; `\\|` is a pipe inside a cell."""
    inner = row.strip().removeprefix("|").removesuffix("|")
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner)]


def _escape(cell: str) -> str:
    return str(cell).replace("|", "\\|")


def parse_report(text: str) -> list[dict]:
    """The findings of a report.md (`olfc-experiment all`): [{finding, measured, verdict, rule}] in order."""
    lines = text.splitlines()
    try:
        head = next(i for i, line in enumerate(lines) if line.startswith("| paper finding |"))
    except StopIteration:
        raise ValueError("no '| paper finding | ...' table in the report") from None
    rows = []
    for line in lines[head + 2 :]:
        if not line.startswith("|"):
            break
        cells = _cells(line)
        # a report written without escaping the pipes of a rule ("|B| < 1°") has more cells: the verdict is the
        # first verdict word from the third cell on
        at = next((i for i in range(2, len(cells)) if cells[i] in VERDICTS), None)
        if at is None:
            raise ValueError(f"a report row needs a verdict in {VERDICTS} from its third cell on: {line!r}")
        measured, rule = " | ".join(cells[1:at]), " | ".join(cells[at + 1 :])
        rows.append({"finding": cells[0], "measured": measured, "verdict": cells[at], "rule": rule})
    return rows


def paper_table(report: str, source: str = "runs/all/report.md") -> list[str]:
    """README's "reproducing the paper" table: finding, verdict, what was measured (rules stay in report.md)."""
    rows = parse_report(report)
    counts = {v: sum(r["verdict"] == v for r in rows) for v in VERDICTS}
    lines = [
        f"From `{source}` (`olfc-experiment all`); each verdict follows the rule written next to it there. "
        f"Reproduced: {counts['yes']} yes, {counts['partly']} partly, {counts['no']} no.",
        "",
        "| paper finding | reproduced | what we measured |",
        "|---|---|---|",
    ]
    lines += [f"| {_escape(r['finding'])} | {r['verdict']} | {_escape(r['measured'])} |" for r in rows]
    return lines


def _f(values, k: int, digits: int = 1) -> str:
    v = values[k] if values is not None and k < len(values) else None
    return "—" if v is None else f"{v:.{digits}f}"


#: Labels of the structures table; other variants are shown by name.
_STRUCTURE_LABELS = {"BFC": "BFC (geometric)", "A": "A (paper)", "B": "B (paper)"}
_TRIALS = (0, 1, 2, 5, 10)


def structures_table(m: dict, source: str = "runs/all/structures/metrics.json") -> list[str]:
    """Mean error [deg] after learning at N_trial = 0 / 1 / 2 / 5 / 10, peak tension [N] and, where measured,
    the error at t5 with 0–5 mm noise on the stored Δl, per controller of a `structures` run."""
    c = m.get("config", {})
    dither = f", dithered settling {c['dither_deg']:g}°" if c.get("dither_deg") else ""
    lines = [
        f"From `{source}` (`olfc-experiment structures`, seed {m.get('seed')}, body seed {m.get('body_seed')}, "
        f"θ_ref = ({c.get('target_deg', '?')})°{dither}):",
        "",
        "| controller | t0 | t1 | t2 | t5 | t10 | peak N | with 0–5 mm noise, t5 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    bfc = m["BFC"]
    rows = [("BFC", bfc["mean_deg"], bfc["peak_tension_N"], None)]
    for name, res in m.items():
        if name != "BFC" and isinstance(res, dict) and "after" in res:
            noise = (res.get("noise") or {}).get("after", {}).get("mean_deg")
            rows.append((name, res["after"]["mean_deg"], res["after"]["peak_tension_N"], noise))
    for name, mean, peak, noise in rows:
        cells = [_f(mean, k) for k in _TRIALS]
        lines.append(f"| {_STRUCTURE_LABELS.get(name, name)} | {' | '.join(cells)} | {peak:.0f} | {_f(noise, 5)} |")
    return lines


def _controllers(m: dict) -> dict[str, tuple[list, float]]:
    """name -> (mean error after learning [deg] per trial, peak tension [N]) of a `structures` run, BFC first."""
    rows = {"BFC": (m["BFC"]["mean_deg"], m["BFC"]["peak_tension_N"])}
    for name, res in m.items():
        if name != "BFC" and isinstance(res, dict) and "after" in res:
            rows[name] = (res["after"]["mean_deg"], res["after"]["peak_tension_N"])
    return rows


def _setup_label(m: dict) -> str:
    c = m.get("config", {})
    return f"body seed {m.get('body_seed')}, θ_ref ({c.get('target_deg', '?')})°"


def structures_columns(runs: list[dict], sources: tuple[str, ...] = ()) -> list[str]:
    """Several `structures` runs side by side: per controller and run, the mean error after learning at
    t1 / t2 / t5 / t10 [deg] and the peak tension [N] ("—" where a run has no such controller)."""
    tables = [_controllers(m) for m in runs]
    names = list(dict.fromkeys(n for t in tables for n in t))
    lines = [
        "From " + ", ".join(f"`{s}`" for s in sources) + " (`olfc-experiment structures`):",
        "",
        "| controller | " + " | ".join(f"{_setup_label(m)}: t1 / t2 / t5 / t10, peak" for m in runs) + " |",
        "|---" * (len(runs) + 1) + "|",
    ]
    for name in names:
        cells = []
        for t in tables:
            if name not in t:
                cells.append("—")
                continue
            mean, peak = t[name]
            cells.append(" / ".join(_f(mean, k) for k in _TRIALS[1:]) + f", {peak:.0f} N")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


#: The timings of `bench` [ms] and their goals.
_BENCH_ROWS = (
    ("type_b_solve_ms", "Type B solve (Δl for one step)", "≤ 2 ms"),
    ("type_b_tension_solve_ms", "Type B solve with the tensions as input (B_tension)", "—"),
    ("online_update_ms", "online update (one learner update)", "—"),
    ("type_a_step_ms", "Type A step", "—"),
    ("bfc_step_ms", "BFC step (geometric)", "—"),
)


def bench_table(m: dict, source: str = "runs/all/bench/metrics.json") -> list[str]:
    """The medians of `bench` [ms] with their goals; timings depend on the machine and its load."""
    lines = [
        f"From `{source}` (`olfc-experiment bench`, medians over {m.get('calls', '?')} calls, "
        f"{m.get('torch_threads', '?')} torch thread(s)):",
        "",
        "| timing | median [ms] | goal |",
        "|---|---|---|",
    ]
    for key, label, goal in _BENCH_ROWS:
        if m.get(key) is not None:
            met = "" if goal == "—" else (": met" if m[key] <= float(goal.split()[1]) else ": not met")
            lines.append(f"| {label} | {m[key]:.2f} | {goal}{met} |")
    return lines


def _body_label(config: dict) -> str:
    from olfc.experiments.bfc import BFCConfig

    d, parts = BFCConfig(), []
    friction, site, samples = config["friction_scale"], config["site_error_mm"], config["self_body_samples"]
    if friction != d.friction_scale:
        parts.append("no joint friction" if friction == 0 else f"friction ×{friction:g}")
    if site != d.site_error_mm:
        parts.append(f"site error {site:g} mm")
    if samples != d.self_body_samples:
        parts.append(f"{samples} self-body samples instead of {d.self_body_samples}")
    default = f"default (friction ×{d.friction_scale:g}, site error {d.site_error_mm:g} mm)"
    return ", ".join(parts) or default


def finding2_table(runs: list[dict], sources: tuple[str, ...] = ()) -> list[str]:
    """One row per `bfc` run: the body, ratio of the N_trial = 0 error after / before training the JMM on the
    body's data, the held-out sensor fit [mm] before → after, and the last-trial error [deg] before / after."""
    seeds = sorted({m["body_seed"] for m in runs})
    lines = [
        "From "
        + ", ".join(f"`{s}`" for s in sources)
        + " (`olfc-experiment bfc`, body seed "
        + ", ".join(map(str, seeds))
        + "):",
        "",
        "| body | ratio | fit [mm] | t_last before / after [deg] |",
        "|---|---|---|---|",
    ]
    for m in runs:
        j = m["jmm"]
        lines.append(
            f"| {_body_label(m['config'])} | {m['ratio_trial0_after_over_before']:.2f} | "
            f"{j['sensor_fit_before_mm_rms']:.1f} → {j['sensor_fit_after_mm_rms']:.1f} | "
            f"{m['before']['mean_deg'][-1]:.1f} / {m['after']['mean_deg'][-1]:.1f} |"
        )
    return lines
