"""metrics.json is strict JSON and records where it comes from (`olfc.experiments.report.write_metrics`)."""

import json
import math

import numpy as np

from olfc.experiments.report import PACKAGES, provenance, write_metrics


def _strict(text: str) -> dict:
    """Parse JSON, refusing the NaN / Infinity extensions Python's json accepts by default."""

    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_write_metrics_is_strict_json_with_provenance(tmp_path):
    """NaN and inf become null, numpy values plain numbers; a provenance block is added, the input untouched."""
    metrics = {"a": np.float64("nan"), "b": [1.0, math.inf, np.int64(3)], "c": np.arange(2), "ok": np.bool_(True)}
    path = write_metrics(tmp_path / "out", metrics)
    saved = _strict(path.read_text())
    assert saved["a"] is None and saved["b"] == [1.0, None, 3] and saved["c"] == [0, 1] and saved["ok"] is True
    assert "provenance" not in metrics
    p = saved["provenance"]
    assert set(p["packages"]) == set(PACKAGES) == {"numpy", "mujoco", "pin", "opencv", "torch", "pink", "daqp"}
    assert p["packages"]["numpy"] == np.__version__
    assert p["python"] and p["platform"]
    assert p["git_commit"] is None or len(p["git_commit"]) == 40


def test_a_given_provenance_is_kept(tmp_path):
    """A metrics dict that carries its own provenance (e.g. merged from another run) keeps it."""
    saved = _strict(write_metrics(tmp_path, {"provenance": {"git_commit": "x"}}).read_text())
    assert saved["provenance"] == {"git_commit": "x"}


def test_provenance_returns_a_copy():
    """Changing one run's provenance does not change the next one's."""
    first = provenance()
    first["packages"]["numpy"] = "changed"
    assert provenance()["packages"]["numpy"] == np.__version__


def test_the_strict_parser_refuses_bare_nan():
    """The check above can fail: Python's default json output with NaN is refused."""
    try:
        _strict(json.dumps({"a": float("nan")}))
    except ValueError:
        return
    raise AssertionError("bare NaN accepted")
