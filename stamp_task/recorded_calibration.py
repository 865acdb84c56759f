"""`stamp-calibrate --images DIR --poses FILE`: calibrate from recorded images and joint angles (no jig).

Intrinsics come from the folder's ChArUco views (`charuco_*`) or a given calibration file; the hand board is
detected in every pose image; T_body_camera and T_hand_board are solved together by robot-world / hand-eye
calibration (`calibration.hand_eye`) with the hand poses of the design model's forward kinematics at the recorded
joint angles. Writes the same calibration.json as the jig method. Ground truth (`truth.json` in the folder, from
`--record`) is read only after the calibration is saved, to report its errors in metrics.json.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from calibration.extrinsics import calibrate_hand_board
from calibration.files import (
    Calibration,
    CalibrationError,
    HandBoardSpec,
    MarkerSpec,
    load_calibration,
    save_calibration,
)
from calibration.hand_eye import BoardCorners, HandPoseModel, calibrate_hand_eye
from calibration.intrinsics import CharucoTarget, calibrate_intrinsics
from calibration.recording import TRUTH_FILE, RecordingError, charuco_image_paths, load_recording, read_image
from calibration.transforms import transform_errors
from olfc.experiments.harness import Run

__all__ = ["RecordedCalibrateConfig", "run_recorded_calibration", "scene_targets", "upper_arm_length_model"]


@dataclass(frozen=True)
class RecordedCalibrateConfig:
    """Inputs of a recorded-data calibration: the images folder, the poses file, an optional intrinsics file
    (a calibration.json whose camera is used), and the fewest fraction of pose images that must show the board
    (`min_detected`, 0..1) with at least `min_board_markers` markers."""

    images: Path
    poses: Path
    intrinsics: Path | None = None
    min_detected: float = 0.25
    min_board_markers: int = 3

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_detected <= 1.0:
            raise CalibrationError(f"--min-detected must be within 0..1, got {self.min_detected}")


def scene_targets() -> tuple[CharucoTarget, MarkerSpec]:
    """The ChArUco board and the markers (desk marker, hand board) of the stamp scene."""
    from stamp_task.scene import SceneConfig

    s = SceneConfig()
    charuco = CharucoTarget(s.charuco_squares, s.charuco_square, s.charuco_marker, s.charuco_dictionary)
    board = HandBoardSpec(
        s.hand_board_ids, s.hand_marker_size, tuple((float(a), float(b)) for a, b in s.hand_marker_centers)
    )
    return charuco, MarkerSpec(s.dictionary, s.desk_marker_id, s.desk_marker_size, board)


def upper_arm_length_model(kin, thetas: list[np.ndarray]) -> HandPoseModel:
    """Hand poses at joint angles `thetas` [rad] of the design model with the upper arm δ [m] longer (one
    parameter, along the upper-arm axis: the shoulder-to-elbow offset). The forearm length needs no parameter:
    its error is a constant offset in the hand frame, which T_hand_board absorbs."""
    import pinocchio as pin

    model, data = kin.model, kin.data
    upper = model.parents[model.getJointId("E-p")]  # the joint frame the elbow offset is expressed in
    split = []
    for theta in thetas:
        pin.framesForwardKinematics(model, data, np.asarray(theta, float))
        T_body_upper = data.oMi[upper].homogeneous.copy()
        split.append((T_body_upper, np.linalg.solve(T_body_upper, data.oMf[kin.frame_id].homogeneous)))

    def poses(params: np.ndarray) -> list[np.ndarray]:
        shift = np.eye(4)
        shift[2, 3] = -float(params[0])  # the elbow sits at z = -L in the upper-arm frame: longer is more negative
        return [A @ shift @ B for A, B in split]

    return HandPoseModel(1, poses)


def _image_size(paths: list[Path]) -> tuple[int, int, dict[Path, np.ndarray]]:
    """(width, height) [px] shared by all images, and the decoded images; `RecordingError` on a mismatch."""
    images, size = {}, None
    for p in paths:
        img = read_image(p)
        if size is None:
            size, first = img.shape[:2], p.name
        elif img.shape[:2] != size:
            raise RecordingError(
                f"image {p.name!r} is {img.shape[1]}x{img.shape[0]} px but {first!r} is {size[1]}x{size[0]} px"
            )
        images[p] = img
    return size[1], size[0], images


def run_recorded_calibration(config: RecordedCalibrateConfig, out_dir: Path, progress: bool = True) -> dict:
    """Calibrate from a recording; writes calibration.json and metrics.json into `out_dir`, returns the metrics.

    Bad recordings (missing or unreadable files, counts that differ, the board too rarely detected) raise
    `RecordingError`; a failing solver raises `CalibrationError`.
    """
    from stamp_task.kinematics import ArmKinematics
    from stamp_task.vision import MarkerTracker

    record = Run("stamp-calibrate", config, out_dir)
    rec = load_recording(config.images, config.poses, require=("theta",))
    charuco, markers = scene_targets()
    views_paths = [] if config.intrinsics is not None else charuco_image_paths(config.images)
    width, height, images = _image_size([rec.image_path(f) for f in rec.frames] + views_paths)

    if config.intrinsics is not None:
        camera = load_calibration(config.intrinsics).camera
        if (camera.width, camera.height) != (width, height):
            raise RecordingError(
                f"--intrinsics are for {camera.width}x{camera.height} px, the images are {width}x{height} px"
            )
        intrinsics = {"source": str(config.intrinsics)}
    else:
        if not views_paths:
            raise RecordingError(f"no ChArUco views (charuco_*.png) in {str(config.images)!r} and no --intrinsics")
        bar = tqdm(views_paths, desc="ChArUco views", leave=False, disable=not progress)
        views = [charuco.detect(images[p]) for p in bar]
        if sum(v is not None for v in views) < 10:
            raise RecordingError(
                f"ChArUco board {charuco} found in {sum(v is not None for v in views)} of {len(views)} charuco_* "
                "images, need 10 (or give --intrinsics)"
            )
        intr = calibrate_intrinsics(views, width, height)
        camera = intr.camera
        intrinsics = {"source": "charuco", "views": len(views_paths), "views_used": intr.n_views}
        intrinsics["reprojection_rms_px"] = intr.rms_px

    tracker = MarkerTracker(
        Calibration(camera, np.eye(4), markers, np.eye(4)), min_board_markers=config.min_board_markers
    )
    kin = ArmKinematics()
    hands, boards, corners, used, reasons = [], [], [], [], {}
    for f in tqdm(rec.frames, desc="pose images", leave=False, disable=not progress):
        obs = tracker.observe(images[rec.image_path(f)])
        tracker.T_camera_board_prev = None  # postures are unrelated: no temporal prior
        if not obs.board.observed:
            reasons[f.image] = obs.board.reason
            continue
        ids = obs.board.marker_ids
        obj = np.vstack([markers.hand_board.object_corners(i) for i in ids])
        corners.append(BoardCorners(obj, np.vstack([obs.corners[i] for i in ids])))
        hands.append(kin.fk(f.theta))
        boards.append(obs.board.T_camera_board)
        used.append(f.image)
    need = max(3, math.ceil(config.min_detected * len(rec.frames)))
    if len(used) < need:
        raise RecordingError(
            f"hand board detected (>= {config.min_board_markers} markers, unambiguous pose) in {len(used)} of "
            f"{len(rec.frames)} pose images, need {need}"
        )
    thetas = [f.theta for f in rec.frames if f.image in set(used)]
    he = calibrate_hand_eye(hands, boards, corners, camera, hand_model=upper_arm_length_model(kin, thetas))
    # The estimator works on the design model: express the board in its hand frame, as the jig method does.
    hb = calibrate_hand_board(hands, [he.T_body_camera @ B for B in boards])
    cal = Calibration(
        camera,
        he.T_body_camera,
        markers,
        hb.T_hand_board,
        {"tool": "stamp-calibrate", "source": "recorded", "images": str(config.images), "poses": str(config.poses)},
    )
    save_calibration(out_dir / "calibration.json", cal)
    metrics = {
        "method": "recorded hand-eye",
        "intrinsics": {**intrinsics, "fx": camera.fx, "fy": camera.fy, "cx": camera.cx, "cy": camera.cy},
        "hand_eye": {
            "pose_images": len(rec.frames),
            "postures_used": he.n_postures,
            "reprojection_rms_px": he.rms_px,
            "reprojection_max_px": max(he.reprojection_px),
            "refinement_shift_mm": he.refinement_shift[0] * 1e3,
            "refinement_shift_deg": float(np.rad2deg(he.refinement_shift[1])),
            "upper_arm_length_correction_mm": he.kinematic_params[0] * 1e3,
            "hand_board_spread_mm": hb.spread_position * 1e3,
            "hand_board_spread_deg": float(np.rad2deg(hb.spread_rotation)),
            "images_used": used,
            "images_rejected": reasons,
        },
    }
    truth_file = Path(config.images) / TRUTH_FILE
    if truth_file.is_file():
        metrics["truth"] = accuracy_against_truth(cal, truth_file, kin)
    return record.write(metrics, config={k: None if v is None else str(v) for k, v in vars(config).items()})


def accuracy_against_truth(cal: Calibration, truth_file: Path, kin) -> dict:
    """Errors of `cal` against a recording's ground truth (`truth.json`): intrinsics, camera pose, and the
    hand-board offset against its mount in the true hand and against the best offset on the design model."""
    from stamp_task.truth import design_T_hand_board

    try:
        truth = json.loads(Path(truth_file).read_text(encoding="utf-8"))
        cam = truth["camera"]
        T_body_camera = np.array(truth["T_body_camera"], float)
        T_hand_board = np.array(truth["T_hand_board"], float)
        with_board = [f for f in truth["frames"] if "T_body_board" in f]
        hands = [kin.fk(np.array(f["theta"], float)) for f in with_board]
        T_design = design_T_hand_board(hands, [np.array(f["T_body_board"], float) for f in with_board])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RecordingError(f"truth file {str(truth_file)!r} is unusable: {exc}") from exc
    c = cal.camera
    ep, er = transform_errors(cal.T_body_camera, T_body_camera)
    hp, hr = transform_errors(cal.T_hand_board, T_hand_board)
    dp, dr = transform_errors(cal.T_hand_board, T_design)
    return {
        "fx_rel_error": abs(c.fx - cam["fx"]) / cam["fx"],
        "fy_rel_error": abs(c.fy - cam["fy"]) / cam["fy"],
        "cx_error_px": abs(c.cx - cam["cx"]),
        "cy_error_px": abs(c.cy - cam["cy"]),
        "camera_position_error_mm": ep * 1e3,
        "camera_rotation_error_deg": float(np.rad2deg(er)),
        "hand_board_position_error_mm": hp * 1e3,
        "hand_board_rotation_error_deg": float(np.rad2deg(hr)),
        "hand_board_design_fk_position_error_mm": dp * 1e3,
        "hand_board_design_fk_rotation_error_deg": float(np.rad2deg(dr)),
    }
