"""Command `jmm`: train the joint-muscle mapping h(θ, f) → l and save it as a checkpoint.

Geometric pretraining (cached), then training on the body's own sensor data collected at rest after
`self_body_samples` random commands (the self-body image). Writes `jmm_self_body.pt` + `.json`,
`metrics.json` (fit errors before/after on held-out sensor samples, per muscle) and `jmm_fit.png`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.experiments.common import build_self_body_jmm, check_design, design_field, make_arm
from olfc.experiments.harness import Run
from olfc.experiments.report import plt, save_figure

__all__ = ["JMMTrainConfig", "run"]


@dataclass(frozen=True)
class JMMTrainConfig:
    seed: int = field(default=0, metadata={"help": "seed of the random commands and the training"})
    body_seed: int = field(default=0, metadata={"help": "seed of the simulated body's manufacturing errors"})
    self_body_samples: int = field(default=300, metadata={"help": "random commands for the self-body data"})
    self_body_noise_mm: float = field(default=3.0, metadata={"help": "noise on self-body commands [mm]"})
    cache_dir: str = field(default="runs/cache", metadata={"help": "where the pretrained JMM is cached"})
    design: str = design_field()

    def __post_init__(self) -> None:
        check_design(self.design)


def run(config: JMMTrainConfig, out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    record = Run("jmm", config, out_dir)
    arm, geo = make_arm(config.body_seed, config.seed, config.design)
    muscles = geo.muscle_names
    jmms = build_self_body_jmm(
        arm,
        geo,
        config.self_body_samples,
        config.self_body_noise_mm,
        config.seed,
        Path(config.cache_dir),
        progress=progress,
    )
    data = jmms.data
    test = slice(int(0.8 * len(data.theta)), None)
    err = {
        k: (j.lengths(data.theta[test], data.tension[test]) - data.length[test]) * 1e3
        for k, j in (("before", jmms.before), ("after", jmms.after))
    }
    path = jmms.after.save(out_dir / "jmm_self_body.pt", {"body_seed": config.body_seed, "seed": config.seed})
    metrics = {
        "checkpoint": str(path),
        "geometric_fit_mm_rms": jmms.geometric_fit_mm_rms,
        "sensor_fit_before_mm_rms": jmms.sensor_fit_before_mm_rms,
        "sensor_fit_after_mm_rms": jmms.sensor_fit_mm_rms,
        "sensor_fit_per_muscle_mm_rms": {
            k: dict(zip(muscles, np.sqrt(np.mean(e**2, axis=0)), strict=True)) for k, e in err.items()
        },
        "self_body_samples": len(data.theta),
        "self_body_rejected": data.rejected,
    }
    fig, ax = plt.subplots(figsize=(9, 3.6))
    x = np.arange(len(muscles))
    for off, (k, e) in enumerate(err.items()):
        ax.bar(x + (off - 0.5) * 0.4, np.sqrt(np.mean(e**2, axis=0)), width=0.4, label=f"JMM {k} sensor training")
    ax.set_xticks(x, muscles, rotation=30, ha="right")
    ax.set_ylabel("held-out RMS error [mm]")
    ax.grid(alpha=0.3, axis="y")
    ax.legend()
    save_figure(fig, out_dir, "jmm_fit.png")
    metrics = record.write(metrics)
    return metrics
