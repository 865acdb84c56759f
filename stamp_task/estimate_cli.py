"""`stamp-estimate --out DIR`: vision-only joint estimation over random postures (or recorded images)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.errors import OlfcError
from olfc.experiments.harness import Run, add_run_options, join_negative_values
from olfc.log import add_verbosity_options, apply_verbosity
from olfc.outputs import EXIT_BAD_INPUT, EXIT_FAILED, prepare_dir, write_status
from olfc.protocol import command_posture
from stamp_task.calibration_input import load_or_calibrate, preflight
from stamp_task.design_option import add_design_option, check_stamp_design
from stamp_task.outcome import check_common as _check_common
from stamp_task.outcome import failed as _failed

log = logging.getLogger(__name__)

__all__ = ["EstimateConfig", "estimate_main", "run_estimation"]

#: Box of the random postures [deg] (S-r, S-p, S-y, E-p, E-y).
POSTURE_BOX_DEG = np.array([[0.0, 60.0], [-60.0, 0.0], [0.0, 60.0], [-100.0, -20.0], [0.0, 60.0]])


#: Stages of one `stamp-estimate` frame in the printed split (frame = render + detect + estimate).
_FRAME_STAGES = ("frame", "render", "detect", "estimate")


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
        _check_common(self)
        if self.postures < 1:
            raise OlfcError(f"--postures must be >= 1, got {self.postures}")


def run_estimation(
    config: EstimateConfig,
    out_dir: Path,
    calibration_file: Path | None = None,
    progress: bool = True,
    record_dir: Path | None = None,
) -> dict:
    """Random postures with joint sensors off; θ_est vs ground truth; writes metrics.json, plots, frames.
    `progress`: show progress bars. `record_dir`: also write each commanded posture's image, the poses file (muscle
    lengths and tensions), ground truth and the calibration used there (`stamp_task.recorder`)."""
    import shutil

    import cv2

    from olfc.geometric import GeometricModel
    from olfc.sim import SimArmConfig, SimulatedArm
    from stamp_task.estimation import JointEstimator
    from stamp_task.estimation_report import TIMING_KEYS, frame_row, frame_timings_ms, plot_joint_errors, summarize
    from stamp_task.recorder import Recorder
    from stamp_task.scene import CAMERA_NAME, SceneConfig, StampScene
    from stamp_task.truth import true_intrinsics, true_T_body_camera
    from stamp_task.vision import MarkerTracker, SceneCamera

    record = Run("stamp-estimate", config, out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cal, calibration_file = load_or_calibrate(config, out_dir, calibration_file, progress)
    scene_cfg = SceneConfig(width=config.width, height=config.height)
    scene = StampScene(scene_cfg)
    arm = SimulatedArm(
        SimArmConfig(body_seed=config.body_seed, joint_sensors=False), seed=config.seed, extend=scene.extend
    )
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    camera = SceneCamera(arm.model, CAMERA_NAME, config.width, config.height)
    estimator = JointEstimator(MarkerTracker(cal), geo, arm.joint_limits)
    recorder = None if record_dir is None else Recorder(record_dir)
    rng = np.random.default_rng(config.seed)
    rows, saved = [], 0
    timings: dict[str, list[float]] = {key: [] for key in TIMING_KEYS}
    for k in tqdm(range(config.postures), desc="postures", leave=False, disable=not progress):
        theta_cmd = np.deg2rad(rng.uniform(POSTURE_BOX_DEG[:, 0], POSTURE_BOX_DEG[:, 1]))
        try:
            state = command_posture(arm, geo, theta_cmd)
        except OlfcError as exc:
            rows.append({"index": k, "commanded": False, "reason": str(exc)})
            continue
        estimator.tracker.T_camera_board_prev = None  # postures are unrelated: no temporal prior
        t0 = time.perf_counter()
        if recorder is None:  # the camera renders the board's search region only while that holds the board
            image, render_s = None, None
            est = estimator.estimate_from(lambda region: camera.render(arm.data, region), state)
        else:  # recorded: the whole frame, estimated as `stamp-estimate --images` estimates it
            image = camera.render(arm.data)
            render_s = time.perf_counter() - t0
            est = estimator.estimate(image, state)
        t1 = time.perf_counter()
        truth = arm.true_theta()
        ms = frame_timings_ms(est, t1 - t0, render_s)
        for key, value in ms.items():
            timings[key].append(value)
        rows.append(frame_row(k, est, truth, timings_ms=ms, board_region=estimator.tracker.last_region is not None))
        if recorder is not None:
            recorder.add_pose(image, state, truth)
        if saved < config.saved_frames and (est.valid or saved == config.saved_frames - 1):
            img = estimator.tracker.draw(camera.render(arm.data) if image is None else image, est.frame)  # untimed
            cv2.imwrite(str(out_dir / f"frame_{k:03d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            saved += 1
    if recorder is not None:
        recorder.write(
            arm.zero_posture_lengths(),
            true_intrinsics(arm.model, config.width, config.height),
            true_T_body_camera(arm.model, arm.data),
            scene_cfg.T_hand_board,
            {"tool": "stamp-estimate", "seed": config.seed, "body_seed": config.body_seed},
        )
        shutil.copyfile(calibration_file, recorder.out_dir / "calibration.json")
    camera.close()
    metrics = {"calibration_file": str(calibration_file), "postures": config.postures, **summarize(rows, timings)}
    metrics = record.write(metrics)
    plot_joint_errors(rows, out_dir / "joint_errors.png")
    return metrics


def estimate_main(argv: list[str] | None = None) -> int:
    """`stamp-estimate`: exit 0 done, 1 failed (no valid frame, or an error during the run; the reason on stderr
    and in metrics.json), 2 bad input (one-line error before any work, or a corrupt or mismatched recording)."""
    from calibration.files import load_calibration
    from calibration.recording import RecordingError
    from stamp_task.recorded_estimation import RecordedEstimateConfig, run_recorded_estimation

    p = argparse.ArgumentParser(prog="stamp-estimate", description="Vision-only joint estimation over random postures.")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--seed", type=int, default=0, help="seed of the postures (default 0)")
    p.add_argument("--body-seed", type=int, default=0, help="seed of the body's manufacturing errors (default 0)")
    p.add_argument(
        "--calibration",
        type=Path,
        default=None,
        help="calibration.json (default: calibrate into OUT first; with --images: IMAGES/calibration.json)",
    )
    p.add_argument("--postures", type=int, default=40, help="number of random postures (default 40)")
    p.add_argument("--width", type=int, default=1280, help="render width [px] (default 1280)")
    p.add_argument("--height", type=int, default=960, help="render height [px] (default 960)")
    p.add_argument("--record", type=Path, default=None, help="also write the images, poses.json and truth.json here")
    p.add_argument("--images", type=Path, default=None, help="estimate on this folder of recorded images instead")
    p.add_argument("--lengths", type=Path, default=None, help="poses file of --images: muscle lengths per image")
    add_run_options(p, "cache folder shared by the tools (this one trains no network and caches nothing)")
    add_design_option(p)
    add_verbosity_options(p)
    args = p.parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    apply_verbosity(args)
    recorded = args.images is not None or args.lengths is not None
    try:
        check_stamp_design(args.design)
        if recorded:
            if args.images is None or args.lengths is None:
                raise OlfcError("--images and --lengths go together")
            if args.record is not None:
                raise OlfcError("--record writes a simulated recording; it cannot be combined with --images")
            calibration = args.calibration or args.images / "calibration.json"
            if not calibration.is_file():
                raise OlfcError(f"no calibration file {str(calibration)!r}: give --calibration FILE")
            cfg = RecordedEstimateConfig(args.images, args.lengths, calibration)
            prepare_dir(args.out, "--out")
            load_calibration(calibration)
        else:
            cfg = EstimateConfig(args.seed, args.body_seed, args.postures, args.width, args.height)
            preflight(cfg, args.out, args.calibration)
            if args.record is not None:
                prepare_dir(args.record, "--record")
    except (OlfcError, ValueError, OSError) as exc:
        log.error("stamp-estimate: error: %s", " ".join(str(exc).split()))
        return EXIT_BAD_INPUT
    try:
        if recorded:
            m = run_recorded_estimation(cfg, args.out, progress=not args.no_progress)
        else:
            record = {} if args.record is None else {"record_dir": args.record}
            m = run_estimation(cfg, args.out, args.calibration, progress=not args.no_progress, **record)
    except RecordingError as exc:
        write_status(args.out, "failed", str(exc))
        log.error("stamp-estimate: error: %s", " ".join(str(exc).split()))
        return EXIT_BAD_INPUT
    except (OlfcError, ValueError, OSError) as exc:
        return _failed("stamp-estimate", args.out, exc)
    if m["commanded"] == 0 or m["valid_fraction"] == 0:
        what = "images" if recorded else f"commanded postures (of {m['postures']})"
        reason = f"no valid frame in {m['commanded']} {what}"
        log.error("stamp-estimate: failed: %s", reason)
        write_status(args.out, "failed", reason)
        return EXIT_FAILED
    write_status(args.out, "done")

    def fmt(x: float | None) -> str:
        return "n/a" if x is None else f"{x:.2f}"

    print(
        f"valid {m['valid_fraction'] * 100:.0f} % of {m['commanded']} {'images' if recorded else 'postures'}; "
        f"joint error median {fmt(m['joint_error_deg_median'])} deg, p95 {fmt(m['joint_error_deg_p95'])} deg, "
        f"max valid {fmt(m['max_valid_error_deg'])} deg; frame {fmt(m['frame_ms_median'])} ms "
        f"-> {args.out / 'metrics.json'}"
    )
    print(
        "frame ms median / p95: "
        + ", ".join(
            f"{key} {fmt(m[f'{key}_ms_median'])} / {fmt(m[f'{key}_ms_p95'])}"
            for key in _FRAME_STAGES
            if f"{key}_ms_median" in m
        )
    )
    return 0
