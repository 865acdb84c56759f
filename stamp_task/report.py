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
    stages = ("render", "detect", "estimate")
    parts = ", ".join(f"{name} {_num(est.get(f'{name}_ms_median'), 1)}" for name in stages)
    parts_p95 = ", ".join(f"{name} {_num(est.get(f'{name}_ms_p95'), 1)}" for name in stages)
    region = _num(_pct(est.get("board_region_fraction")), 0, " %")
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
            f"{frame} (render + detect + estimate medians: {parts} ms; board found in its search region in "
            f"{region} of the frames)",
            "≤ 30 ms" + ("" if frame_ok else ": not met"),
        ),
        (
            "frame time p95",
            f"{_num(est.get('frame_ms_p95'), 0, ' ms')} ({parts_p95} ms)",
            "—",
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


def _stray(run: dict | None) -> str:
    """Body seconds of face–paper contact before the press farther than 3 mm from x_place, and how far."""
    t = _g(run, "stray_contact_s")
    if t is None:
        return "n/a"
    far = _g(run, "stray_face_max_distance_mm")
    return _num(t, 2, " s") + ("" if far is None else f" (up to {far:.1f} mm)")


def _body_time(t, commands) -> str:
    return f"{_num(t, 0, ' s')} ({'n/a' if commands is None else f'{commands:.0f}'} commands)"


def _count(v) -> str:
    return "n/a" if v is None else f"{v:.0f}"


def stamp_runs_table(runs: list[dict], sources: tuple[str, ...]) -> list[str]:
    """One column per `stamp-task` run: target error, approach curves, imprints, stray contact, misses, body time
    of each run and of the learning phase, lift, runtime."""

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

    def body_time(key: str):
        def cell(m: dict) -> str:
            run = m.get(key)
            if key == "learning":
                return "off" if not run else _body_time(run.get("body_time_s"), run.get("body_commands"))
            return _body_time(_g(run, "body_time_s"), _g(run, "commands"))

        return cell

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
            "before: stray contact (farther than 3 mm from x_place, before the press)",
            lambda m: _stray(m.get("before")),
        ),
        row("before: misses (lifted touchdowns)", lambda m: _count(_g(m, "before", "touchdown_misses"))),
        row("before: body time", body_time("before")),
        row("learning phase", learning),
        row("learning phase: body time", body_time("learning")),
        row("after: approach [mm]", lambda m: _curve(m.get("after"))),
        row("after: imprint (`imprint`)", lambda m: _imprint(_g(m, "after", "imprint"))),
        row("after: stray contact", lambda m: _stray(m.get("after"))),
        row("after: misses", lambda m: _count(_g(m, "after", "touchdown_misses"))),
        row("after: body time", body_time("after")),
        row("lift (final run): contact time, drag", lift),
        row("aborted", lambda m: "yes: " + str(m.get("abort_reason")) if m.get("aborted") else "no"),
        row("runtime on the machine of the run (calibration included)", lambda m: _num(m.get("runtime_s"), 0, " s")),
    ]


def _options(m: dict) -> str:
    c = m.get("config", {})
    keys = ("body_seed", "seed", "occlude_fraction", "joint_sensors", "variant", "dither_deg", "press")
    shown = {k: c.get(k) for k in keys if k in c}
    return ", ".join(f"{k} {v}" for k, v in shown.items()) or "n/a"


def _every_step(r: dict) -> str:
    f = r.get("fraction_steps_after_le_before")
    if f is None:
        return "n/a"
    if f >= 1.0:
        return "yes"
    above = r.get("max_after_above_before_mm")
    return "no" if above is None else f"no ({above:.1f} mm above)"


def _of(m: dict, key: str) -> str:
    return f"{m.get(key, 'n/a')} of {m.get('n_runs', 'n/a')}"


def sweep_table(m: dict, source: str) -> list[str]:
    """One row per `stamp-sweep` run and the medians: the final run's imprint, the stray contact and misses before /
    after learning, the body times with their command counts, the final approach errors and whether the
    after-learning curve stays at or below the before-learning one at every step; then the counts and the median
    curves."""
    lines = [
        f"From `{source}` (`stamp-sweep`, {m.get('n_runs', 'n/a')} runs; the steps column pads a shorter curve "
        "with its last value):",
        "",
        "| body / offset / seed | imprint centre / peak / coverage / smear (final run) | stray contact before / after "
        "[s] | misses before / after | body time before / learning / after [s] (commands) | final approach before "
        "/ after [mm] | after ≤ before at every step |",
        "|---|---|---|---|---|---|---|",
    ]

    def times(r: dict, pre: str = "") -> str:
        return " / ".join(
            f"{_num(r.get(f'{pre}{k}_body_time_s'), 0)} ({_count(r.get(f'{pre}{k}_commands'))})"
            for k in ("before", "learning", "after")
        )

    for r in m.get("runs", []):
        imp = {
            "center_error_mm": r.get("imprint_center_error_mm"),
            "peak_force_N": r.get("imprint_peak_force_N"),
            "coverage": r.get("imprint_coverage"),
            "smear_mm": r.get("imprint_smear_mm"),
            "goal_met": r.get("imprint_goal_met"),
        }
        lines.append(
            f"| {r.get('body_seed')} / {r.get('marker_offset_mm', 0):+.0f} / {r.get('seed')} | {_imprint(imp)} | "
            f"{_num(r.get('before_stray_contact_s'), 1)} / {_num(r.get('after_stray_contact_s'), 1)} | "
            f"{_count(r.get('before_touchdown_misses'))} / {_count(r.get('after_touchdown_misses'))} | {times(r)} | "
            f"{_num(r.get('final_before_mm'), 1)} / {_num(r.get('final_after_mm'), 1)} | {_every_step(r)} |"
        )
    med = m.get("median", {})
    imp = {k: med.get(f"imprint_{k}") for k in ("center_error_mm", "peak_force_N", "coverage", "smear_mm")}
    lines.append(
        f"| **median** | {_imprint(imp)} | {_num(med.get('before_stray_contact_s'), 1)} / "
        f"{_num(med.get('after_stray_contact_s'), 1)} | {_num(med.get('before_touchdown_misses'), 0)} / "
        f"{_num(med.get('after_touchdown_misses'), 0)} | {times(med)} | {_num(med.get('final_before_mm'), 1)} / "
        f"{_num(med.get('final_after_mm'), 1)} | "
        f"{_num(_pct(med.get('fraction_steps_after_le_before')), 0, ' %')} of the steps |"
    )

    def curve(key: str) -> str:
        values = m.get(key)
        return "n/a" if not values else ", ".join("n/a" if v is None else f"{v:.1f}" for v in values)

    lines += [
        "",
        f"- Imprint goal (centre ≤ 2 mm, coverage ≥ 0.5, peak ≥ 10 N, smear ≤ 2 mm): {_of(m, 'imprint_goal_met')} "
        f"({_of(m, 'imprint_within_2mm')} within 2 mm, {_of(m, 'no_imprint')} without an imprint).",
        f"- No stray contact: {_of(m, 'stray_free_before')} before learning, {_of(m, 'stray_free_after')} after.",
        f"- After ≤ before at every approach step: {_of(m, 'runs_every_step_after_le_before')}; final approach "
        f"error after ≤ before: {_of(m, 'final_after_le_before')}; Σ approach after below before: "
        f"{_of(m, 'after_sum_below_before')}.",
        f"- Median approach curve [mm] per step: before {curve('median_curve_before_mm')}; after "
        f"{curve('median_curve_after_mm')}.",
    ]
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
