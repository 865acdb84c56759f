"""Experiment `benchmark`: every controller against BFC, over bodies and targets, with plain commands.

For every setup (body seed × target): on a fresh arm per controller, Graph_raw learning on
`learn_episodes` starts × 5 trials (learned controllers only), then Graph_ave on `eval_starts`
other starts × `trials` trials with the learner frozen. Rows: BFC (geometric), the paper's Type A
and Type B, the variants asked for, the package's default learned controller (`DEFAULT_LEARNED`,
always run) and the oracle (simulation only: it tries its commands on the true body first; perfect
one-step foresight, a greedy search and never a deployable controller). The default learned controller is
also evaluated after only `moonshot_episodes` learning episodes.

Each setup is a run of `olfc.experiments.fanout` in `OUT/setups/body<seed>_target<k>/` (after one run per
pretrained network in `OUT/pretrain/<variant>/`, which fills the network cache): `--jobs N` runs N at a time
(`--backend ray` on Ray), a rerun keeps the setups finished with the same options, `--merge OUT` rebuilds the
summary from the finished setups (docs/parallel_runs.md).

Summary per controller (`summary_table`): `never_worse_setups` (setups where mean_deg[k] ≤ BFC's +
0.1° for every k = 1..trials), `tension_ok_setups` (peak ≤ 1.05 × BFC's), `n_setups`, `mean_deg`
(averaged over setups), `trials_to_1deg_median`, `learn_episodes_to_converge_median`.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.design import Design
from olfc.errors import ConfigError, OlfcError
from olfc.experiments.benchmark_report import plot_benchmark, render_page
from olfc.experiments.benchmark_summary import summary_table
from olfc.experiments.common import check_design, design_field, make_arm
from olfc.experiments.fanout import (
    FanoutOptions,
    RunFailedError,
    RunSpec,
    collect,
    execute,
    run_all,
    write_plan,
)
from olfc.experiments.harness import Run
from olfc.experiments.olfc_common import bfc_controller
from olfc.learning.pretraining import PretrainConfig
from olfc.protocol import ProtocolConfig, draw_starts, parse_target_deg, run_graph, validate_target
from olfc.sim.oracle import OracleController
from olfc.variants import DEFAULT_LEARNED, PAPER_VARIANTS, VARIANTS, make_learned

__all__ = [
    "BenchmarkConfig",
    "PretrainRun",
    "SetupRun",
    "default_targets_deg",
    "pretrain_run",
    "run",
    "setup_run",
    "summary_table",
]

#: Seed of the two default targets drawn from the start box (fixed, so the default grid never moves).
TARGET_SEED = 0
#: A learning episode has converged when its last error is at most this [deg].
CONVERGE_DEG = 2.0


def default_targets_deg(design: Design | str | None = None) -> list[list[float]]:
    """The default targets of `design` (None: the default design) [deg]: the design file's
    `benchmark_targets_deg` if it has them, else θ_0 and two targets drawn uniformly from the design's start box
    with `TARGET_SEED`."""
    d = check_design(design) if isinstance(design, str) or design is None else design
    if d.benchmark_targets_deg is not None:
        return [list(t) for t in d.benchmark_targets_deg]
    drawn = np.rad2deg(draw_starts(np.random.default_rng(TARGET_SEED), 2, d.start_range_deg))
    return [list(d.reference_posture_deg)] + [[round(float(v), 1) for v in row] for row in drawn]


@dataclass(frozen=True)
class BenchmarkConfig:
    """Options of `olfc-experiment benchmark` (paper units at the edge: deg)."""

    body_seeds: str = field(default="0,1,2", metadata={"help": "comma list of body seeds"})
    targets: str = field(
        default="",
        metadata={
            "help": "';'-separated targets, one angle per joint [deg] (default: the design's, for left_arm θ_0 + 2 "
            "drawn from the start box)"
        },
    )
    variants: str = field(default="", metadata={"help": f"extra variants, comma list from {','.join(VARIANTS)}"})
    seed: int = field(default=0, metadata={"help": "seed of the starts and learning batches"})
    learn_episodes: int = field(default=10, metadata={"help": "Graph_raw learning episodes (5 trials each)"})
    eval_starts: int = field(default=5, metadata={"help": "Graph_ave evaluation starts"})
    trials: int = field(default=10, metadata={"help": "feedback trials per evaluation episode"})
    oracle_starts: int = field(default=5, metadata={"help": "evaluation starts of the oracle (0: no oracle)"})
    oracle_rollouts: int = field(default=8, metadata={"help": "commands the oracle tries per step"})
    moonshot_episodes: int = field(default=3, metadata={"help": "learning episodes of the short-learning row"})
    cache_dir: str = field(default="runs/cache", metadata={"help": "where pretrained networks are cached"})
    dither_deg: float = field(default=0.0, metadata={"help": "dithered settling [deg] (0 = plain commands)"})
    pretrain_samples: int = field(default=60000, metadata={"help": "geometric pretraining samples"})
    pretrain_epochs: int = field(default=150, metadata={"help": "geometric pretraining epochs"})
    design: str = design_field()

    def __post_init__(self) -> None:
        check_design(self.design)
        if self.seed < 0:
            raise ConfigError(f"--seed must be >= 0, got {self.seed}")
        for name in ("learn_episodes", "eval_starts", "trials"):
            if getattr(self, name) < 1:
                raise ConfigError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(self, name)}")
        if not 0 <= self.oracle_starts <= self.eval_starts:
            raise ConfigError(f"--oracle-starts must be within [0, --eval-starts], got {self.oracle_starts}")
        if not 1 <= self.moonshot_episodes <= self.learn_episodes:
            raise ConfigError(f"--moonshot-episodes must be within [1, --learn-episodes], got {self.moonshot_episodes}")
        if not 0.0 <= self.dither_deg <= 30.0:
            raise ConfigError(f"--dither-deg must be within [0, 30] deg, got {self.dither_deg}")
        self.body_seed_list()
        self.target_list()
        bad = [v for v in self.variant_list() if v not in VARIANTS]
        if bad:
            raise ConfigError(f"unknown variants {bad}; choose from {list(VARIANTS)}")

    def body_seed_list(self) -> list[int]:
        try:
            seeds = [int(s) for s in self.body_seeds.split(",") if s.strip()]
        except ValueError as exc:
            raise ConfigError(f"--body-seeds must be a comma list of integers, got {self.body_seeds!r}") from exc
        if not seeds or min(seeds) < 0:
            raise ConfigError(f"--body-seeds needs at least one integer >= 0, got {self.body_seeds!r}")
        return seeds

    def target_list(self) -> list[np.ndarray]:
        """Targets [rad]; each checked against the design's joint limits."""
        d = check_design(self.design)
        texts = [t for t in self.targets.split(";") if t.strip()] if self.targets.strip() else None
        rows = [parse_target_deg(t, d) for t in texts] if texts else [np.deg2rad(t) for t in default_targets_deg(d)]
        return [validate_target(t, d.joint_limits, d.joint_names) for t in rows]

    def variant_list(self) -> list[str]:
        """Learned rows in order: the paper's A and B, the extra variants, the default learned one."""
        extra = [v.strip() for v in self.variants.split(",") if v.strip()]
        return list(dict.fromkeys([*PAPER_VARIANTS, *extra, DEFAULT_LEARNED]))


