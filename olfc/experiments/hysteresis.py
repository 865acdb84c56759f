"""Experiment `hysteresis` (paper Fig. 3, finding 1): joint tracking shows reproducible hysteresis.

From θ = 0, the target of one joint sweeps 0 → A → 0 over `half_period_s` each way, `cycles`
times (E-p with A = −90°, then S-r with A = 60°). The target posture becomes motor lengths by the
length model and is streamed to the body every `command_dt_s`. Length models: 'geometric' (design
lengths + zero-posture offset, the default) or 'jmm' (the paper's choice: the JMM h(θ, 30 N)
trained on the body's own sensor data; its sensor data cover the start box of the protocol, so the
sweeps partly extrapolate, see docs/experiments.md). The loop width is the widest gap
between the outbound and return branches at equal θ_ref over cycles 2..N (cycle 1 starts from a
different friction state and is reported separately); the cycle spread is the largest deviation
between cycles 2..N.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.body import MusculoskeletalBody
from olfc.experiments.common import build_self_body_jmm, check_design, design_field
from olfc.experiments.harness import Run
from olfc.experiments.report import plt, save_figure
from olfc.geometric import GeometricModel
from olfc.sim import SimArmConfig, SimulatedArm

__all__ = ["HysteresisConfig", "SweepResult", "analyse_sweep", "design_error_mm", "run", "sweep_joint"]


@dataclass(frozen=True)
class HysteresisConfig:
    """Configuration of the hysteresis experiment (paper values as defaults)."""

    seed: int = field(default=0, metadata={"help": "seed of sensor noise and random postures"})
    body_seed: int = field(default=0, metadata={"help": "seed of the simulated body's manufacturing errors"})
    cycles: int = field(default=10, metadata={"help": "sweep cycles per joint"})
    half_period_s: float = field(default=10.0, metadata={"help": "duration of 0 -> A (and of A -> 0) [s]"})
    command_dt_s: float = field(default=0.1, metadata={"help": "period of streamed length commands [s]"})
    elbow_amplitude_deg: float = field(default=-90.0, metadata={"help": "E-p sweep amplitude [deg]"})
    shoulder_amplitude_deg: float = field(default=60.0, metadata={"help": "S-r sweep amplitude [deg]"})
    design_error_postures: int = field(default=500, metadata={"help": "random postures for design_error_mm_rms"})
    length_model: str = field(
        default="geometric",
        metadata={"help": "θ_ref → l_ref: 'geometric' (design + zero offset) or 'jmm' (self-body JMM, the paper's)"},
    )
    self_body_samples: int = field(default=300, metadata={"help": "random commands to train the JMM"})
    cache_dir: str = field(default="runs/cache", metadata={"help": "where the pretrained JMM is cached"})
    design: str = design_field()

    def __post_init__(self) -> None:
        from olfc.errors import ConfigError

        check_design(self.design, default_only="the paper's sweeps are of the left arm's E-p and S-r joints")

        if self.cycles < 2:
            raise ConfigError(f"cycles must be >= 2 (cycle 1 is discarded), got {self.cycles}")
        if not 0 < self.command_dt_s <= self.half_period_s:
            raise ConfigError("command_dt_s must be in (0, half_period_s]")
        if self.length_model not in ("jmm", "geometric"):
            raise ConfigError(f"length_model must be 'jmm' or 'geometric', got {self.length_model!r}")


@dataclass(frozen=True)
class SweepResult:
    """One joint's sweep: targets and measured angles [rad], shape (cycles, 2, n) (out, back)."""

    joint: str
    theta_ref: np.ndarray
    theta_cur: np.ndarray
    time: np.ndarray
    tension: np.ndarray  # (cycles, 2, n, n_muscles) [N]
    slack: np.ndarray  # (cycles, 2, n, n_muscles) bool


