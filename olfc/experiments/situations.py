"""Experiment `situations` (paper Fig. 9, finding 6): a learned Type B in new situations.

Learn on `n_learn` starts in the normal situation, freeze, then evaluate Graph_ave(θ_ref, 5, n_eval)
before learning (normal), after learning (normal), with 3.6 kg in the hand and with the torso bent
45° forward. Each situation is a fresh arm with the same body seed; BFC runs in each for reference.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.experiments.common import make_arm
from olfc.experiments.olfc_common import bfc_controller, make_learned
from olfc.experiments.report import plt, save_figure, write_metrics
from olfc.learning.pretraining import PretrainConfig
from olfc.protocol import ProtocolConfig, draw_starts, parse_target_deg, run_graph, validate_target

__all__ = ["SituationsConfig", "run"]


@dataclass(frozen=True)
class SituationsConfig:
    seed: int = field(default=0, metadata={"help": "seed of starts and learning batches"})
    body_seed: int = field(default=0, metadata={"help": "seed of the simulated body's manufacturing errors"})
    target_deg: str = field(default="30,-30,30,-60,30", metadata={"help": "θ_ref 'S-r,S-p,S-y,E-p,E-y' [deg]"})
    variant: str = field(default="B", metadata={"help": "learned controller variant"})
    n_learn: int = field(default=10, metadata={"help": "learning episodes (paper: 10)"})
    n_eval: int = field(default=5, metadata={"help": "evaluation starts"})
    n_trial_eval: int = field(default=5, metadata={"help": "feedback steps per evaluation episode"})
    payload_kg: float = field(default=3.6, metadata={"help": "mass in the hand [kg]"})
    bend_deg: float = field(default=45.0, metadata={"help": "torso forward bend [deg]"})
    cache_dir: str = field(default="runs/cache", metadata={"help": "where pretrained networks are cached"})
    pretrain_samples: int = field(default=60000, metadata={"help": "geometric pretraining samples"})
    pretrain_epochs: int = field(default=150, metadata={"help": "geometric pretraining epochs"})

    def pretrain(self) -> PretrainConfig:
        return PretrainConfig(samples=self.pretrain_samples, epochs=self.pretrain_epochs)

    def __post_init__(self) -> None:
        parse_target_deg(self.target_deg)


def run(config: SituationsConfig, out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    arm, geo = make_arm(config.body_seed, config.seed)
    theta_ref = validate_target(parse_target_deg(config.target_deg), arm.joint_limits)
    rng = np.random.default_rng(config.seed)
    eval_starts, learn_starts = draw_starts(rng, config.n_eval), draw_starts(rng, config.n_learn)
    eval_proto = ProtocolConfig(n_trial_max=config.n_trial_eval, n_rand_max=config.n_eval)
    learn_proto = ProtocolConfig(n_trial_max=5, n_rand_max=config.n_learn)
    lc = make_learned(
        config.variant, geo, Path(config.cache_dir), config.seed, progress=progress, pretrain=config.pretrain()
    )
    metrics: dict = {"experiment": "situations"}
    metrics["before"] = run_graph(
        arm, lc.controller, theta_ref, eval_starts, geo.motor_lengths, eval_proto, progress=progress, desc="before"
    ).summary()
    arm, geo = make_arm(config.body_seed, config.seed)
    run_graph(
        arm,
        lc.controller,
        theta_ref,
        learn_starts,
        geo.motor_lengths,
        learn_proto,
        lc.learner,
        progress=progress,
        desc="learning",
    )
    lc.learner.frozen = True
    situations = {
        "learned": {},
        "payload": {"payload_kg": config.payload_kg},
        "bent": {"torso_bend_deg": config.bend_deg},
    }
    for name, overrides in situations.items():
        arm, geo_s = make_arm(config.body_seed, config.seed, **overrides)
        lc.controller.geo = geo_s  # same design, same offset: only the initial Δl_geo uses it
        metrics[name] = run_graph(
            arm, lc.controller, theta_ref, eval_starts, geo_s.motor_lengths, eval_proto, progress=progress, desc=name
        ).summary()
        arm, geo_s = make_arm(config.body_seed, config.seed, **overrides)
        metrics[f"BFC_{name}"] = run_graph(
            arm,
            bfc_controller(geo_s),
            theta_ref,
            eval_starts,
            geo_s.motor_lengths,
            eval_proto,
            progress=progress,
            desc=f"BFC {name}",
        ).summary()
    metrics.update(
        {
            "target_deg": np.rad2deg(theta_ref),
            "runtime_s": time.perf_counter() - t0,
            "seed": config.seed,
            "body_seed": config.body_seed,
            "config": dataclasses.asdict(config),
        }
    )
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, key in enumerate(("before", "learned", "payload", "bent")):
        axes[0].plot(metrics[key]["mean_deg"], "-o", color=f"C{i}", label=key)
        axes[1].plot(metrics[key]["tension_norm_N"], "-o", color=f"C{i}", label=key)
        if key != "before":
            axes[0].plot(metrics[f"BFC_{key}"]["mean_deg"], ":", color=f"C{i}", label=f"BFC {key}")
    axes[0].set_ylabel("mean ‖θ_ref − θ_cur‖₂ [deg]")
    axes[0].set_yscale("log")
    axes[1].set_ylabel("mean ‖f‖₂ [N]")
    for ax in axes:
        ax.set_xlabel("N_trial")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    save_figure(fig, out_dir, "situations.png")
    write_metrics(out_dir, metrics)
    return metrics