def _body(config: BenchmarkConfig, body_seed: int, theta_ref: np.ndarray):
    arm, geo = make_arm(body_seed, config.seed, config.design)
    if config.dither_deg > 0:
        from olfc.control.dither import DitherConfig, DitheredBody

        return DitheredBody(arm, geo, DitherConfig(amplitude=np.deg2rad(config.dither_deg)), theta_hint=theta_ref), geo
    return arm, geo


def _row(graph, extra: dict | None = None) -> dict:
    s = graph.summary()
    return {
        "mean_deg": s["mean_deg"],
        "raw_deg": s["raw_deg"],
        "peak_tension_N": s["peak_tension_N"],
        "stops": s["stops"],
        **(extra or {}),
    }


def _watch(observation, body, controller, label: str):
    """With an `observation`: film and log the first episode of `controller` on `body` (captioned `label`);
    returns the controller to run (wrapped for the captions, its answers unchanged)."""
    if observation is None:
        return controller
    observation.attach(getattr(body, "body", body), label, max_episodes=1)  # a DitheredBody holds the arm
    return observation.controller(controller)


def _setup(config: BenchmarkConfig, body_seed: int, theta_ref: np.ndarray, progress: bool, observation=None) -> dict:
    """One setup: every controller's rows. `observation` (optional) films the first episode of each controller
    (not the oracle's, whose rollouts would be filmed too)."""
    rng = np.random.default_rng(config.seed)
    box = check_design(config.design).start_range_deg
    eval_starts, learn_starts = draw_starts(rng, config.eval_starts, box), draw_starts(rng, config.learn_episodes, box)
    eval_proto = ProtocolConfig(n_trial_max=config.trials, n_rand_max=config.eval_starts)
    learn_proto = ProtocolConfig(n_trial_max=5, n_rand_max=config.learn_episodes)
    pretrain = PretrainConfig(samples=config.pretrain_samples, epochs=config.pretrain_epochs)
    cache = Path(config.cache_dir)
    rows: dict = {}
    arm, geo = _body(config, body_seed, theta_ref)
    bfc = _watch(observation, arm, bfc_controller(geo), "BFC")
    rows["BFC"] = _row(run_graph(arm, bfc, theta_ref, eval_starts, geo.motor_lengths, eval_proto))
    # (row label, variant, learning starts): every learned row, and the default one after a short learning
    runs = [(v, v, learn_starts) for v in config.variant_list()]
    short = learn_starts[: config.moonshot_episodes]
    runs.append((f"{DEFAULT_LEARNED}@{config.moonshot_episodes}", DEFAULT_LEARNED, short))
    for label, variant, starts in runs:
        arm, geo = _body(config, body_seed, theta_ref)
        lc = make_learned(variant, geo, cache, config.seed, pretrain=pretrain, progress=progress)
        lc.controller = _watch(observation, arm, lc.controller, f"{label} (learning)")
        t0 = time.perf_counter()
        during = lc.learn(arm, theta_ref, starts, geo.motor_lengths, learn_proto, desc=f"{label} learning")
        after = run_graph(arm, lc.controller, theta_ref, eval_starts, geo.motor_lengths, eval_proto)
        converged = np.flatnonzero(during.raw_deg[:, -1] <= CONVERGE_DEG)
        rows[label] = _row(
            after,
            {
                "learn_episodes": len(starts),
                "learn_raw_deg": during.raw_deg,
                "learn_episodes_to_converge": int(converged[0]) + 1 if converged.size else None,
                "wall_s": time.perf_counter() - t0,
            },
        )
    if observation is not None:
        observation.detach()
    if config.oracle_starts > 0:
        arm, geo = make_arm(body_seed, config.seed, config.design)
        oracle = OracleController(arm, geo, config.oracle_rollouts)
        starts = eval_starts[: config.oracle_starts]
        graph = run_graph(arm, oracle, theta_ref, starts, geo.motor_lengths, eval_proto)
        rows["oracle"] = _row(graph, {"eval_starts": len(starts), "rollouts": oracle.rollouts, "simulation_only": True})
    return {
        "body_seed": body_seed,
        "target_deg": np.rad2deg(theta_ref),
        "eval_starts_deg": np.rad2deg(eval_starts),
        "controllers": rows,
    }


