"""Experiment `model-accuracy`: how well the band-edge controller's learned model knows the simulated body.

Simulation only (it reads the true body's path lengths). On one body and target: the band-edge controller
learns on `learn_episodes` starts × 5 trials (as in `benchmark`), then, frozen, runs `eval_starts` episodes
of `trials` steps. Two figures per evaluation step:

- **one-step prediction error** [deg]: ‖θ_after − θ_pred‖₂ between where the body came to rest and where
  the model (`olfc.statics.predict_rest`) said the chosen command would land, grouped by the largest
  predicted tension change of that command, max_i |f'_i − f_i| [N];
- **torque-model error** [N·m] per joint at the rest reached: (G_model − G_true)ᵀ f with the measured
  tensions f, G_true = ∂l/∂θ of the true body (central differences of its path lengths), for the design
  Jacobian and for the learned one, grouped by the rest's peak tension [N]. Compare with the joints'
  friction bands (`friction_Nm`): an error of the band's size leaves the model unable to tell a held
  joint from one about to break away.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.control.band_edge import BandEdgeController
from olfc.errors import ConfigError
from olfc.experiments.benchmark import default_targets_deg
from olfc.experiments.common import check_design, design_field, make_arm
from olfc.experiments.harness import Run
from olfc.experiments.report import save_figure
from olfc.protocol import ProtocolConfig, draw_starts, parse_target_deg, run_graph
from olfc.statics import LearnedStatics, predict_rest

__all__ = ["ModelAccuracyConfig", "run"]

CHANGE_BANDS_N = (0.0, 20.0, 50.0, 100.0, 200.0, 400.0, np.inf)
PEAK_BANDS_N = (0.0, 100.0, 300.0, np.inf)


@dataclass(frozen=True)
class ModelAccuracyConfig:
    """Options of `olfc-experiment model-accuracy` (deg at the edge)."""

    body_seed: int = field(default=0, metadata={"help": "seed of the simulated body's manufacturing errors"})
    target_deg: str = field(
        default="", metadata={"help": "θ_ref, one angle per joint [deg] (default: the benchmark's second)"}
    )
    seed: int = field(default=0, metadata={"help": "seed of the start postures"})
    learn_episodes: int = field(default=10, metadata={"help": "learning episodes (5 trials each)"})
    eval_starts: int = field(default=5, metadata={"help": "evaluation episodes"})
    trials: int = field(default=10, metadata={"help": "feedback steps per evaluation episode"})
    design: str = design_field()

    def __post_init__(self) -> None:
        check_design(self.design)
        if self.body_seed < 0 or self.seed < 0:
            raise ConfigError(f"--body-seed and --seed must be >= 0, got {self.body_seed}, {self.seed}")
        for name in ("learn_episodes", "eval_starts", "trials"):
            if getattr(self, name) < 1:
                raise ConfigError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(self, name)}")
        self.theta_ref()

    def theta_ref(self) -> np.ndarray:
        """θ_ref [rad], (n_joints,)."""
        d = check_design(self.design)
        if self.target_deg.strip():
            return parse_target_deg(self.target_deg, d)
        return np.deg2rad(default_targets_deg(d)[1])


class _RecordingBandEdge(BandEdgeController):
    """The band-edge controller, recording what its model predicted for each command it sent."""

    def reset(self) -> None:
        super().reset()
        self.pending: tuple[np.ndarray, float] | None = None  # (θ_pred [rad], predicted tension change [N])

    def plan_step(self, state, theta_ref):
        dl = super().plan_step(state, theta_ref)
        length_new = np.asarray(state.length, float) + dl
        theta_pred, f_pred = predict_rest(self.statics, state, length_new, self.current_edges())
        self.pending = (theta_pred, float(np.max(np.abs(f_pred - np.asarray(state.tension, float)))))
        return dl


class _Probe:
    """The learner hook of the evaluation: compares each rest with the prediction and the true moment arms."""

    def __init__(self, arm, controller: _RecordingBandEdge) -> None:
        self.arm, self.controller = arm, controller
        self.misses: list[tuple[float, float]] = []  # (tension change [N], ‖θ − θ_pred‖ [deg])
        self.torque: list[tuple[float, np.ndarray, np.ndarray]] = []  # (peak [N], design error, learned error)

    def observe_states(self, before, after, executed_delta) -> None:
        if self.controller.pending is not None:
            theta_pred, change = self.controller.pending
            self.misses.append((change, float(np.rad2deg(np.linalg.norm(np.asarray(after.theta) - theta_pred)))))
            self.controller.pending = None
        theta, f = self.arm.true_theta(), np.asarray(after.tension, float)
        g_true = self.arm.moment_arms(theta)  # (n_muscles, n_joints) [m/rad]
        st = self.controller.statics
        design = -(st.jacobian(after.theta) - g_true).T @ f
        learned = -(st.corrected_jacobian(after.theta) - g_true).T @ f
        self.torque.append((float(f.max()), design, learned))


def _bands(edges) -> list[tuple[str, float, float]]:
    """(label, low, high) per band of successive `edges`."""
    return [(f"{lo:.0f}-{hi:.0f}" if np.isfinite(hi) else f">{lo:.0f}", lo, hi) for lo, hi in itertools.pairwise(edges)]


def _rms(values: list[np.ndarray]) -> list[float] | None:
    return np.sqrt(np.mean(np.square(values), axis=0)).tolist() if values else None


def run(config: ModelAccuracyConfig, out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    record = Run("model-accuracy", config, out_dir)
    theta_ref = config.theta_ref()
    arm, geo = make_arm(config.body_seed, 0, config.design)
    rng = np.random.default_rng(config.seed)
    box = geo.design.start_range_deg
    eval_starts, learn_starts = draw_starts(rng, config.eval_starts, box), draw_starts(rng, config.learn_episodes, box)
    statics = LearnedStatics(geo)
    controller = _RecordingBandEdge(statics)
    learn = ProtocolConfig(n_trial_max=5)
    run_graph(arm, controller, theta_ref, learn_starts, geo.motor_lengths, learn, learner=statics)
    statics.frozen = True
    probe = _Probe(arm, controller)
    graph = run_graph(
        arm,
        controller,
        theta_ref,
        eval_starts,
        geo.motor_lengths,
        ProtocolConfig(n_trial_max=config.trials),
        learner=probe,
        progress=progress,
        desc="evaluation",
    )
    prediction = []
    for name, lo, hi in _bands(CHANGE_BANDS_N):
        miss = np.array([m for c, m in probe.misses if lo <= c < hi])
        prediction.append(
            {
                "tension_change_N": name,
                "n": int(miss.size),
                "median_deg": float(np.median(miss)) if miss.size else None,
                "p90_deg": float(np.percentile(miss, 90)) if miss.size else None,
            }
        )
    torque = []
    for name, lo, hi in _bands(PEAK_BANDS_N):
        rows = [(d, learned) for p, d, learned in probe.torque if lo <= p < hi]
        torque.append(
            {
                "peak_tension_N": name,
                "n": len(rows),
                "design_rms_Nm": _rms([r[0] for r in rows]),
                "learned_rms_Nm": _rms([r[1] for r in rows]),
            }
        )
    metrics = {
        "body_seed": config.body_seed,
        "target_deg": np.rad2deg(theta_ref).tolist(),
        "friction_Nm": list(arm.config.joint_friction_Nm),
        "joint_names": list(arm.joint_names),
        "prediction_error": prediction,
        "torque_error": torque,
        "mean_deg": graph.mean_deg.tolist(),
        "truth": "simulation only: the true body's path lengths give G_true",
    }
    _plot(out_dir, metrics)
    return record.write(metrics)


def _plot(out_dir: Path, m: dict) -> None:
    import matplotlib.pyplot as plt

    rows = [r for r in m["torque_error"] if r["n"]]
    fig, axes = plt.subplots(1, max(1, len(rows)), figsize=(4 * max(1, len(rows)), 3.2), squeeze=False)
    x = np.arange(len(m["friction_Nm"]))
    for ax, r in zip(axes[0], rows, strict=False):
        ax.bar(x - 0.25, r["design_rms_Nm"], 0.25, label="design G")
        ax.bar(x, r["learned_rms_Nm"], 0.25, label="learned G")
        ax.bar(x + 0.25, m["friction_Nm"], 0.25, label="friction band", color="0.7")
        ax.set_title(f"rests at peak {r['peak_tension_N']} N (n={r['n']})", fontsize=8)
        ax.set_xticks(x, list(m["joint_names"]), fontsize=6)
    axes[0, 0].set_ylabel("RMS torque error [N·m]")
    axes[0, 0].legend(fontsize=6)
    save_figure(fig, out_dir, "model_accuracy.png")
