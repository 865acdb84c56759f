"""Tiny runs of every OLFC experiment: they run end to end and write the documented keys.

Networks are pretrained with a toy budget (2000 samples, 2 epochs) into a temporary cache, so
these tests check plumbing and metrics, not accuracy (the experiments' numbers come from the CLI).
"""

import json

import numpy as np
import pytest

from olfc.experiments import bench, losses, quantitative, report_all, situations, structures

TINY = {"pretrain_samples": 2000, "pretrain_epochs": 2}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("olfc_runs")
    cache = str(root / "cache")
    out = {}
    out["structures"] = structures.run(
        structures.StructuresConfig(
            variants="A,B,B_first", n_learn=2, n_trial_learn=2, n_eval=1, n_trial_eval=2, cache_dir=cache, **TINY
        ),
        root / "structures",
        progress=False,
    )
    out["losses"] = losses.run(
        losses.LossesConfig(n_learn=1, n_eval=1, n_trial_eval=2, cache_dir=cache, **TINY),
        root / "losses",
        progress=False,
    )
    out["situations"] = situations.run(
        situations.SituationsConfig(n_learn=1, n_eval=1, n_trial_eval=2, cache_dir=cache, **TINY),
        root / "situations",
        progress=False,
    )
    out["quantitative"] = quantitative.run(
        quantitative.QuantitativeConfig(n_targets=2, n_moves=1, n_eval=1, cache_dir=cache, **TINY),
        root / "quantitative",
        progress=False,
    )
    out["bench"] = bench.run(bench.BenchConfig(calls=100, cache_dir=cache, **TINY), root / "bench", progress=False)
    return root, out


def test_structures_keys(runs):
    """structures: per variant before/during/after (and both noise readings for A, B), episodes_to_converge,
    peaks; BFC; a PNG."""
    root, _ = runs
    m = json.loads((root / "structures" / "metrics.json").read_text())
    for v in ("A", "B", "B_first"):
        assert np.array(m[v]["during"]["raw_deg"]).shape == (2, 3)
        assert len(m[v]["before"]["mean_deg"]) == 3 and len(m[v]["after"]["mean_deg"]) == 3
        if v in ("A", "B"):  # both readings of finding 4, for the paper's structures only
            assert len(m[v]["noise"]["after"]["mean_deg"]) == 3
            assert len(m[v]["noise_command"]["after"]["mean_deg"]) == 3
        else:
            assert "noise" not in m[v]
        assert "episodes_to_converge" in m[v] and m[v]["after"]["peak_tension_N"] > 0
        last = np.array(m[v]["during"]["raw_deg"])[:, -1]  # each learning episode's last error [deg]
        hit = np.flatnonzero(last <= 2.0)
        assert m[v]["episodes_to_converge"] == (int(hit[0]) + 1 if hit.size else None)  # 1-based
    assert len(m["BFC"]["mean_deg"]) == 3 and m["BFC"]["peak_tension_N"] > 0
    assert (root / "structures" / "structures.png").stat().st_size > 1000


def test_type_b_before_learning_equals_geometric_bfc_at_first_trial(runs):
    """By construction Type B starts from Δl_geo, so before learning its first trials track BFC."""
    _, out = runs
    s = out["structures"]
    assert abs(s["B"]["before"]["mean_deg"][0] - s["BFC"]["mean_deg"][0]) < 3.0


def test_losses_situations_quantitative_keys(runs):
    root, out = runs
    for loss in ("L0", "L1", "L2"):
        assert len(out["losses"][loss]["mean_deg"]) == 3 and len(out["losses"][loss]["tension_norm_N"]) == 3
    for key in ("before", "learned", "payload", "bent"):
        assert len(out["situations"][key]["mean_deg"]) == 3 and "tension_norm_N" in out["situations"][key]
    q = out["quantitative"]
    for key in ("before", "after"):
        assert len(q[key]["n1_mean_deg"]) == 2 and len(q[key]["n5_mean_deg"]) == 2 and len(q[key]["n1_var_deg2"]) == 2
    for name in ("losses/losses.png", "situations/situations.png", "quantitative/quantitative.png"):
        assert (root / name).stat().st_size > 1000


def test_bench_reports_positive_timings(runs):
    _, out = runs
    b = out["bench"]
    assert b["calls"] >= 100
    for key in ("type_b_solve_ms", "online_update_ms", "bfc_step_ms", "type_a_step_ms"):
        assert b[key] > 0
    assert (runs[0] / "bench" / "bench.png").stat().st_size > 1000


def test_report_table_has_a_verdict_per_finding(runs):
    """report.md answers findings 1–8 (finding 4 in both noise readings) with yes/partly/no from the metrics."""
    from olfc.experiments import bfc, hysteresis

    root, out = runs
    out["hysteresis"] = hysteresis.run(
        hysteresis.HysteresisConfig(cycles=2, half_period_s=1.0, design_error_postures=20), root / "h", False
    )
    out["bfc"] = bfc.run(
        bfc.BFCConfig(n_trial_max=2, n_rand_max=1, self_body_samples=10, cache_dir=str(root / "cache")),
        root / "b",
        False,
    )
    text = report_all._report(out)
    rows = [line for line in text.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert [r[2] for r in rows] == list("123445678")
    assert all(any(f"| {v} |" in r for v in ("yes", "partly", "no")) for r in rows)
    # the README's paper table reads this report: every finding, in order, with its verdict
    from olfc.experiments.results_tables import paper_table, parse_report

    parsed = parse_report(text)
    assert [r["finding"][0] for r in parsed] == list("123445678")
    assert len([line for line in paper_table(text) if line.startswith("| ") and line[2].isdigit()]) == 9


def test_stamp_row_verdicts():
    """Finding 8 over the stamp sweep: 'yes' only when the median after curve is at or below the median before
    curve at every step and at least half the runs are below theirs everywhere; 'partly' on most steps."""
    sweep = {
        "median_curve_before_mm": [80.0, 40.0, 10.0, 5.0],
        "median_curve_after_mm": [80.0, 30.0, 5.0, 4.0],
        "runs_every_step_after_le_before": 5,
        "n_runs": 9,
    }
    assert report_all._stamp_row(None, sweep)[2] == "yes"
    sweep["runs_every_step_after_le_before"] = 2
    assert report_all._stamp_row(None, sweep)[2] == "partly"
    sweep["median_curve_after_mm"] = [80.0, 50.0, 12.0, 4.0]
    assert report_all._stamp_row(None, sweep)[2] == "no"
    assert report_all._stamp_row({"imprint": {}}, None)[2] == "no"
