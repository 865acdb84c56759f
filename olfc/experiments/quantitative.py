"""Experiment `quantitative` (finding 7): generalisation over random targets.

`n_targets` random θ_ref from the start box; Graph_ave(θ_ref, 5, n_eval) for each with the
pretrained Type B (`before`), then online learning over `n_moves` random-to-random episodes (random
start, random target, 5 feedback steps each), then the same evaluation frozen (`after`). Reports per
target the mean and variance at N_trial = 1 and 5, and BFC on the same targets and starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.design import get_design
from olfc.experiments.common import make_arm
from olfc.experiments.harness import Run
from olfc.experiments.olfc_common import ExperimentBase, bfc_controller
from olfc.experiments.report import plt, save_figure
from olfc.protocol import ProtocolConfig, draw_starts, run_episode, run_graph
from olfc.variants import make_learned

__all__ = ["QuantitativeConfig", "run"]


@dataclass(frozen=True)
class QuantitativeConfig(ExperimentBase):
    variant: str = field(default="B", metadata={"help": "learned controller variant"})
    n_targets: int = field(default=5, metadata={"help": "random targets (paper: 5)"})
    n_moves: int = field(default=20, metadata={"help": "random-to-random learning episodes (paper: 20)"})
    n_eval: int = field(default=5, metadata={"help": "evaluation starts per target (paper N_rand: 5)"})


def _evaluate(arm, controller, targets, starts, ff, proto, progress, desc) -> dict:
    out = {"n1": [], "n5": [], "n1_var": [], "n5_var": [], "mean_deg": []}
    for theta_ref in tqdm(targets, desc=desc, disable=not progress, leave=False):
        g = run_graph(arm, controller, theta_ref, starts, ff, proto)
        out["n1"].append(g.mean_deg[1])
        out["n5"].append(g.mean_deg[5])
        out["n1_var"].append(g.var_deg2[1])
        out["n5_var"].append(g.var_deg2[5])
        out["mean_deg"].append(g.mean_deg)
    return {
        "n1_mean_deg": out["n1"],
        "n5_mean_deg": out["n5"],
        "n1_var_deg2": out["n1_var"],
        "n5_var_deg2": out["n5_var"],
        "mean_deg_per_target": out["mean_deg"],
    }


def run(config: QuantitativeConfig, out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    record = Run("quantitative", config, out_dir)
    rng = np.random.default_rng(config.seed)
    box = get_design(config.design).start_range_deg
    targets = draw_starts(rng, config.n_targets, box)
    starts = draw_starts(rng, config.n_eval, box)
    proto = ProtocolConfig(n_trial_max=5, n_rand_max=config.n_eval)
    arm, geo = make_arm(config.body_seed, config.seed, config.design)
    lc = make_learned(
        config.variant, geo, Path(config.cache_dir), config.seed, progress=progress, pretrain=config.pretrain()
    )
    metrics: dict = {}
    metrics["BFC"] = _evaluate(arm, bfc_controller(geo), targets, starts, geo.motor_lengths, proto, progress, "BFC")
    arm, geo = make_arm(config.body_seed, config.seed, config.design)
    metrics["before"] = _evaluate(arm, lc.controller, targets, starts, geo.motor_lengths, proto, progress, "before")
    learn_starts, learn_targets = draw_starts(rng, config.n_moves, box), draw_starts(rng, config.n_moves, box)
    for s, t in tqdm(
        list(zip(learn_starts, learn_targets, strict=True)), desc="learning", disable=not progress, leave=False
    ):
        run_episode(arm, lc.controller, t, s, geo.motor_lengths, proto, lc.learner)
    lc.learner.frozen = True
    metrics["after"] = _evaluate(arm, lc.controller, targets, starts, geo.motor_lengths, proto, progress, "after")
    b, a = np.array(metrics["before"]["n1_mean_deg"]), np.array(metrics["after"]["n1_mean_deg"])
    metrics["n1_after_below_before_every_target"] = bool(np.all(a < b))
    metrics.update(
        {
            "targets_deg": np.rad2deg(targets),
            "starts_deg": np.rad2deg(starts),
            "samples_stored": len(lc.learner.store),
        }
    )
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    x = np.arange(config.n_targets)
    for ax, key in zip(axes, ("n1_mean_deg", "n5_mean_deg"), strict=True):
        for off, (name, color) in enumerate((("before", "C0"), ("after", "C1"), ("BFC", "k"))):
            ax.bar(x + (off - 1) * 0.27, metrics[name][key], width=0.27, color=color, label=name)
        ax.set_xlabel("target")
        ax.set_ylabel(f"mean error at N_trial = {key[1]} [deg]")
        ax.legend()
        ax.grid(alpha=0.3, axis="y")
    save_figure(fig, out_dir, "quantitative.png")
    metrics = record.write(metrics)
    return metrics