def sweep_joint(
    body: MusculoskeletalBody,
    length_model: Callable[[np.ndarray], np.ndarray],
    joint: int,
    amplitude: float,
    cycles: int,
    half_period_s: float,
    command_dt_s: float,
    progress: bool = True,
    on_command: Callable[[int, int, np.ndarray], None] | None = None,
) -> SweepResult:
    """Stream θ_ref(t) for `joint` (0 → `amplitude` [rad] → 0, `cycles` times) to the body.

    `length_model(θ) -> l_ref` maps a posture [rad], (n_joints,), to motor lengths [m], (n_muscles,); `on_command(cycle,
    branch, θ_ref)` (optional, e.g. an observer's caption) is told each target before it is sent (branch 0 out,
    1 back).
    """
    n = max(1, round(half_period_s / command_dt_s))
    out = np.linspace(0.0, amplitude, n + 1)[1:]
    back = np.linspace(amplitude, 0.0, n + 1)[1:]
    profile = np.stack([out, back])  # (2, n)
    shape = (cycles, 2, n)
    theta_ref = np.broadcast_to(profile, shape).copy()
    theta_cur = np.empty(shape)
    times = np.empty(shape)
    n_muscles = len(body.muscle_names)
    tension = np.empty((*shape, n_muscles))
    slack = np.empty((*shape, n_muscles), dtype=bool)
    name = body.joint_names[joint]
    for c in tqdm(range(cycles), desc=f"sweep {name}", disable=not progress, leave=False):
        for b in range(2):
            for k in range(n):
                target = np.zeros(len(body.joint_names))
                target[joint] = profile[b, k]
                if on_command is not None:
                    on_command(c, b, target)
                s = body.command(length_model(target), duration=command_dt_s, settle=False)
                if s.theta is None:
                    from olfc.errors import OlfcError

                    raise OlfcError("the hysteresis experiment needs joint sensors (theta is None)")
                theta_cur[c, b, k] = s.theta[joint]
                times[c, b, k] = s.time
                tension[c, b, k] = s.tension
                slack[c, b, k] = s.slack
    return SweepResult(name, theta_ref, theta_cur, times, tension, slack)


def analyse_sweep(sweep: SweepResult) -> dict:
    """Loop width and cycle spread [deg] of a sweep (cycles 2..N), plus the first-cycle deviation."""
    cur = np.rad2deg(sweep.theta_cur)
    n = cur.shape[2]
    # Outbound sample k (k = 0..n-1) sits at ref (k+1)/n·A; return sample k at (n-1-k)/n·A.
    # Equal targets: outbound k (k = 0..n-2) and return n-2-k.
    out = cur[:, 0, : n - 1]
    back = cur[:, 1, n - 2 :: -1] if n > 1 else cur[:, 1, :0]
    gap = np.abs(out - back)  # (cycles, n-1)
    steady = cur[1:]
    spread = steady.max(axis=0) - steady.min(axis=0)
    first_dev = np.abs(cur[0] - steady.mean(axis=0))
    return {
        "loop_width_deg": float(gap[1:].max()),
        "loop_width_mean_deg": float(gap[1:].mean()),
        "loop_width_per_cycle_deg": gap.max(axis=1),
        "cycle_spread_deg": float(spread.max()),
        "first_cycle_deviation_deg": float(first_dev.max()),
        "tracking_error_max_deg": float(np.abs(cur - np.rad2deg(sweep.theta_ref)).max()),
    }


def design_error_mm(arm: SimulatedArm, geo: GeometricModel, n: int, rng: np.random.Generator) -> dict:
    """Design vs true muscle-length changes from θ = 0 over `n` random postures [mm]."""
    lim = arm.joint_limits
    theta = rng.uniform(lim[:, 0], lim[:, 1], size=(n, len(lim)))
    zero = np.zeros((1, len(lim)))
    true = arm.path_lengths(theta) - arm.path_lengths(zero)
    design = geo.lengths(theta) - geo.lengths(zero)
    err = (true - design) * 1e3
    return {
        "rms": float(np.sqrt(np.mean(err**2))),
        "rms_per_muscle": np.sqrt(np.mean(err**2, axis=0)),
        "max": float(np.abs(err).max()),
    }


