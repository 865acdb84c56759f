"""`stamp-estimate --images DIR --lengths FILE`: vision-only joint estimation on recorded images.

Each image of the poses file is estimated as in the live mode (`stamp_task.estimation.JointEstimator`: the
muscle-length guess from the recorded motor lengths and tensions, refined by IK to the observed hand board),
with the recording's zero-posture lengths as the geometric model's offset. Ground truth (`truth.json` beside
the images, from `--record`) is read only after every frame is estimated, to report the accuracy.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from calibration.files import load_calibration
from calibration.recording import TRUTH_FILE, RecordingError, load_recording, read_image
from olfc.body import BodyState
from olfc.design import get_design
from olfc.experiments.harness import Run

__all__ = ["RecordedEstimateConfig", "run_recorded_estimation"]


@dataclass(frozen=True)
class RecordedEstimateConfig:
    """Inputs: the images folder, the poses file with muscle lengths per image, the calibration file, and how many
    annotated frames to save."""

    images: Path
    lengths: Path
    calibration: Path
    saved_frames: int = 3


def _truth_thetas(images_dir: Path) -> dict[str, np.ndarray] | None:
    """True θ [rad] per image name from the recording's truth.json, or None without one."""
    path = Path(images_dir) / TRUTH_FILE
    if not path.is_file():
        return None
    try:
        truth = json.loads(path.read_text(encoding="utf-8"))
        return {f["image"]: np.array(f["theta"], float).reshape(get_design().n_joints) for f in truth["frames"]}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RecordingError(f"truth file {str(path)!r} is unusable: {exc}") from exc


def run_recorded_estimation(config: RecordedEstimateConfig, out_dir: Path, progress: bool = True) -> dict:
    """Estimate θ in every image of a recording; writes metrics.json, joint_errors.png and a few annotated frames.
    A corrupt or mismatched recording raises `RecordingError`."""
    import cv2

    from olfc.geometric import GeometricModel
    from stamp_task.estimation import JointEstimator
    from stamp_task.estimation_report import TIMING_KEYS, frame_row, frame_timings_ms, plot_joint_errors, summarize
    from stamp_task.vision import MarkerTracker

    record = Run("stamp-estimate", config, out_dir)
    rec = load_recording(config.images, config.lengths, require=("length",))
    if rec.zero_posture_lengths is None:
        raise RecordingError(
            f"poses file {str(config.lengths)!r} has no zero_posture_lengths (the motor lengths at θ = 0), "
            "which the muscle-length guess needs"
        )
    cal = load_calibration(config.calibration)
    geo = GeometricModel().with_zero_offset(rec.zero_posture_lengths)
    estimator = JointEstimator(MarkerTracker(cal), geo, geo.design.joint_limits)
    size = (cal.camera.height, cal.camera.width)
    estimates, saved = [], 0
    timings: dict[str, list[float]] = {key: [] for key in TIMING_KEYS if key != "render"}  # images are read
    for k, f in enumerate(tqdm(rec.frames, desc="images", leave=False, disable=not progress)):
        image = read_image(rec.image_path(f))
        if image.shape[:2] != size:
            raise RecordingError(
                f"image {f.image!r} is {image.shape[1]}x{image.shape[0]} px, the calibration is for "
                f"{size[1]}x{size[0]} px"
            )
        tension = np.zeros(geo.n_muscles) if f.tension is None else f.tension
        state = BodyState(None, f.length, tension, f.length, 0.0, tension < 1.0)
        estimator.tracker.T_camera_board_prev = None  # images are unrelated: no temporal prior
        t0 = time.perf_counter()
        est = estimator.estimate(image, state)
        ms = frame_timings_ms(est, time.perf_counter() - t0, rendered=False)
        for key, value in ms.items():
            timings[key].append(value)
        estimates.append((k, f.image, est, ms, estimator.tracker.last_region is not None))
        if saved < config.saved_frames and (est.valid or saved == config.saved_frames - 1):
            img = estimator.tracker.draw(image, est.frame)
            cv2.imwrite(str(out_dir / f"frame_{k:03d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            saved += 1
    truth = _truth_thetas(config.images)  # read only now: the estimates above never see it
    if truth is not None and set(truth) != {f.image for f in rec.frames}:
        raise RecordingError(f"truth file in {str(config.images)!r} names other images than the poses file")
    rows = [
        frame_row(k, est, None if truth is None else truth[name], name, ms, in_region)
        for k, name, est, ms, in_region in estimates
    ]
    metrics = {
        "mode": "recorded",
        "calibration_file": str(config.calibration),
        "images": len(rec.frames),
        "ground_truth": truth is not None,
        **summarize(rows, timings),
    }
    metrics = record.write(metrics, config={k: str(v) for k, v in vars(config).items()})
    plot_joint_errors(rows, out_dir / "joint_errors.png")
    return metrics