#: Options a setup does not depend on: the grid (each setup has its own body and target) and the cache folder.
_GRID_FIELDS = ("body_seeds", "targets", "cache_dir")
#: The plan's tool name (`fanout.write_plan`).
TOOL = "olfc-experiment benchmark"


@dataclass(frozen=True)
class SetupRun:
    """One setup of the benchmark: the body seed, the target [rad] and every option but the grid's."""

    body_seed: int
    target_rad: tuple
    options: dict

    def config(self, cache_dir: str) -> BenchmarkConfig:
        return BenchmarkConfig(**self.options, body_seeds=str(self.body_seed), cache_dir=cache_dir)


@dataclass(frozen=True)
class PretrainRun:
    """The pretraining of one learned variant's network (fills the cache the setups load from)."""

    variant: str
    body_seed: int
    options: dict


def setup_run(run: SetupRun, run_dir: Path, cache_dir: str, observation=None) -> None:
    """Fan-out run: one setup (`_setup`, filmed by `observation` if given) into `run_dir/metrics.json` as `setup`."""
    record = Run("benchmark-setup", run, run_dir)
    theta_ref = np.asarray(run.target_rad)
    record.write({"setup": _setup(run.config(cache_dir), run.body_seed, theta_ref, False, observation)})


def pretrain_run(run: PretrainRun, run_dir: Path, cache_dir: str) -> None:
    """Fan-out run: pretrain (or load) `run.variant`'s network into the cache; records the time it took."""
    record = Run("benchmark-pretrain", run, run_dir)
    config = BenchmarkConfig(**run.options, body_seeds=str(run.body_seed), cache_dir=cache_dir)
    pretrain = PretrainConfig(samples=config.pretrain_samples, epochs=config.pretrain_epochs)
    _, geo = make_arm(run.body_seed, config.seed, config.design)
    make_learned(run.variant, geo, Path(cache_dir), config.seed, pretrain=pretrain)
    record.write({"variant": run.variant, "design": config.design})