def run(config: HysteresisConfig, out_dir: Path, progress: bool = True, observation=None) -> dict:
    """Run both sweeps on a fresh simulated arm; write metrics.json, trajectory.csv and PNGs. `observation`: an
    `olfc.observing.Observation` that films and logs the sweeps (None: none)."""
    out_dir = Path(out_dir)
    record = Run("hysteresis", config, out_dir)
    arm_config = SimArmConfig(body_seed=config.body_seed, design=config.design)
    arm = SimulatedArm(arm_config, seed=config.seed)
    geo = GeometricModel(arm.design).with_zero_offset(arm.zero_posture_lengths())
    length_model = geo.motor_lengths
    model_note = "geometric model + zero-posture offset"
    if config.length_model == "jmm":
        jmms = build_self_body_jmm(
            arm, geo, config.self_body_samples, 3.0, config.seed, Path(config.cache_dir), progress=progress
        )
        length_model = lambda q: jmms.after.lengths(q, 30.0)  # noqa: E731 - paper: f_const = 30 N
        model_note = f"self-body JMM h(θ, 30 N) trained on {len(jmms.data.theta)} samples"
        arm.command(length_model(np.zeros(geo.n_joints)))  # back to θ = 0 by a command, never teleported
    sim0, wall0 = arm.sim_seconds, arm.wall_seconds
    if observation is not None:
        observation.attach(arm, "hysteresis")

    sweeps = []
    for joint, amp_deg in (("E-p", config.elbow_amplitude_deg), ("S-r", config.shoulder_amplitude_deg)):
        tell = None
        if observation is not None:

            def tell(c, b, target, joint=joint):
                observation.phase(f"sweep {joint}, cycle {c + 1}/{config.cycles} {('out', 'back')[b]}")
                observation.theta_ref(target)

        sweeps.append(
            sweep_joint(
                arm,
                length_model,
                arm.joint_names.index(joint),
                np.deg2rad(amp_deg),
                config.cycles,
                config.half_period_s,
                config.command_dt_s,
                progress,
                tell,
            )
        )
    if observation is not None:
        observation.detach()
    realtime = (arm.sim_seconds - sim0) / max(arm.wall_seconds - wall0, 1e-9)
    tensions = np.concatenate([s.tension.reshape(-1, geo.n_muscles) for s in sweeps])
    slack = np.concatenate([s.slack.reshape(-1, geo.n_muscles) for s in sweeps])
    design_error = design_error_mm(arm, geo, config.design_error_postures, np.random.default_rng(config.seed))
    metrics = {
        "joints": {s.joint: analyse_sweep(s) for s in sweeps},
        "max_tension_N": float(tensions.max()),
        "slack_fraction": float(slack.mean()),
        "design_error_mm_rms": design_error["rms"],
        "design_error_mm": design_error,
        "realtime_factor": realtime,
        "length_model": model_note,
    }
    _write_trajectory(out_dir, sweeps)
    _plot_loops(out_dir, sweeps)
    _plot_timeseries(out_dir, sweeps)
    extra = {} if observation is None else {"observed": observation.summary()}
    metrics = record.write(metrics, body_config=arm_config.to_dict(), **extra)
    return metrics


def _write_trajectory(out_dir: Path, sweeps: list[SweepResult]) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / "trajectory.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["joint", "cycle", "branch", "time_s", "theta_ref_deg", "theta_cur_deg"])
        for s in sweeps:
            for idx in np.ndindex(s.theta_ref.shape):
                w.writerow(
                    [
                        s.joint,
                        idx[0] + 1,
                        ("out", "back")[idx[1]],
                        f"{s.time[idx]:.3f}",
                        f"{np.rad2deg(s.theta_ref[idx]):.4f}",
                        f"{np.rad2deg(s.theta_cur[idx]):.4f}",
                    ]
                )


def _plot_loops(out_dir: Path, sweeps: list[SweepResult]) -> None:
    fig, axes = plt.subplots(1, len(sweeps), figsize=(6 * len(sweeps), 5))
    for ax, s in zip(np.atleast_1d(axes), sweeps, strict=True):
        ref, cur = np.rad2deg(s.theta_ref), np.rad2deg(s.theta_cur)
        for c in range(1, ref.shape[0]):
            ax.plot(
                ref[c].ravel(),
                cur[c].ravel(),
                color="tab:blue",
                lw=0.8,
                alpha=0.6,
                label="cycles 2..N" if c == 1 else None,
            )
        ax.plot(ref[0].ravel(), cur[0].ravel(), color="tab:red", lw=1.2, ls=":", label="cycle 1")
        lim = [min(ref.min(), cur.min()), max(ref.max(), cur.max())]
        ax.plot(lim, lim, "k--", lw=0.8, label="ideal")
        a = analyse_sweep(s)
        ax.set_title(f"{s.joint}: loop {a['loop_width_deg']:.1f} deg, spread {a['cycle_spread_deg']:.3f} deg")
        ax.set_xlabel(f"θ_ref {s.joint} [deg]")
        ax.set_ylabel(f"θ_cur {s.joint} [deg]")
        ax.grid(alpha=0.3)
        ax.legend()
    save_figure(fig, out_dir, "hysteresis_loops.png")


def _plot_timeseries(out_dir: Path, sweeps: list[SweepResult]) -> None:
    fig, axes = plt.subplots(len(sweeps), 1, figsize=(10, 3.2 * len(sweeps)))
    for ax, s in zip(np.atleast_1d(axes), sweeps, strict=True):
        t = s.time.ravel()
        ax.plot(t, np.rad2deg(s.theta_ref.ravel()), "k--", lw=1, label="θ_ref")
        ax.plot(t, np.rad2deg(s.theta_cur.ravel()), color="tab:blue", lw=1, label="θ_cur")
        ax.set_ylabel(f"{s.joint} [deg]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("time [s]")
    save_figure(fig, out_dir, "hysteresis_timeseries.png")
