"""Experiment `bfc` (paper Fig. 4, finding 2): basic feedback control before/after self-body training.

θ_ref (default θ_0), N_trial^max = 10, N_rand^max = 5. BFC runs with the JMM trained on geometric
data only ("before") and after training on the body's own sensor data ("after"), and the geometric
variant Δl_geo with the geometric feed-forward ("geometric"), all from the same start postures.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.control import BasicFeedback, GeometricFeedback
from olfc.experiments.common import (
    PAPER_TARGET_DEG,
    build_self_body_jmm,
    check_design,
    design_field,
    make_arm,
    resolve_target_deg,
)
from olfc.experiments.harness import Run
from olfc.experiments.report import plt, save_figure
from olfc.protocol import ProtocolConfig, draw_starts, parse_target_deg, run_graph, validate_target

__all__ = ["BFCConfig", "run"]


@dataclass(frozen=True)
class BFCConfig:
    """Configuration of the BFC experiment (paper values as defaults)."""

    seed: int = field(default=0, metadata={"help": "seed of start postures, data collection, noise"})
    body_seed: int = field(default=0, metadata={"help": "seed of the simulated body's manufacturing errors"})
    target_deg: str = field(
        default=PAPER_TARGET_DEG,
        metadata={"help": "θ_ref, one angle per joint [deg] (default: the paper's θ_0; another design's θ_0 there)"},
    )
    n_trial_max: int = field(default=10, metadata={"help": "feedback steps per episode"})
    n_rand_max: int = field(default=5, metadata={"help": "random start postures"})
    self_body_samples: int = field(default=300, metadata={"help": "random commands for the self-body data"})
    self_body_noise_mm: float = field(default=3.0, metadata={"help": "noise on self-body commands [mm]"})
    cache_dir: str = field(default="runs/cache", metadata={"help": "where the pretrained JMM is cached"})
    friction_scale: float = field(
        default=1.0, metadata={"help": "scale of the body's joint friction (0: no friction, no hysteresis source)"}
    )
    site_error_mm: float = field(
        default=2.5, metadata={"help": "std of the body's muscle-site errors against the design [mm]"}
    )
    design: str = design_field()

    def __post_init__(self) -> None:
        object.__setattr__(self, "target_deg", resolve_target_deg(self.target_deg, self.design))
        parse_target_deg(self.target_deg, self.design)
        from olfc.errors import ConfigError

        if not (np.isfinite(self.friction_scale) and 0.0 <= self.friction_scale <= 10.0):
            raise ConfigError(f"--friction-scale must be within [0, 10], got {self.friction_scale}")
        if not (np.isfinite(self.site_error_mm) and 0.0 <= self.site_error_mm <= 20.0):
            raise ConfigError(f"--site-error-mm must be within [0, 20] mm, got {self.site_error_mm}")

    def body_overrides(self) -> dict:
        """`SimArmConfig` fields this experiment changes."""
        from olfc.sim import SimArmConfig

        friction = tuple(self.friction_scale * f for f in SimArmConfig(design=self.design).joint_friction_Nm)
        return {"joint_friction_Nm": friction, "site_error_mm": self.site_error_mm}


def run(config: BFCConfig, out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    record = Run("bfc", config, out_dir)
    design = check_design(config.design)
    arm, geo = make_arm(config.body_seed, config.seed, config.design, **config.body_overrides())
    theta_ref = validate_target(parse_target_deg(config.target_deg, design), arm.joint_limits, arm.joint_names)
    proto = ProtocolConfig(
        n_trial_max=config.n_trial_max, n_rand_max=config.n_rand_max, start_range_deg=design.start_range_deg.copy()
    )
    starts = draw_starts(np.random.default_rng(config.seed), proto.n_rand_max, proto.start_range_deg)

    jmms = build_self_body_jmm(
        arm,
        geo,
        config.self_body_samples,
        config.self_body_noise_mm,
        config.seed,
        Path(config.cache_dir),
        progress=progress,
    )
    results = {}
    for key, jmm in (("before", jmms.before), ("after", jmms.after)):
        results[key] = run_graph(
            arm,
            BasicFeedback(jmm),
            theta_ref,
            starts,
            lambda q, j=jmm: j.lengths(q, proto.f_const_N),
            proto,
            progress=progress,
            desc=f"BFC {key}",
        )
    results["geometric"] = run_graph(
        arm,
        GeometricFeedback(geo),
        theta_ref,
        starts,
        geo.motor_lengths,
        proto,
        progress=progress,
        desc="BFC geometric",
    )
    before, after = results["before"].mean_deg, results["after"].mean_deg
    metrics = {
        **{k: r.summary() for k, r in results.items()},
        "ratio_trial0_after_over_before": float(after[0] / before[0]),
        "trials_to_reach_deg": {
            k: {str(t): _first_below(r.mean_deg, t) for t in (5.0, 2.0, 1.0)} for k, r in results.items()
        },
        "jmm": {
            "geometric_fit_mm_rms": jmms.geometric_fit_mm_rms,
            "sensor_fit_before_mm_rms": jmms.sensor_fit_before_mm_rms,
            "sensor_fit_after_mm_rms": jmms.sensor_fit_mm_rms,
            "self_body_samples": len(jmms.data.theta),
            "self_body_rejected": jmms.data.rejected,
            "data_coverage": tension_coverage(jmms.data.tension, proto.f_const_N),
        },
        "target_deg": np.rad2deg(theta_ref),
        "starts_deg": np.rad2deg(starts),
    }
    jmms.after.save(out_dir / "jmm_self_body.pt", {"body_seed": config.body_seed, "seed": config.seed})
    _plot(out_dir, results)
    metrics = record.write(metrics, protocol=dataclasses.asdict(proto), body_config=arm.config.to_dict())
    return metrics


def tension_coverage(tension: np.ndarray, f_const_N: float) -> dict:
    """How well the self-body data cover the feed-forward query h(θ, f_const) in the tension inputs.

    At rest on a friction body the tensions are far from uniform: some muscles slack, others pulling
    hard. Returns the median tension [N], the share of slack entries (< 1 N), the share of samples
    with every muscle within f_const ± 15 N, and the RMS distance [N] from the f_const vector to the
    nearest sample next to the median nearest-neighbour distance between samples.
    """
    f = np.asarray(tension, float)
    if len(f) < 2:
        return {}
    to_query = np.sqrt(np.mean((f - f_const_N) ** 2, axis=1))
    pair = np.sqrt(np.mean((f[:, None, :] - f[None, :, :]) ** 2, axis=2))
    np.fill_diagonal(pair, np.inf)
    return {
        "median_tension_N": float(np.median(f)),
        "slack_share": float(np.mean(f < 1.0)),
        "share_all_within_15N_of_f_const": float(np.mean(np.all(np.abs(f - f_const_N) <= 15.0, axis=1))),
        "f_const_nearest_sample_rms_N": float(to_query.min()),
        "sample_nearest_neighbour_rms_N_median": float(np.median(pair.min(axis=1))),
    }


def _first_below(curve: np.ndarray, threshold: float) -> int | None:
    hit = np.flatnonzero(curve <= threshold)
    return int(hit[0]) if hit.size else None


def _plot(out_dir: Path, results: dict) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    labels = {
        "before": "BFC, JMM before sensor training",
        "after": "BFC, JMM after sensor training",
        "geometric": "BFC, geometric model",
    }
    for key, r in results.items():
        x = np.arange(len(r.mean_deg))
        axes[0].errorbar(x, r.mean_deg, yerr=np.sqrt(r.var_deg2), capsize=3, marker="o", label=labels[key])
        for raw in r.raw_deg:
            axes[1].plot(x, raw, lw=0.8, alpha=0.7, color={"before": "C0", "after": "C1", "geometric": "C2"}[key])
    axes[0].set_title("Graph_ave: mean ± std over starts")
    axes[1].set_title("Graph_raw: every start")
    for ax in axes:
        ax.set_xlabel("N_trial")
        ax.set_ylabel("‖θ_ref − θ_cur‖₂ [deg]")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend()
    save_figure(fig, out_dir, "bfc.png")
