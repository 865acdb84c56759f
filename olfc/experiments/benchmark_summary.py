"""The benchmark's summary per controller over the setups, BFC the reference row (see `olfc.experiments.benchmark`).

`never_worse_setups`: setups where mean_deg[k] ≤ BFC's + `NEVER_WORSE_MARGIN_DEG` for every k ≥ 1;
`tension_ok_setups`: peak tension ≤ `TENSION_MARGIN` × BFC's; `mean_deg` averaged over setups; medians of the
trials to 1° and of the learning episodes to converge, with 'never' counted as infinite.
"""

from __future__ import annotations

import numpy as np

from olfc.variants import DEFAULT_LEARNED

__all__ = ["NEVER_WORSE_MARGIN_DEG", "TENSION_MARGIN", "summary_table"]

#: Tolerances of the summary [deg] and [×].
NEVER_WORSE_MARGIN_DEG = 0.1
TENSION_MARGIN = 1.05


def summary_table(setups: list[dict], default_learned: str = DEFAULT_LEARNED) -> dict:
    """The benchmark summary of `setups` (see the module docstring); BFC is the reference row."""
    names = list(dict.fromkeys(n for s in setups for n in s["controllers"]))
    out: dict = {"default_learned": default_learned, "reference": "BFC"}
    for name in names:
        have = [s for s in setups if name in s["controllers"]]
        never_worse = tension_ok = 0
        to_1deg, to_converge, curves = [], [], []
        for s in have:
            row, bfc = s["controllers"][name], s["controllers"]["BFC"]
            mean, ref = np.asarray(row["mean_deg"], float), np.asarray(bfc["mean_deg"], float)
            never_worse += int(np.all(mean[1:] <= ref[1:] + NEVER_WORSE_MARGIN_DEG))
            tension_ok += int(row["peak_tension_N"] <= TENSION_MARGIN * bfc["peak_tension_N"])
            hit = np.flatnonzero(mean <= 1.0)
            to_1deg.append(float(hit[0]) if hit.size else np.inf)
            if "learn_episodes_to_converge" in row:
                c = row["learn_episodes_to_converge"]
                to_converge.append(np.inf if c is None else float(c))
            curves.append(mean)
        out[name] = {
            "n_setups": len(have),
            "never_worse_setups": never_worse,
            "tension_ok_setups": tension_ok,
            "mean_deg": np.mean(curves, axis=0),
            "trials_to_1deg_median": _median(to_1deg),
            "learn_episodes_to_converge_median": _median(to_converge) if to_converge else None,
        }
    return out


def _median(values: list[float]) -> float | None:
    """Median with 'never' as +inf; None when the median itself is never."""
    m = float(np.median(values)) if values else np.inf
    return m if np.isfinite(m) else None
