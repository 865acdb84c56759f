"""Experiment `situations` (paper Fig. 9, finding 6): a learned Type B in new situations.

Learn on `n_learn` starts in the normal situation, freeze, then evaluate Graph_ave(θ_ref, 5, n_eval)
before learning (normal), after learning (normal), with 3.6 kg in the hand and with the torso bent
45° forward. Each situation is a fresh arm with the same body seed; BFC runs in each for reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.experiments.harness import Run
from olfc.experiments.olfc_common import TargetExperiment, bfc_controller, make_body, setup
from olfc.experiments.report import plt, save_figure
from olfc.protocol import run_graph
from olfc.variants import make_learned

__all__ = ["SituationsConfig", "run"]


@dataclass(frozen=True)
class SituationsConfig(TargetExperiment):
    variant: str = field(default="B", metadata={"help": "learned controller variant"})
    payload_kg: float = field(default=3.6, metadata={"help": "mass in the hand [kg]"})
    bend_deg: float = field(default=45.0, metadata={"help": "torso forward bend [deg]"})


def run(config: SituationsConfig, out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    record = Run("situations", config, out_dir)
    su = setup(config)
    arm, geo, theta_ref = su.arm, su.geo, su.theta_ref
    eval_starts, learn_starts, eval_proto, learn_proto = su.eval_starts, su.learn_starts, su.eval_proto, su.learn_proto
    lc = make_learned(
        config.variant, geo, Path(config.cache_dir), config.seed, progress=progress, pretrain=config.pretrain()
    )
    metrics: dict = {}
    metrics["before"] = run_graph(
        arm, lc.controller, theta_ref, eval_starts, geo.motor_lengths, eval_proto, progress=progress, desc="before"
    ).summary()
    arm, geo = make_body(config, theta_ref)
    lc.learn(arm, theta_ref, learn_starts, geo.motor_lengths, learn_proto, progress)
    situations = {
        "learned": {},
        "payload": {"payload_kg": config.payload_kg},
        "bent": {"torso_bend_deg": config.bend_deg},
    }
    for name, overrides in situations.items():
        arm, geo_s = make_body(config, theta_ref, **overrides)
        lc.controller.geo = geo_s  # same design, same offset: only the initial Δl_geo uses it
        metrics[name] = run_graph(
            arm, lc.controller, theta_ref, eval_starts, geo_s.motor_lengths, eval_proto, progress=progress, desc=name
        ).summary()
        arm, geo_s = make_body(config, theta_ref, **overrides)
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
    metrics = record.write(metrics)
    return metrics
