"""The scripts in examples/ run end to end on tiny settings (a few seconds each) and give sane results."""

import json
import runpy
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name: str) -> dict:
    """The example's globals (its `main` not yet called; a flat script runs completely)."""
    return runpy.run_path(str(EXAMPLES / name))


def test_quickstart_runs_one_episode(capsys):
    """The README's example: one geometric-BFC episode of 5 trials; the feedback lowers the error of trial 0."""
    g = _load("quickstart.py")
    error = g["result"].error_deg
    assert error.shape == (6,) and np.all(np.isfinite(error))
    assert error[-1] < error[0]
    assert "error per trial" in capsys.readouterr().out


def test_hysteresis_loop_on_a_short_sweep():
    """Two fast cycles of the E-p sweep show an open loop (the return branch lags the outbound one)."""
    loop = _load("hysteresis_loop.py")["main"](["--cycles", "2", "--half-period-s", "2", "--command-dt-s", "0.2"])
    assert loop["loop_width_deg"] > 1.0


def test_learned_episode_with_a_tiny_pretraining():
    """Pretraining, online learning and a frozen evaluation episode run with a tiny network budget."""
    error = _load("learned_episode.py")["main"](["--samples", "2000", "--epochs", "3", "--learn", "2", "--trials", "2"])
    assert error.shape == (3,) and np.all(np.isfinite(error))


def test_calibrate_and_estimate(tmp_path):
    """A minimal calibration (10 views, 4 postures) is good enough to estimate joint angles from images."""
    est = _load("calibrate_and_estimate.py")["main"](
        ["--out", str(tmp_path), "--views", "10", "--postures", "4", "--estimate-postures", "3"]
    )
    assert (tmp_path / "calibration" / "calibration.json").exists()
    assert est["valid_fraction"] > 0 and est["joint_error_deg_median"] < 5.0
    for tool in ("calibration", "estimate"):  # both tools write strict JSON with the run's provenance
        saved = json.loads((tmp_path / tool / "metrics.json").read_text(), parse_constant=_refuse)
        assert set(saved["provenance"]["packages"]) == {"numpy", "mujoco", "pin", "opencv", "torch", "pink", "daqp"}


def test_render_arm_writes_a_picture(tmp_path):
    """The README's picture: the arm commanded to θ_0 and rendered to a PNG of the size asked."""
    import cv2

    out = _load("render_arm.py")["main"](["--out", str(tmp_path / "arm.png"), "--width", "160", "--height", "120"])
    image = cv2.imread(str(out))
    assert image.shape == (120, 160, 3) and image.std() > 5  # not a blank frame


def test_gym_episode_matches_olfc_experiment(tmp_path, capsys):
    """BFC and the learned controller (band edge) driven through the Gymnasium environment give, trial by trial, the
    errors `olfc-experiment benchmark` records on the same seeds, body and target: the learning episodes, and the
    evaluation episodes of BFC and of the learned controller after learning (float tolerance)."""
    import pytest

    pytest.importorskip("gymnasium")
    from olfc.experiments.cli import main as experiment

    seeds = ["--seed", "1", "--body-seed", "1"]
    sizes = ["--learn-episodes", "2", "--eval-starts", "2", "--trials", "3"]
    target = "20,-40,20,-70,20"
    out = tmp_path / "benchmark"
    code = experiment(
        [
            "benchmark",
            "--out",
            str(out),
            "--no-progress",
            "--body-seeds",
            "1",
            "--seed",
            "1",
            f"--targets={target}",
            *sizes,
            "--oracle-starts",
            "0",
            "--moonshot-episodes",
            "1",
            "--pretrain-samples",
            "300",
            "--pretrain-epochs",
            "1",
            "--cache-dir",
            str(tmp_path / "cache"),
        ]
    )
    assert code == 0
    rows = json.loads((out / "metrics.json").read_text())["setups"][0]["controllers"]
    env_path = _load("gym_episode.py")["main"]([*seeds, "--target-deg", target, *sizes])
    assert "BFC episode 1: error per trial" in capsys.readouterr().out
    np.testing.assert_allclose(env_path["BFC"], rows["BFC"]["raw_deg"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(env_path["learn"], rows["band_edge"]["learn_raw_deg"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(env_path["band_edge"], rows["band_edge"]["raw_deg"], rtol=0, atol=1e-9)
    assert env_path["BFC"].shape == (2, 4) and env_path["learn"].shape == (2, 6)


def _refuse(name):
    raise ValueError(f"not strict JSON: {name}")
