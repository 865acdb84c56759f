"""Experiment `losses` (paper Fig. 8, finding 5): Type B with L0, L1 and L2 after online learning.

For each loss, on a fresh arm: learn over `n_learn` episodes (Graph_raw(θ_ref, 5, n_learn)) with
that loss in the controller, freeze, then Graph_ave(θ_ref, n_trial_eval, n_eval). Reports the error
and the tension norm ‖f‖₂ per trial (mean and variance over starts), with BFC for reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.control.losses import LOSSES
from olfc.experiments.harness import Run
from olfc.experiments.olfc_common import TargetExperiment, bfc_controller, make_body, setup
from olfc.experiments.report import plt, save_figure
from olfc.protocol import run_graph
from olfc.variants import make_learned

__all__ = ["LossesConfig", "run"]


@dataclass(frozen=True)
class LossesConfig(TargetExperiment):
    variant: str = field(default="B", metadata={"help": "Type B variant whose loss is changed"})


def run(config: LossesConfig, out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    record = Run("losses", config, out_dir)
    su = setup(config)
    arm, geo, theta_ref = su.arm, su.geo, su.theta_ref
    eval_starts, learn_starts, eval_proto, learn_proto = su.eval_starts, su.learn_starts, su.eval_proto, su.learn_proto
    bfc = run_graph(arm, bfc_controller(geo), theta_ref, eval_starts, geo.motor_lengths, eval_proto)
    metrics: dict = {"BFC": bfc.summary()}
    for loss in tqdm(LOSSES, desc="losses", disable=not progress):
        arm, geo = make_body(config, theta_ref)
        lc = make_learned(
            config.variant,
            geo,
            Path(config.cache_dir),
            config.seed,
            loss=loss,
            progress=progress,
            pretrain=config.pretrain(),
        )
        during = lc.learn(arm, theta_ref, learn_starts, geo.motor_lengths, learn_proto, progress, f"{loss} learning")
        after = run_graph(
            arm,
            lc.controller,
            theta_ref,
            eval_starts,
            geo.motor_lengths,
            eval_proto,
            progress=progress,
            desc=f"{loss} after",
        )
        s = after.summary()
        metrics[loss] = {**s, "during": {"raw_deg": during.raw_deg, "tension_norm_N": during.tension_norm_raw_N}}
    metrics.update(
        {
            "target_deg": np.rad2deg(theta_ref),
            "alpha_paper_rad_per_mm": 0.0003,
        }
    )
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for key in (*LOSSES, "BFC"):
        r = metrics[key]
        style = "k:" if key == "BFC" else "-o"
        axes[0].plot(r["mean_deg"], style, label=key)
        axes[1].errorbar(
            np.arange(len(r["tension_norm_N"])),
            r["tension_norm_N"],
            yerr=np.sqrt(r["tension_norm_var_N2"]),
            label=key,
            capsize=2,
        )
    axes[0].set_ylabel("mean ‖θ_ref − θ_cur‖₂ [deg]")
    axes[0].set_yscale("log")
    axes[1].set_ylabel("mean ‖f‖₂ [N] (± std)")
    for ax in axes:
        ax.set_xlabel("N_trial")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    save_figure(fig, out_dir, "losses.png")
    metrics = record.write(metrics)
    return metrics
