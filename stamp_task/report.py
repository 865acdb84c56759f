"""The stamp task's and the vision's measured tables in docs/, generated from the tools' metrics.json.

The renderers of the generated blocks (see `olfc.experiments.docs_tables`) that read the outputs of
`stamp-calibrate`, `stamp-estimate`, `stamp-task` and `stamp-sweep`; `python -m stamp_task.report FILE...`
(`make docs`) rewrites the blocks of every kind, the olfc ones included. Units as in the metrics: mm, N,
s, deg, px; a figure a run did not record is shown as n/a.
"""

from __future__ import annotations

import json
from pathlib import Path

from olfc.experiments.docs_tables import KINDS as OLFC_KINDS
from olfc.experiments.docs_tables import Renderer
from olfc.experiments.docs_tables import main as docs_main

__all__ = ["KINDS", "main", "stamp_runs_table", "sweep_table", "vision_table"]


def _g(d: dict | None, *keys, default=None):
    """d[k0][k1]... or `default` where a level is missing or None."""
    for k in keys:
        if not isinstance(d, dict) or d.get(k) is None:
            return default
        d = d[k]
    return d


def _num(v, digits: int = 1, unit: str = "") -> str:
    return "n/a" if v is None else f"{v:.{digits}f}{unit}"


def vision_table(cal: dict, est: dict, sources: tuple[str, str]) -> list[str]:
    """Calibration errors against ground truth and the vision-only joint estimate, with their goals."""
    i, e, h = cal.get("intrinsics", {}), cal.get("extrinsics", {}), cal.get("hand_marker", {})
    c = est.get("config", {})
    frame = _num(est.get("frame_ms_median"), 0, " ms")
    parts = ", ".join(
        f"{name} {_num(est.get(key), 0)}"
        for name, key in (("render", "render_ms_median"), ("detect", "detect_ms_median"), ("IK", "ik_ms_median"))
    )
    median, p95 = est.get("joint_error_deg_median"), est.get("joint_error_deg_p95")
    frame_ok = est.get("frame_ms_median") is not None and est["frame_ms_median"] <= 30.0
    rows = [
        (
            "fx / fy relative error",
            f"{_num(_pct(i.get('fx_rel_error')), 3)} % / {_num(_pct(i.get('fy_rel_error')), 3)} %",
            "≤ 0.5 %",
        ),
        (
            "cx / cy error",
            f"{_num(i.get('cx_error_px'), 2)} / {_num(i.get('cy_error_px'), 2)} px (RMS reprojection "
            f"{_num(i.get('reprojection_rms_px'), 3)} px)",
            "≤ 2 px",
        ),
        (
            "camera pose error",
            f"{_num(e.get('position_error_mm'), 2)} mm / {_num(e.get('rotation_error_deg'), 3)}°",
            "≤ 2 mm / 0.2°",
        ),
        (
            "hand board offset error vs design",
            f"{_num(h.get('position_error_mm'), 1)} mm / "
            f"{_num(h.get('rotation_error_deg'), 2)}° (absorbs the body's link-length errors)",
            "—",
        ),
        ("muscle-length initial guess, median error", _num(est.get("init_error_deg_median"), 1, "°"), "—"),
        ("joint error median / p95 (valid frames)", f"{_num(median, 2, '°')} / {_num(p95, 2, '°')}", "≤ 1° / ≤ 3°"),
        ("max error of a valid frame", _num(est.get("max_valid_error_deg"), 2, "°"), "≤ 10°"),
        (
            "valid fraction",
            f"{_num(_pct(est.get('valid_fraction')), 0)} % of the {est.get('commanded', 'n/a')} "
            f"commanded postures (of {est.get('postures', 'n/a')})",
            "—",
        ),
        (
            "frame time median",
            f"{frame} ({parts}; rest: the muscle-length guess)",
            "≤ 30 ms" + ("" if frame_ok else ": not met"),
        ),
    ]
    return [
        f"From `{sources[0]}` (`stamp-calibrate`) and `{sources[1]}` (`stamp-estimate`; seed {est.get('seed')}, "
        f"body seed {est.get('body_seed')}, {c.get('width', '?')}x{c.get('height', '?')} px):",
        "",
        "| quantity | measured | goal |",
        "|---|---|---|",
        *[f"| {a} | {b} | {g} |" for a, b, g in rows],
    ]


