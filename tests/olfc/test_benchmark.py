"""The benchmark's summary, computed as defined, on a small synthetic table; its options; a tiny run."""

import json
import shutil

import numpy as np
import pytest

from olfc.errors import ConfigError
from olfc.experiments import benchmark
from olfc.experiments.benchmark import BenchmarkConfig, default_targets_deg, summary_table
from olfc.experiments.cli import join_negative_values
from olfc.protocol import START_RANGE_DEG


def _row(mean, peak, converge=None):
    row = {"mean_deg": mean, "raw_deg": [mean], "peak_tension_N": peak, "stops": []}
    if converge != "none":
        row["learn_episodes_to_converge"] = converge
    return row


def _synthetic():
    bfc1 = [10, 8, 6, 4, 2, 1.0]
    bfc2 = [10, 9, 8, 7, 6, 5.0]
    return [
        {
            "body_seed": 0,
            "target_deg": [0] * 5,
            "controllers": {
                "BFC": _row(bfc1, 300.0, "none"),
                "X": _row([10, 4, 2, 1.0, 0.5, 0.5], 310.0, 2),  # never worse, 310 ≤ 315: ok
                "Y": _row([10, 8.05, 6.2, 4, 2, 1.0], 320.0, None),  # 6.2 > 6 + 0.1 at k = 2; 320 > 315
            },
        },
        {
            "body_seed": 1,
            "target_deg": [0] * 5,
            "controllers": {
                "BFC": _row(bfc2, 400.0, "none"),
                "X": _row([10, 9.05, 8, 7, 6, 5.2], 400.0, 4),  # 5.2 > 5.1 at k = 5
                "Y": _row([10, 2, 1, 0.8, 0.8, 0.8], 380.0, 1),
            },
        },
    ]


def test_summary_counts_follow_the_definitions():
    """never_worse: mean[k] ≤ BFC's + 0.1° for every k ≥ 1; tension_ok: peak ≤ 1.05 × BFC's; medians with
    'never' counted as infinite."""
    s = summary_table(_synthetic(), default_learned="X")
    assert s["default_learned"] == "X"
    assert (s["X"]["never_worse_setups"], s["X"]["tension_ok_setups"], s["X"]["n_setups"]) == (1, 2, 2)
    assert (s["Y"]["never_worse_setups"], s["Y"]["tension_ok_setups"]) == (1, 1)
    assert (s["BFC"]["never_worse_setups"], s["BFC"]["tension_ok_setups"]) == (2, 2)
    np.testing.assert_allclose(s["X"]["mean_deg"], [10, 6.525, 5, 4, 3.25, 2.85])
    assert s["X"]["trials_to_1deg_median"] is None  # setup 1: trial 3; setup 2: never → median never
    assert s["Y"]["trials_to_1deg_median"] == 3.5  # trials 5 and 2
    assert s["BFC"]["trials_to_1deg_median"] is None
    assert s["X"]["learn_episodes_to_converge_median"] == 3.0
    assert s["Y"]["learn_episodes_to_converge_median"] is None  # never, 1 → median of (inf, 1) is inf
    assert s["BFC"]["learn_episodes_to_converge_median"] is None


def test_default_targets_are_theta0_and_two_fixed_draws_from_the_start_box():
    targets = default_targets_deg()
    assert targets[0] == [30.0, -30.0, 30.0, -60.0, 30.0]
    assert targets == default_targets_deg()
    for t in targets[1:]:
        assert np.all(np.asarray(t) >= START_RANGE_DEG[:, 0]) and np.all(np.asarray(t) <= START_RANGE_DEG[:, 1])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"targets": "1,2,3"},
        {"targets": "30,-30,30,-60,30;400,0,0,0,0"},
        {"body_seeds": "a,b"},
        {"body_seeds": "-1"},
        {"variants": "Z"},
        {"oracle_starts": 9},
        {"trials": 0},
        {"seed": -1},
    ],
)
def test_bad_options_are_config_errors(kwargs):
    with pytest.raises(ConfigError):
        BenchmarkConfig(**kwargs)


def test_the_default_learned_controller_always_runs():
    assert BenchmarkConfig(variants="B_first").variant_list() == ["A", "B", "B_first", "band_edge"]


def test_negative_values_after_an_option_are_values():
    argv = ["benchmark", "--targets", "-10,-60,0,-30,0;5,-5,5,-50,5", "--seed", "1", "--no-progress"]
    assert join_negative_values(argv) == [
        "benchmark",
        "--targets=-10,-60,0,-30,0;5,-5,5,-50,5",
        "--seed",
        "1",
        "--no-progress",
    ]


