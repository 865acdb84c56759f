"""Experiment `benchmark`: every controller against BFC, over bodies and targets, with plain commands.

For every setup (body seed × target): on a fresh arm per controller, Graph_raw learning on
`learn_episodes` starts × 5 trials (learned controllers only), then Graph_ave on `eval_starts`
other starts × `trials` trials with the learner frozen. Rows: BFC (geometric), the paper's Type A
and Type B, the variants asked for, the package's default learned controller (`DEFAULT_LEARNED`,
always run) and the oracle (simulation only: it tries its commands on the true body first; perfect
one-step foresight, a greedy search and never a deployable controller). The default learned controller is
also evaluated after only `moonshot_episodes` learning episodes.

Summary per controller (`summary_table`): `never_worse_setups` (setups where mean_deg[k] ≤ BFC's +
0.1° for every k = 1..trials), `tension_ok_setups` (peak ≤ 1.05 × BFC's), `n_setups`, `mean_deg`
(averaged over setups), `trials_to_1deg_median`, `learn_episodes_to_converge_median`.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.design import Design
from olfc.errors import ConfigError
from olfc.experiments.common import check_design, design_field, make_arm
from olfc.experiments.harness import Run
from olfc.experiments.olfc_common import bfc_controller
from olfc.experiments.report import plt, save_figure
from olfc.learning.pretraining import PretrainConfig
from olfc.protocol import ProtocolConfig, draw_starts, parse_target_deg, run_graph, validate_target
from olfc.sim.oracle import OracleController
from olfc.variants import DEFAULT_LEARNED, PAPER_VARIANTS, VARIANTS, make_learned

__all__ = ["BenchmarkConfig", "default_targets_deg", "run", "summary_table"]

#: Seed of the two default targets drawn from the start box (fixed, so the default grid never moves).
TARGET_SEED = 0
#: Tolerances of the summary [deg] and [×].
NEVER_WORSE_MARGIN_DEG = 0.1
TENSION_MARGIN = 1.05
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


def summary_table(setups: list[dict], default_learned: str = DEFAULT_LEARNED) -> dict:
    """The benchmark summary of `setups` (see the module docstring); BFC is the reference row."""
    names = list(dict.fromkeys(n for s in setups for n in s["controllers"]))
    out: dict = {"default_learned": default_learned, "reference": "BFC"}
    for name in names:
        have = [s for s in setups if name in s["controllers"]]
        never_worse = tension_ok = 0
        to_1deg, to_converge, curves = [], [], []
        for s in have:
            row, bfc = s["controllers"][name], s["controllers"]["BFC"]
            mean, ref = np.asarray(row["mean_deg"], float), np.asarray(bfc["mean_deg"], float)
            never_worse += int(np.all(mean[1:] <= ref[1:] + NEVER_WORSE_MARGIN_DEG))
            tension_ok += int(row["peak_tension_N"] <= TENSION_MARGIN * bfc["peak_tension_N"])
            hit = np.flatnonzero(mean <= 1.0)
            to_1deg.append(float(hit[0]) if hit.size else np.inf)
            if "learn_episodes_to_converge" in row:
                c = row["learn_episodes_to_converge"]
                to_converge.append(np.inf if c is None else float(c))
            curves.append(mean)
        out[name] = {
            "n_setups": len(have),
            "never_worse_setups": never_worse,
            "tension_ok_setups": tension_ok,
            "mean_deg": np.mean(curves, axis=0),
            "trials_to_1deg_median": _median(to_1deg),
            "learn_episodes_to_converge_median": _median(to_converge) if to_converge else None,
        }
    return out


def _median(values: list[float]) -> float | None:
    """Median with 'never' as +inf; None when the median itself is never."""
    m = float(np.median(values)) if values else np.inf
    return m if np.isfinite(m) else None


def run(config: BenchmarkConfig, out_dir: Path, progress: bool = True, observation=None) -> dict:
    """Every setup of the grid; writes metrics.json, benchmark.png and benchmark.md. `observation` (optional, an
    `olfc.observing.Observation`) films and logs the first episode of each controller on the first setup."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    record = Run("benchmark", config, out_dir)
    grid = [(b, t) for b in config.body_seed_list() for t in config.target_list()]
    setups = []
    for i, (body_seed, theta_ref) in enumerate(tqdm(grid, desc="benchmark setups", disable=not progress)):
        setups.append(_setup(config, body_seed, theta_ref, progress=False, observation=observation if i == 0 else None))
    metrics = {
        "setups": setups,
        "summary": summary_table(setups),
        "oracle": "simulation only: best of the oracle's rollouts on the true body per step (one-step foresight)",
        "feedforward": "geometric model + zero offset (N_trial = 0, same for every controller)",
    }
    _plot(out_dir, metrics)
    extra = {} if observation is None else {"observed": observation.summary()}
    metrics = record.write(metrics, **extra)
    path = record.path
    from olfc.experiments.benchmark_report import render_page

    (out_dir / "benchmark.md").write_text(render_page(json.loads(path.read_text()), str(path)))
    return metrics


def _plot(out_dir: Path, m: dict) -> None:
    setups = m["setups"]
    n = len(setups)
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax, s in zip(axes.ravel(), setups, strict=False):
        for i, (name, row) in enumerate(s["controllers"].items()):
            style = {"BFC": "k-", "oracle": "k:"}.get(name, f"C{i}-")
            ax.plot(np.asarray(row["mean_deg"]), style, label=name, lw=2 if name == DEFAULT_LEARNED else 1)
        ax.set_yscale("log")
        ax.set_title(f"body {s['body_seed']}, θ_ref {np.round(s['target_deg']).astype(int).tolist()}", fontsize=8)
        ax.set_xlabel("N_trial")
        ax.grid(alpha=0.3, which="both")
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    axes[0, 0].set_ylabel("mean ‖θ_ref − θ‖₂ [deg]")
    axes[0, 0].legend(fontsize=6)
    save_figure(fig, out_dir, "benchmark.png")