def _pct(v):
    return None if v is None else 100.0 * v


def _curve(run: dict | None) -> str:
    """The approach error per step [mm] (a held step repeats the last value; a step without a value is left out)."""
    shown = [v for v in _g(run, "position_error_mm", default=[]) if v is not None]
    return ", ".join(f"{v:.1f}" for v in shown) if shown else "n/a"


def _imprint(imp: dict | None) -> str:
    if not imp:
        return "n/a"
    text = (
        f"{_num(imp.get('center_error_mm'), 1, ' mm')} / {_num(imp.get('peak_force_N'), 1, ' N')} / "
        f"{_num(_pct(imp.get('coverage')), 0, ' %')} / {_num(imp.get('smear_mm'), 1, ' mm')}"
    )
    return f"**{text}: goal met**" if imp.get("goal_met") else text


def _stray(imp: dict | None) -> str:
    s = _g(imp, "stray_marks")
    return "n/a" if not s else f"{_num(s.get('contact_s'), 2, ' s')}, {_num(s.get('max_distance_mm'), 1, ' mm')}"


def stamp_runs_table(runs: list[dict], sources: tuple[str, ...]) -> list[str]:
    """One column per `stamp-task` run: target error, approach curves, imprints, learning phase, lift, stray
    marks, runtime."""

    def row(label: str, cell) -> str:
        return f"| {label} | " + " | ".join(cell(m) for m in runs) + " |"

    def learning(m: dict) -> str:
        le = m.get("learning")
        if not le:
            return "off"
        return (
            f"{le.get('commands')} commands, {le.get('learned')} learned, {le.get('updates')} updates, "
            f"{le.get('holds')} holds"
        )

    def lift(m: dict) -> str:
        imp = m.get("imprint")
        return f"{_num(_g(imp, 'lift_contact_s'), 1, ' s')}, {_num(_g(imp, 'lift_drag_mm'), 1, ' mm')}"

    head = " | ".join(f"`{s}`" for s in sources)
    return [
        "From the `stamp-task` runs " + ", ".join(f"`{s}`" for s in sources) + ":",
        "",
        f"| quantity | {head} |",
        "|---" * (len(runs) + 1) + "|",
        row("options", lambda m: _options(m)),
        row(
            "x_place from the desk marker vs truth",
            lambda m: _num(_g(m, "targets", "x_place_estimate_error_mm"), 1, " mm"),
        ),
        row("before: approach [mm]", lambda m: _curve(m.get("before"))),
        row("before: imprint centre / peak / coverage / smear", lambda m: _imprint(_g(m, "before", "imprint"))),
        row(
            "before: re-placements (`touchdown_retries`)",
            lambda m: str(_g(m, "before", "touchdown_retries", default="n/a")),
        ),
        row("learning phase", learning),
        row("after: approach [mm]", lambda m: _curve(m.get("after"))),
        row("after: imprint (`imprint`)", lambda m: _imprint(_g(m, "after", "imprint"))),
        row("after: re-placements", lambda m: str(_g(m, "after", "touchdown_retries", default="n/a"))),
        row("lift (final run): contact time, drag", lift),
        row(
            "stray marks before the press, before / after run (contact time, farthest from x_place)",
            lambda m: f"{_stray(_g(m, 'before', 'imprint'))} / {_stray(_g(m, 'after', 'imprint'))}",
        ),
        row("aborted", lambda m: "yes: " + str(m.get("abort_reason")) if m.get("aborted") else "no"),
        row("runtime on the machine of the run (calibration included)", lambda m: _num(m.get("runtime_s"), 0, " s")),
    ]


