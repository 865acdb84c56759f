import json

import numpy as np

from olfc.experiments import hysteresis
from olfc.experiments.hysteresis import HysteresisConfig, SweepResult, analyse_sweep


def _synthetic_sweep(width_deg: float, cycles: int = 3, n: int = 50) -> SweepResult:
    amp = np.deg2rad(-90)
    out = np.linspace(0, amp, n + 1)[1:]
    back = np.linspace(amp, 0, n + 1)[1:]
    ref = np.broadcast_to(np.stack([out, back]), (cycles, 2, n)).copy()
    cur = ref.copy()
    cur[:, 1] += np.deg2rad(width_deg)  # return branch lags by a constant
    cur[0] += np.deg2rad(5.0)  # first cycle differs
    z = np.zeros((cycles, 2, n, 10))
    return SweepResult("E-p", ref, cur, np.zeros((cycles, 2, n)), z, z.astype(bool))


def test_analyse_sweep_measures_known_loop():
    """A return branch offset by 4° gives loop width 4° and zero spread over cycles 2..N."""
    a = analyse_sweep(_synthetic_sweep(4.0))
    assert abs(a["loop_width_deg"] - 4.0) < 1e-9
    assert a["cycle_spread_deg"] < 1e-9
    assert abs(a["first_cycle_deviation_deg"] - 5.0) < 1e-9


def test_short_run_writes_metrics_and_plots(tmp_path):
    """A 2-cycle, 2 s sweep shows a loop on E-p and writes metrics.json, trajectory and PNGs."""
    cfg = HysteresisConfig(cycles=2, half_period_s=2.0, design_error_postures=50, length_model="geometric")
    metrics = hysteresis.run(cfg, tmp_path, progress=False)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("max_tension_N", "slack_fraction", "design_error_mm_rms", "realtime_factor", "config"):
        assert key in saved
    assert saved["joints"]["E-p"]["loop_width_deg"] > 1.0
    assert saved["joints"]["S-r"]["cycle_spread_deg"] >= 0
    assert metrics["seed"] == 0 and saved["body_seed"] == 0
    for name in ("hysteresis_loops.png", "hysteresis_timeseries.png", "trajectory.csv"):
        assert (tmp_path / name).stat().st_size > 1000
