"""`olfc-experiment model-accuracy`: a tiny run writes the figures it defines, in strict JSON."""

import json

import numpy as np
import pytest

from olfc.errors import ConfigError
from olfc.experiments.cli import main
from olfc.experiments.model_accuracy import ModelAccuracyConfig


def test_tiny_run_writes_prediction_and_torque_errors(tmp_path):
    out = tmp_path / "ma"
    assert (
        main(
            [
                "model-accuracy",
                "--out",
                str(out),
                "--learn-episodes",
                "1",
                "--eval-starts",
                "1",
                "--trials",
                "3",
                "--no-progress",
            ]
        )
        == 0
    )
    m = json.loads((out / "metrics.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert sum(r["n"] for r in m["prediction_error"]) == 3  # one prediction per evaluation step
    assert sum(r["n"] for r in m["torque_error"]) == 3
    for r in m["torque_error"]:
        if r["n"]:
            assert len(r["learned_rms_Nm"]) == 5 and np.all(np.isfinite(r["design_rms_Nm"]))
    assert (out / "model_accuracy.png").exists()
    assert "provenance" in m


def test_bad_target_is_a_config_error():
    with pytest.raises(ConfigError):
        ModelAccuracyConfig(target_deg="1,2")
