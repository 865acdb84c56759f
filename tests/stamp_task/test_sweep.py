"""stamp-sweep: per-run summary figures and bad input."""

from __future__ import annotations

import pytest

from stamp_task.sweep import sweep_main
from stamp_task.sweep_summary import curve_summary, padded_curves, summarise_run


def _metrics(before, after, center=1.5):
    stray = {"contact_s": 0.5, "dither_contact_s": 0.1, "max_distance_mm": 30.0, "peak_force_N": 4.0}
    imprint = {
        "center_error_mm": center,
        "peak_force_N": 20.0,
        "coverage": 0.5,
        "stray_marks": stray,
        "goal_met": False,
        "smear_mm": 3.0,
    }
    run = {"stray_contact_s": 0.0, "body_time_s": 90.0, "commands": 25, "touchdown_misses": 0}
    return {
        "before": {"position_error_mm": before} | run,
        "after": None if after is None else {"position_error_mm": after} | run | {"stray_contact_s": 0.25},
        "learning": {"body_time_s": 200.0, "body_commands": 40},
        "imprint": imprint,
        "aborted": False,
    }


def test_summary_pads_a_curve_that_stopped_at_the_tolerance():
    row = summarise_run(_metrics([80.0, 40.0, 20.0, 10.0], [80.0, 5.0]))
    assert row["approach_sum_before_mm"] == pytest.approx(150.0)
    assert row["approach_sum_after_mm"] == pytest.approx(80.0 + 5.0 * 3)  # the converged value is held
    assert row["final_after_mm"] == pytest.approx(5.0) and row["final_before_mm"] == pytest.approx(10.0)
    assert row["fraction_steps_after_le_before"] == pytest.approx(1.0)
    assert row["max_after_above_before_mm"] == 0.0
    assert row["all_contact_before_press_s"] == 0.5 and row["stray_max_distance_mm"] == 30.0
    assert row["before_stray_contact_s"] == 0.0 and row["after_stray_contact_s"] == 0.25
    assert row["before_body_time_s"] == 90.0 and row["after_commands"] == 25
    assert row["learning_body_time_s"] == 200.0 and row["learning_commands"] == 40
    assert row["final_after_le_before"] is True
    assert row["imprint_goal_met"] is False and row["imprint_smear_mm"] == 3.0


def test_summary_counts_steps_where_after_is_worse_and_skips_holds():
    row = summarise_run(_metrics([80.0, 40.0, None, 10.0], [80.0, 50.0, 30.0, 5.0], center=None))
    assert row["fraction_steps_after_le_before"] == pytest.approx(0.5)  # step 2 is a hold in before: skipped
    assert row["max_after_above_before_mm"] == pytest.approx(10.0)  # step 1: 50 against 40 mm
    assert row["imprint_center_error_mm"] is None
    assert "approach_sum_after_mm" not in summarise_run(_metrics([80.0, 40.0], None))


def test_curve_summary_counts_runs_below_at_every_step():
    runs = [
        _metrics([80.0, 40.0, 20.0, 10.0], [80.0, 5.0]),  # below at every step (padded with 5)
        _metrics([80.0, 40.0, 20.0, 3.0], [80.0, 30.0, 10.0, 6.0, 2.0]),  # above at step 3 (6 > padded 3)
        _metrics([80.0, 40.0, None, 10.0], [80.0, 50.0, 30.0, 5.0]),  # above at step 1; the hold is not counted
    ]
    s = curve_summary([padded_curves(m, 6) for m in runs])
    assert s["runs_every_step_after_le_before"] == 1
    assert s["step_fraction_after_le_before"] == pytest.approx([1.0, 2 / 3, 1.0, 2 / 3, 1.0, 1.0], abs=1e-3)
    assert s["median_curve_before_mm"][0] == 80.0 and s["median_curve_after_mm"][1] == 30.0
    assert curve_summary([padded_curves(_metrics([80.0, 40.0], None), 6)]) == {}


def test_bad_lists_exit_2(tmp_path, capsys):
    assert sweep_main(["--out", str(tmp_path), "--body-seeds", "zero"]) == 2
    assert "comma list" in capsys.readouterr().err
    assert sweep_main(["--out", str(tmp_path), "--marker-offsets-mm", ""]) == 2
    assert sweep_main(["--out", str(tmp_path), "--seed", "1,x"]) == 2
