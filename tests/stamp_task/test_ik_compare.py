"""stamp-ik-compare on a few targets: metrics.json, the table, and the exit code for bad input."""

import json

from stamp_task.ik_compare import POSE_SOLVERS, STAMP_SOLVERS, STAMP_STARTS, compare_main


def test_compare_writes_every_cell_and_restarts_never_hurt(tmp_path, capsys):
    """Every (problem, start, solver) cell is in metrics.json with n targets; restarts only add chances, so each
    solver with restarts fails at most as often as from θ0 alone; no solver leaves the joint limits."""
    assert compare_main(["--out", str(tmp_path), "--n-targets", "4", "--no-progress"]) == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["experiment"] == "stamp-ik-compare" and m["config"]["n_targets"] == 4 and "provenance" in m
    assert set(m["stamp"]) == set(STAMP_STARTS) and set(m["pose"]) == {"exact", "noisy"}
    for start in STAMP_STARTS:
        cells = m["stamp"][start]
        assert set(cells) == set(STAMP_SOLVERS) and all(c["n"] == 4 for c in cells.values())
        assert cells["pink"]["failures"] <= cells["pink_single"]["failures"]
        assert cells["dls"]["failures"] <= cells["dls_single"]["failures"]
    for problem in ("stamp", "pose"):
        for cells in m[problem].values():
            assert all(c["limits_violated"] == 0 for c in cells.values())
    assert set(m["pose"]["exact"]) == set(POSE_SOLVERS)
    assert "| stamp | warm | pink |" in (tmp_path / "table.md").read_text()
    assert "| pose | noisy | dls |" in capsys.readouterr().out


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    """--n-targets 0 exits 2 with one error line and no traceback; negative values parse as values."""
    assert compare_main(["--out", str(tmp_path), "--n-targets", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("stamp-ik-compare: error:") and "\n" not in err and "--n-targets" in err
    assert compare_main(["--out", str(tmp_path), "--noise-mm", "-1"]) == 2
    assert "noise" in capsys.readouterr().err
