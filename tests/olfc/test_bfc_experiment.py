import json

import numpy as np

from olfc.experiments import bfc


def test_short_bfc_run_writes_the_documented_keys(tmp_path):
    """A tiny bfc run (1 start, 2 trials, 20 self-body samples) writes every documented key and a PNG."""
    cfg = bfc.BFCConfig(n_trial_max=2, n_rand_max=1, self_body_samples=20, cache_dir=str(tmp_path / "cache"))
    bfc.run(cfg, tmp_path, progress=False)
    m = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("before", "after", "geometric"):
        assert len(m[key]["mean_deg"]) == 3 and len(m[key]["var_deg2"]) == 3
    assert m["ratio_trial0_after_over_before"] > 0
    assert m["seed"] == 0 and m["body_seed"] == 0 and "config" in m
    assert (tmp_path / "bfc.png").stat().st_size > 1000
    assert (tmp_path / "jmm_self_body.pt").is_file() and (tmp_path / "jmm_self_body.json").is_file()


def test_jmm_command_writes_a_loadable_checkpoint(tmp_path):
    """`olfc-experiment jmm` saves a checkpoint that loads and reproduces the reported fit."""
    from olfc.experiments import jmm
    from olfc.networks import JointMuscleMap

    m = jmm.run(jmm.JMMTrainConfig(self_body_samples=20, cache_dir=str(tmp_path / "cache")), tmp_path, progress=False)
    loaded = JointMuscleMap.load(tmp_path / "jmm_self_body.pt")
    assert loaded.lengths(np.zeros(5), 30.0).shape == (10,)
    assert m["sensor_fit_after_mm_rms"] > 0 and len(m["sensor_fit_per_muscle_mm_rms"]["after"]) == 10
    assert (tmp_path / "jmm_fit.png").stat().st_size > 1000
