"""`stamp-estimate --out DIR` (vision-only joint estimation) and the `stamp-task` placeholder."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.body import JOINT_NAMES
from olfc.errors import OlfcError

__all__ = ["EstimateConfig", "command_posture", "estimate_main", "run_estimation", "task_main"]

#: Box of the random postures [deg] (S-r, S-p, S-y, E-p, E-y).
POSTURE_BOX_DEG = np.array([[0.0, 60.0], [-60.0, 0.0], [0.0, 60.0], [-100.0, -20.0], [0.0, 60.0]])


def command_posture(arm, geo, theta: np.ndarray, slack_m: float = 0.008):
    """Command `geo.motor_lengths(theta)`; if a muscle hits its tension limit (the design model underestimates
    wrapped paths), retry once with every muscle `slack_m` [m] longer. Returns the body state."""
    from olfc.errors import TensionLimitError

    try:
        return arm.command(geo.motor_lengths(theta))
    except TensionLimitError:
        return arm.command(geo.motor_lengths(theta) + slack_m)


@dataclass(frozen=True)
class EstimateConfig:
    """Options of `stamp-estimate`: seeds, number of random postures, render size [px], frames to save."""

    seed: int = 0
    body_seed: int = 0
    postures: int = 40
    width: int = 1280
    height: int = 960
    saved_frames: int = 3

    def __post_init__(self) -> None:
        if self.postures < 1:
            raise OlfcError(f"--postures must be >= 1, got {self.postures}")


def run_estimation(config: EstimateConfig, out_dir: Path, calibration_file: Path | None = None) -> dict:
    """Random postures with joint sensors off; θ_est vs ground truth; writes metrics.json, plots, frames."""
    import cv2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from calibration.files import load_calibration
    from olfc.geometric import GeometricModel
    from olfc.sim import SimArmConfig, SimulatedArm
    from stamp_task.estimation import JointEstimator
    from stamp_task.scene import CAMERA_NAME, SceneConfig, StampScene
    from stamp_task.vision import MarkerTracker, SceneCamera

    out_dir.mkdir(parents=True, exist_ok=True)
    if calibration_file is None:
        from calibration.cli import CalibrateConfig, run_calibration

        run_calibration(
            CalibrateConfig(seed=config.seed, body_seed=config.body_seed, width=config.width, height=config.height),
            out_dir / "calibration",
        )
        calibration_file = out_dir / "calibration" / "calibration.json"
    cal = load_calibration(calibration_file)
    if (cal.camera.width, cal.camera.height) != (config.width, config.height):
        raise OlfcError(
            f"calibration is for {cal.camera.width}x{cal.camera.height} px, "
            f"the render is {config.width}x{config.height} px"
        )
    scene = StampScene(SceneConfig(width=config.width, height=config.height))
    arm = SimulatedArm(
        SimArmConfig(body_seed=config.body_seed, joint_sensors=False), seed=config.seed, extend=scene.extend
    )
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    camera = SceneCamera(arm.model, CAMERA_NAME, config.width, config.height)
    estimator = JointEstimator(MarkerTracker(cal), geo, arm.joint_limits)
    rng = np.random.default_rng(config.seed)
    rows, frame_ms, render_ms, detect_ms, ik_ms, saved = [], [], [], [], [], 0
    for k in tqdm(range(config.postures), desc="postures", leave=False):
        theta_cmd = np.deg2rad(rng.uniform(POSTURE_BOX_DEG[:, 0], POSTURE_BOX_DEG[:, 1]))
        try:
            state = command_posture(arm, geo, theta_cmd)
        except OlfcError as exc:
            rows.append({"index": k, "commanded": False, "reason": str(exc)})
            continue
        estimator.tracker.T_camera_board_prev = None  # postures are unrelated: no temporal prior
        t0 = time.perf_counter()
        image = camera.render(arm.data)
        t1 = time.perf_counter()
        est = estimator.estimate(image, state)
        t2 = time.perf_counter()
        frame_ms.append((t2 - t0) * 1e3)
        render_ms.append((t1 - t0) * 1e3)
        detect_ms.append(est.detect_s * 1e3)
        ik_ms.append(est.ik_s * 1e3)
        truth = arm.true_theta()
        err = None if est.theta is None else np.rad2deg(np.abs(est.theta - truth))
        rows.append(
            {
                "index": k,
                "commanded": True,
                "observed": est.frame.board.observed,
                "valid": est.valid,
                "reason": est.reason,
                "theta_true_deg": np.rad2deg(truth).tolist(),
                "theta_est_deg": None if est.theta is None else np.rad2deg(est.theta).tolist(),
                "theta_init_deg": np.rad2deg(est.theta_init).tolist(),
                "error_deg": None if err is None else err.tolist(),
                "init_error_deg": np.rad2deg(np.abs(est.theta_init - truth)).tolist(),
            }
        )
        if saved < config.saved_frames and (est.valid or saved == config.saved_frames - 1):
            img = estimator.tracker.draw(image, est.frame)
            cv2.imwrite(str(out_dir / f"frame_{k:03d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            saved += 1
    camera.close()
    done = [r for r in rows if r.get("commanded")]
    valid = [r for r in done if r["valid"]]
    errs = np.array([r["error_deg"] for r in valid]).reshape(-1, 5)
    init_errs = np.array([r["init_error_deg"] for r in done]).reshape(-1, 5)
    observed_errs = np.array([r["error_deg"] for r in done if r["error_deg"] is not None]).reshape(-1, 5)

    def stat(a: np.ndarray, f) -> float | None:
        return float(f(a)) if a.size else None

    metrics = {
        "config": config.__dict__,
        "seed": config.seed,
        "body_seed": config.body_seed,
        "calibration_file": str(calibration_file),
        "postures": config.postures,
        "commanded": len(done),
        "observed_fraction": sum(r["observed"] for r in done) / max(1, len(done)),
        "valid_fraction": len(valid) / max(1, len(done)),
        "joint_error_deg_median": stat(errs, np.median),
        "joint_error_deg_p95": stat(errs, lambda a: np.percentile(a, 95)),
        "joint_error_deg_median_per_joint": dict(zip(JOINT_NAMES, np.median(errs, axis=0).tolist(), strict=True))
        if errs.size
        else None,
        "joint_error_deg_p95_per_joint": dict(zip(JOINT_NAMES, np.percentile(errs, 95, axis=0).tolist(), strict=True))
        if errs.size
        else None,
        "max_valid_error_deg": stat(errs, np.max),
        "max_observed_error_deg": stat(observed_errs, np.max),
        "invalid_over_10deg": int(np.sum(observed_errs.max(axis=1) > 10.0)) if observed_errs.size else 0,
        "init_error_deg_median": stat(init_errs, np.median),
        "frame_ms_median": stat(np.array(frame_ms), np.median),
        "render_ms_median": stat(np.array(render_ms), np.median),
        "detect_ms_median": stat(np.array(detect_ms), np.median),
        "ik_ms_median": stat(np.array(ik_ms), np.median),
        "frames": rows,
    }
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    if errs.size:
        axes[0].hist(errs.ravel(), bins=30, color="tab:blue")
        axes[1].boxplot([errs[:, j] for j in range(5)])
        axes[1].set_xticks(range(1, 6), list(JOINT_NAMES))
    axes[0].set(xlabel="joint error [deg]", ylabel="count", title=f"valid frames: {len(valid)}/{len(done)}")
    axes[1].set(ylabel="|θ_est − θ_true| [deg]", title="per-joint error (valid frames)")
    fig.tight_layout()
    fig.savefig(out_dir / "joint_errors.png", dpi=100)
    plt.close(fig)
    return metrics


def estimate_main(argv: list[str] | None = None) -> int:
    """`stamp-estimate`: bad input gives a one-line error and exit code 2."""
    p = argparse.ArgumentParser(prog="stamp-estimate", description="Vision-only joint estimation over random postures.")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--seed", type=int, default=0, help="seed of the postures (default 0)")
    p.add_argument("--body-seed", type=int, default=0, help="seed of the body's manufacturing errors (default 0)")
    p.add_argument(
        "--calibration", type=Path, default=None, help="calibration.json (default: calibrate into OUT first)"
    )
    p.add_argument("--postures", type=int, default=40, help="number of random postures (default 40)")
    p.add_argument("--width", type=int, default=1280, help="render width [px] (default 1280)")
    p.add_argument("--height", type=int, default=960, help="render height [px] (default 960)")
    args = p.parse_args(argv)
    try:
        cfg = EstimateConfig(args.seed, args.body_seed, args.postures, args.width, args.height)
        m = run_estimation(cfg, args.out, args.calibration)
    except (OlfcError, ValueError, OSError) as exc:
        print(f"stamp-estimate: error: {exc}", file=sys.stderr)
        return 2

    def fmt(x: float | None) -> str:
        return "n/a" if x is None else f"{x:.2f}"

    print(
        f"valid {m['valid_fraction'] * 100:.0f} % of {m['commanded']} postures; joint error median "
        f"{fmt(m['joint_error_deg_median'])} deg, p95 {fmt(m['joint_error_deg_p95'])} deg, max valid "
        f"{fmt(m['max_valid_error_deg'])} deg; frame {fmt(m['frame_ms_median'])} ms -> {args.out / 'metrics.json'}"
    )
    return 0


def task_main(argv: list[str] | None = None) -> int:
    """Placeholder of `stamp-task` (issue 6)."""
    print("stamp-task is not implemented yet (issue 6)")
    return 2
