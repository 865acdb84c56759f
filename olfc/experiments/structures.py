"""Experiment `structures` (paper Fig. 6–7, findings 3 and 4): Type A vs Type B, and variants.

For every variant, on a fresh arm (same body and seed, so the same starts):
- `before`: Graph_ave(θ_ref, 10, n_eval) with the pretrained network, no learning;
- `during`: Graph_raw(θ_ref, 5, n_learn) with online learning on (the paper's Fig. 6 top);
- `after`: Graph_ave(θ_ref, 10, n_eval) with the learned network frozen (the paper's 5 trials are
  the first 6 entries; trials 6..10 show whether the method stalls);
- `noise` (Type A and B only): the same learning with U[0, 5 mm) added to the stored Δl (noise on the label), then
  `noise.after`;
- `noise_command`: the same learning with U[0, 5 mm) added to every executed command (actuator noise;
  the learner stores the executed Δl), then `noise_command.after` (both readings of the paper's
  finding 4).
BFC (geometric) runs on the same evaluation starts. `episodes_to_converge`: the first learning
episode (1-based) whose last error is ≤ `converge_deg`, or None.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.control.command_noise import NoisyCommandBody
from olfc.experiments.harness import Run
from olfc.experiments.olfc_common import (
    TargetExperiment,
    bfc_controller,
    first_below,
    make_body,
    setup,
)
from olfc.experiments.report import plt, save_figure
from olfc.protocol import run_graph
from olfc.variants import PAPER_VARIANTS, VARIANT_DESCRIPTIONS, VARIANTS, make_learned

__all__ = ["StructuresConfig", "run"]


@dataclass(frozen=True)
class StructuresConfig(TargetExperiment):
    variants: str = field(
        default=",".join(v for v in VARIANTS if v != "band_edge"),
        metadata={"help": f"comma list from {','.join(VARIANTS)}"},
    )
    n_trial_learn: int = field(default=5, metadata={"help": "feedback steps per learning episode, paper: 5"})
    n_trial_eval: int = field(default=10, metadata={"help": "feedback steps per evaluation episode"})
    noise_mm: float = field(default=5.0, metadata={"help": "upper bound of the uniform noise on stored Δl [mm]"})
    with_noise: bool = field(default=True, metadata={"help": "also run the noisy-learning comparison"})
    converge_deg: float = field(default=2.0, metadata={"help": "threshold of episodes_to_converge [deg]"})

    def __post_init__(self) -> None:
        super().__post_init__()
        from olfc.errors import ConfigError

        bad = [v for v in self.variant_list() if v not in VARIANTS]
        if bad:
            raise ConfigError(f"unknown variants {bad}; choose from {list(VARIANTS)}")

    def variant_list(self) -> list[str]:
        return [v.strip() for v in self.variants.split(",") if v.strip()]


def run(config: StructuresConfig, out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    record = Run("structures", config, out_dir)
    su = setup(config, config.n_trial_learn)
    arm, geo, theta_ref = su.arm, su.geo, su.theta_ref
    eval_starts, learn_starts, eval_proto, learn_proto = su.eval_starts, su.learn_starts, su.eval_proto, su.learn_proto
    cache = Path(config.cache_dir)

    bfc = run_graph(
        arm, bfc_controller(geo), theta_ref, eval_starts, geo.motor_lengths, eval_proto, progress=progress, desc="BFC"
    )
    metrics: dict = {"BFC": bfc.summary()}
    variants = config.variant_list()
    for variant in tqdm(variants, desc="variants", disable=not progress):
        res: dict = {"description": VARIANT_DESCRIPTIONS[variant]}
        noisy = [("noise", config.noise_mm * 1e-3), ("noise_command", config.noise_mm * 1e-3)]
        runs = [("clean", 0.0)] + (noisy if config.with_noise and variant in PAPER_VARIANTS else [])
        for label, noise in runs:
            arm, geo = make_body(config, theta_ref)
            if label == "noise_command":  # the executed command is noisy; the learner stores what was executed
                arm = NoisyCommandBody(arm, noise, rng=config.seed + 303)
            lc = make_learned(
                variant,
                geo,
                cache,
                config.seed,
                noise_m=noise if label == "noise" else 0.0,
                progress=progress,
                pretrain=config.pretrain(),
            )
            ff = geo.motor_lengths
            t_learn = time.perf_counter()
            if label == "clean":
                before = run_graph(
                    arm,
                    lc.controller,
                    theta_ref,
                    eval_starts,
                    ff,
                    eval_proto,
                    progress=progress,
                    desc=f"{variant} before",
                )
                res["before"] = before.summary()
            during = lc.learn(
                arm,
                theta_ref,
                learn_starts,
                ff,
                learn_proto,
                progress,
                f"{variant} learning{' (noise)' if noise else ''}",
            )
            learn_s = time.perf_counter() - t_learn
            after = run_graph(
                arm, lc.controller, theta_ref, eval_starts, ff, eval_proto, progress=progress, desc=f"{variant} after"
            )
            if label == "clean":
                res["during"] = {"raw_deg": during.raw_deg, **during.summary()}
                res["after"] = after.summary()
                first = first_below(during.raw_deg[:, -1], config.converge_deg)  # 0-based episode index
                res["episodes_to_converge"] = None if first is None else first + 1  # 1-based, as documented
                if lc.network is not None:
                    res["samples_stored"] = len(lc.learner.store)
                    res["updates"] = lc.learner.updates
                res["learning_wall_s"] = learn_s
                if hasattr(lc.controller, "fallbacks"):
                    res["fallback_steps"] = lc.controller.fallbacks
            else:
                res[label] = {"during": {"raw_deg": during.raw_deg}, "after": after.summary()}
        res["never_worse_than_BFC"] = bool(np.all(res["after"]["mean_deg"][1:] <= bfc.mean_deg[1:] + 1e-9))
        res["peak_tension_at_or_below_BFC"] = bool(res["after"]["peak_tension_N"] <= bfc.summary()["peak_tension_N"])
        metrics[variant] = res
    metrics.update(
        {
            "target_deg": np.rad2deg(theta_ref),
            "eval_starts_deg": np.rad2deg(eval_starts),
            "learn_starts_deg": np.rad2deg(learn_starts),
            "feedforward": "geometric model + zero offset (N_trial = 0, same for every controller)",
        }
    )
    _plot(out_dir, metrics, variants)
    metrics = record.write(metrics)
    return metrics


def _plot(out_dir: Path, m: dict, variants: list[str]) -> None:
    n = len(variants)
    fig, axes = plt.subplots(2, n, figsize=(3.6 * n, 7), squeeze=False)
    for i, v in enumerate(variants):
        raw = np.asarray(m[v]["during"]["raw_deg"])
        ax = axes[0, i]
        for k, row in enumerate(raw):
            ax.plot(row, color=plt.cm.viridis(k / max(1, len(raw) - 1)), lw=1)
        ax.set_title(f"{v}: during learning")
        ax.set_yscale("log")
        ax.set_xlabel("N_trial")
        ax = axes[1, i]
        for key, style in (("before", "C0"), ("after", "C1")):
            mean = np.asarray(m[v][key]["mean_deg"])
            ax.errorbar(
                np.arange(len(mean)), mean, yerr=np.sqrt(m[v][key]["var_deg2"]), color=style, label=key, capsize=2
            )
        if "noise" in m[v]:
            ax.plot(m[v]["noise"]["after"]["mean_deg"], "C3--", label="after, noise on stored Δl")
        if "noise_command" in m[v]:
            ax.plot(m[v]["noise_command"]["after"]["mean_deg"], "C4-.", label="after, noise on the command")
        ax.plot(m["BFC"]["mean_deg"], "k:", label="BFC")
        ax.set_yscale("log")
        ax.set_xlabel("N_trial")
        ax.set_title(f"{v}: peak {m[v]['after']['peak_tension_N']:.0f} N")
        ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("‖θ_ref − θ_cur‖₂ [deg] (each episode)")
    axes[1, 0].set_ylabel("mean ± std over starts [deg]")
    for ax in axes.ravel():
        ax.grid(alpha=0.3, which="both")
    save_figure(fig, out_dir, "structures.png")