def test_a_tiny_benchmark_writes_the_documented_keys(tmp_path):
    config = BenchmarkConfig(
        body_seeds="0",
        targets="30,-30,30,-60,30",
        learn_episodes=1,
        eval_starts=1,
        trials=2,
        oracle_starts=1,
        oracle_rollouts=2,
        moonshot_episodes=1,
        cache_dir=str(tmp_path / "cache"),
        pretrain_samples=2000,
        pretrain_epochs=2,
    )
    benchmark.run(config, tmp_path / "out", progress=False)
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    (setup,) = m["setups"]
    assert set(setup["controllers"]) == {"BFC", "A", "B", "band_edge", "band_edge@1", "oracle"}
    for row in setup["controllers"].values():
        assert len(row["mean_deg"]) == 3 and {"raw_deg", "peak_tension_N", "stops"} <= set(row)
    assert m["summary"]["default_learned"] == "band_edge"
    assert m["summary"]["band_edge"]["n_setups"] == 1
    assert (tmp_path / "out" / "benchmark.png").is_file()


def test_the_page_states_each_goal_with_its_verdict():
    """The results page is generated from the metrics: each goal line says met or not met with the figures."""
    from olfc.experiments.benchmark_report import goal_lines, render_page

    setups = _synthetic()
    m = {
        "setups": setups,
        "summary": summary_table(setups, default_learned="X"),
        "config": {**BenchmarkConfig().__dict__, "moonshot_episodes": 3},
        "runtime_s": 60.0,
    }
    lines = goal_lines(m)
    assert lines[0].endswith("**not met**.") and "1 of 2" in lines[0]  # X is worse than BFC on setup 2
    assert lines[1].endswith("**met**.")
    assert "ratio 0.71" in lines[2] and lines[2].endswith("**not met**.")  # t2: (2 + 8) / (6 + 8)
    page = render_page(m)
    assert "| **X** (default learned) | 1/2 | 2/2 |" in page


def test_bfc_data_coverage_measures_the_distance_to_the_feedforward_query():
    from olfc.experiments.bfc import tension_coverage

    f = np.array([[30.0] * 10, [0.0] * 5 + [100.0] * 5, [30.0] * 9 + [60.0]])
    c = tension_coverage(f, 30.0)
    assert c["f_const_nearest_sample_rms_N"] == 0.0
    assert c["slack_share"] == 5 / 30
    assert c["share_all_within_15N_of_f_const"] == 1 / 3


def test_a_run_without_a_summary_still_exits_0(tmp_path, monkeypatch):
    """The missed-goal report reads the summary only when the run returned one."""
    from olfc.experiments import cli

    config_cls, _, desc = cli.EXPERIMENTS["benchmark"]
    monkeypatch.setitem(
        cli.EXPERIMENTS, "benchmark", (config_cls, lambda config, out, progress=True, **fanout: {}, desc)
    )
    assert cli.main(["benchmark", "--out", str(tmp_path / "o"), "--cache-dir", str(tmp_path / "c")]) == 0


#: Fields that say when, where and how fast a run ran, not what it computed.
_VOLATILE = {"runtime_s", "provenance", "wall_s", "fanout", "cache_dir"}


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in _VOLATILE}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


class _Observation:
    """Stands in for `olfc.observing.Observation`: records what it was asked to film, changes nothing."""

    def __init__(self):
        self.labels, self.bodies = [], []

    def attach(self, body, label, max_episodes):
        self.bodies.append(body)
        self.labels.append(label)

    def controller(self, controller):
        return controller

    def detach(self):
        pass

    def summary(self):
        return {"labels": list(self.labels)}