def _options(m: dict) -> str:
    c = m.get("config", {})
    shown = {k: c.get(k) for k in ("body_seed", "seed", "occlude_fraction", "joint_sensors", "variant") if k in c}
    return ", ".join(f"{k} {v}" for k, v in shown.items()) or "n/a"


def sweep_table(m: dict, source: str) -> list[str]:
    """One row per `stamp-sweep` run and the medians: summed approach error before → after, fraction of steps with
    after ≤ before, final errors, the final run's imprint and stray marks."""
    lines = [
        f"From `{source}` (`stamp-sweep`, {m.get('n_runs', 'n/a')} runs; the Σ and steps columns pad a shorter curve "
        "with its last value):",
        "",
        "| body / offset / seed | Σ approach before → after [mm] | steps with after ≤ before | final before / after "
        "[mm] | imprint centre / peak / coverage / smear (final run) | stray marks (final run) |",
        "|---|---|---|---|---|---|",
    ]
    for r in m.get("runs", []):
        imp = {
            "center_error_mm": r.get("imprint_center_error_mm"),
            "peak_force_N": r.get("imprint_peak_force_N"),
            "coverage": r.get("imprint_coverage"),
            "smear_mm": r.get("imprint_smear_mm"),
            "goal_met": r.get("imprint_goal_met"),
        }
        stray = f"{_num(r.get('stray_contact_s'), 2, ' s')}, {_num(r.get('stray_max_distance_mm'), 1, ' mm')}"
        lines.append(
            f"| {r.get('body_seed')} / {r.get('marker_offset_mm', 0):+.0f} / {r.get('seed')} | "
            f"{_num(r.get('approach_sum_before_mm'), 0)} → {_num(r.get('approach_sum_after_mm'), 0)} | "
            f"{_num(_pct(r.get('fraction_steps_after_le_before')), 0, ' %')} | "
            f"{_num(r.get('final_before_mm'), 1)} / {_num(r.get('final_after_mm'), 1)} | {_imprint(imp)} | {stray} |"
        )
    med = m.get("median", {})
    imp = {k: med.get(f"imprint_{k}") for k in ("center_error_mm", "peak_force_N", "coverage", "smear_mm")}
    lines.append(
        f"| **median** | {_num(med.get('approach_sum_before_mm'), 0)} → {_num(med.get('approach_sum_after_mm'), 0)} "
        f"(after lower in {m.get('after_sum_below_before', 'n/a')}) | "
        f"{_num(_pct(med.get('fraction_steps_after_le_before')), 0, ' %')} | {_num(med.get('final_before_mm'), 1)} / "
        f"{_num(med.get('final_after_mm'), 1)} | {_imprint(imp)} ({m.get('imprint_within_2mm', 'n/a')} within 2 mm, "
        f"{m.get('imprint_goal_met', 'n/a')} meet the goal) | {_num(med.get('stray_contact_s'), 2, ' s')}, "
        f"{_num(med.get('stray_max_distance_mm'), 1, ' mm')} |"
    )
    return lines


def _json(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def _runs(names: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(f"runs/{n}" for n in names)


#: The olfc kinds and the stamp task's.
KINDS: dict[str, Renderer] = {
    **OLFC_KINDS,
    "vision": lambda paths, names: vision_table(_json(paths[0]), _json(paths[1]), _runs(names)),
    "stamp-runs": lambda paths, names: stamp_runs_table([_json(p) for p in paths], _runs(names)),
    "stamp-sweep": lambda paths, names: sweep_table(_json(paths[0]), _runs(names)[0]),
}


def main(argv: list[str] | None = None) -> int:
    """`python -m stamp_task.report FILE... [--runs DIR] [--check]`: see `olfc.experiments.docs_tables.main`."""
    return docs_main(argv, KINDS)


if __name__ == "__main__":
    raise SystemExit(main())
