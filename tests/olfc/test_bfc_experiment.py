import json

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