def test_two_jobs_give_the_sequential_setups_and_merge_rebuilds_the_summary(tmp_path, capsys):
    """Each body × target setup is a run of its own, on the design asked for: two processes write the per-setup
    metrics and the merged metrics.json one process writes, with the first setup filmed in this process;
    `--merge` rebuilds the summary from the finished setups alone."""
    from olfc.experiments import cli
    from olfc.experiments.fanout import FanoutOptions

    tiny = {"body_seeds": "0,1", "targets": "-30,-60", "learn_episodes": 1, "eval_starts": 1, "trials": 2}
    tiny |= {"oracle_starts": 0, "moonshot_episodes": 1, "pretrain_samples": 2000, "pretrain_epochs": 2}
    config = BenchmarkConfig(**tiny, design="planar_arm", cache_dir=str(tmp_path / "cache"))
    argv = [f"--{k.replace('_', '-')}={v}" for k, v in tiny.items()]
    argv += ["--design", "planar_arm", "--cache-dir", config.cache_dir, "--no-progress"]
    one, two = tmp_path / "one", tmp_path / "two"
    assert cli.main(["benchmark", "--out", str(one), *argv]) == 0
    shutil.copytree(one / "pretrain", two / "pretrain")  # finished pretraining runs are kept: one pool, for the setups
    observation = _Observation()
    benchmark.run(config, two, progress=False, fanout=FanoutOptions(jobs=2), observation=observation)
    for name in ("setups/body0_target0", "setups/body1_target0"):
        a, b = (json.loads((d / name / "metrics.json").read_text()) for d in (one, two))
        assert _strip(a) == _strip(b), name
        assert a["config"]["options"]["design"] == "planar_arm" and len(a["setup"]["target_deg"]) == 2
    assert observation.labels[0] == "BFC" and {b.design.name for b in observation.bodies} == {"planar_arm"}
    merged = json.loads((two / "metrics.json").read_text())
    assert merged.pop("observed") == {"labels": observation.labels} and merged["config"]["design"] == "planar_arm"
    sequential = json.loads((one / "metrics.json").read_text())
    assert sequential.pop("status") == "done" and sequential.pop("status_reason") == ""  # written by the CLI
    assert _strip(sequential) == _strip(merged)
    assert merged["fanout"] == {"jobs": 2, "backend": "local"} and len(merged["setups"]) == 2
    (two / "metrics.json").unlink()
    (two / "setups/body0_target0/metrics.json").unlink()
    capsys.readouterr()
    assert cli.main(["benchmark", "--merge", str(two), "--no-progress"]) == 0
    partial = json.loads((two / "metrics.json").read_text())
    assert [s["body_seed"] for s in partial["setups"]] == [1]
    assert partial["fanout"]["missing_runs"] == ["setups/body0_target0"]
    assert cli.main(["benchmark", "--merge", str(tmp_path / "none")]) == 2
    assert "no readable fanout.json" in capsys.readouterr().err


def test_the_default_page_holds_a_generated_block_per_other_design(tmp_path):
    """The default design's page ends with a `benchmark-summary` block per other design; `docs_tables` fills it
    from that design's metrics (goals and summary table), and a page of another design names its `--design`."""
    from olfc.experiments.benchmark_report import render_page
    from olfc.experiments.docs_tables import regenerate
    from olfc.experiments.report import to_jsonable

    setups = _synthetic()
    m = {
        "setups": setups,
        "summary": summary_table(setups, default_learned="X"),
        "config": {**BenchmarkConfig().__dict__, "moonshot_episodes": 3},
        "runtime_s": 60.0,
    }
    page = render_page(m)
    assert "<!-- generated: benchmark-summary benchmark_planar_arm/metrics.json -->" in page
    other = {**m, "config": {**m["config"], "design": "planar_arm"}}
    (tmp_path / "benchmark_planar_arm").mkdir()
    (tmp_path / "benchmark_planar_arm" / "metrics.json").write_text(json.dumps(to_jsonable(other)))
    filled, notes = regenerate(page, tmp_path)
    assert notes == [] and "Design `planar_arm`" in filled and "--design planar_arm" in filled
    assert "| **X** (default learned) | 1/2 | 2/2 |" in filled.split("## Other designs")[1]
    assert "## Other designs" not in render_page(other) and "--design planar_arm" in render_page(other)


def test_the_runs_carry_the_design_in_their_config_and_hash():
    """A pretraining or setup run made on another design builds that design's bodies: the design is in the
    run's options (and so in its config hash), the target has that design's joint count."""
    from olfc.experiments.benchmark import _specs

    tiny = {"body_seeds": "0", "learn_episodes": 1, "moonshot_episodes": 1}
    left, planar = (_specs(BenchmarkConfig(**tiny, design=d)) for d in ("left_arm", "planar_arm"))
    for a, b in zip([*left[0], *left[1]], [*planar[0], *planar[1]], strict=True):
        assert a.name == b.name and a.config_hash != b.config_hash
        assert b.config.options["design"] == "planar_arm"
    setup = planar[1][0].config
    assert setup.config("cache").design == "planar_arm" and len(setup.target_rad) == 2