def _specs(config: BenchmarkConfig) -> tuple[list[RunSpec], list[RunSpec]]:
    """The pretraining runs (learned variants with a network) and the setup runs (body × target)."""
    options = {k: v for k, v in dataclasses.asdict(config).items() if k not in _GRID_FIELDS}
    extra = {"cache_dir": str(Path(config.cache_dir).resolve())}
    first = config.body_seed_list()[0]
    pretrain = [
        RunSpec(f"pretrain/{v}", pretrain_run, PretrainRun(v, first, options), extra)
        for v in config.variant_list()
        if v != "band_edge"  # the only one without a network
    ]
    setups = [
        RunSpec(f"setups/body{b}_target{k}", setup_run, SetupRun(b, tuple(map(float, t)), options), extra)
        for b in config.body_seed_list()
        for k, t in enumerate(config.target_list())
    ]
    return pretrain, setups


def _run_observed(spec: RunSpec, out_dir: Path, observation) -> None:
    """Run the setup `spec` in this process with `observation` (again if it had finished: the film needs it)."""
    observed = dataclasses.replace(spec, extra={**spec.extra, "observation": observation})
    name, reason = execute(observed, str(Path(out_dir).resolve()))
    if reason is not None:
        raise RunFailedError(f"{reason} (run {name})")


def run(
    config: BenchmarkConfig,
    out_dir: Path,
    progress: bool = True,
    fanout: FanoutOptions | None = None,
    merge: bool = False,
    observation=None,
) -> dict:
    """The benchmark into `out_dir` (see the module docstring); writes metrics.json, benchmark.png and
    benchmark.md. `fanout` says how the setups run (default: one after another in this process); `merge` runs
    nothing and summarises the setups finished in `out_dir`. `observation` (optional, an
    `olfc.observing.Observation`) films and logs the first episode of each controller on the first setup, which
    then runs in this process before the others fan out."""
    if merge and observation is not None:
        raise ConfigError("--merge runs nothing, so there is nothing to film: drop --video / --rerun")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    record = Run("benchmark", config, out_dir)
    options = dataclasses.replace(fanout or FanoutOptions(), progress=progress)
    pretrain, specs = _specs(config)
    info: dict = {"jobs": options.jobs, "backend": options.backend}
    if merge:
        done, missing, _ = collect(specs, out_dir)
        if not done:
            raise OlfcError(f"--merge {out_dir}: no finished setup to merge (of {len(specs)})")
        info = {"merged": True, "missing_runs": missing}
        setups = [done[s.name]["setup"] for s in specs if s.name in done]
    else:
        write_plan(out_dir, TOOL, dataclasses.asdict(config))
        run_all(pretrain, out_dir, options, desc="benchmark pretraining")
        if observation is not None:
            _run_observed(specs[0], out_dir, observation)
        setups = [m["setup"] for m in run_all(specs, out_dir, options, desc="benchmark setups")]
    metrics = {
        "setups": setups,
        "summary": summary_table(setups),
        "oracle": "simulation only: best of the oracle's rollouts on the true body per step (one-step foresight)",
        "feedforward": "geometric model + zero offset (N_trial = 0, same for every controller)",
    }
    plot_benchmark(out_dir, metrics)
    observed = {} if observation is None else {"observed": observation.summary()}
    metrics = record.write(metrics, fanout=info, **observed)
    path = record.path
    (out_dir / "benchmark.md").write_text(render_page(json.loads(path.read_text()), str(path)))
    return metrics
