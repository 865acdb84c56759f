"""Camera pose in the body frame from a ChArUco board at a known pose, and the hand-board offset.

Inputs are detections and poses, never a scene: the same procedures serve a real camera.
Frames: `T_body_x` in the body (torso) frame; OpenCV camera frame (x right, y down, z forward). m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from calibration.files import CalibrationError, CameraIntrinsics
from calibration.intrinsics import CharucoView
from calibration.transforms import invert, mean_transform, transform_errors, transform_from_rvec

__all__ = ["CameraPoseResult", "HandBoardResult", "board_pose", "calibrate_camera_pose", "calibrate_hand_board"]


@dataclass(frozen=True)
class CameraPoseResult:
    """`T_body_camera` (4, 4), RMS reprojection per view [px], spread of the per-view estimates [m, rad]."""

    T_body_camera: np.ndarray
    reprojection_px: tuple[float, ...]
    spread_position: float
    spread_rotation: float


@dataclass(frozen=True)
class HandBoardResult:
    """`T_hand_board` (4, 4) and the spread of the per-posture estimates around it (max) [m, rad]."""

    T_hand_board: np.ndarray
    n_postures: int
    spread_position: float
    spread_rotation: float


def board_pose(view: CharucoView, camera: CameraIntrinsics) -> tuple[np.ndarray, float]:
    """T_camera_board (4, 4) [m] and RMS reprojection [px] of one ChArUco view (iterative PnP)."""
    obj = view.object_points.astype(np.float64)
    img = view.image_points.astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, img, camera.matrix, camera.dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise CalibrationError("solvePnP failed on a ChArUco view")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, camera.matrix, camera.dist, rvec, tvec)
    p, _ = cv2.projectPoints(obj, rvec, tvec, camera.matrix, camera.dist)
    return transform_from_rvec(rvec, tvec), float(np.sqrt(np.mean(np.sum((p.reshape(-1, 2) - img) ** 2, axis=1))))


def calibrate_camera_pose(
    views: list[CharucoView | None], T_body_boards: list[np.ndarray], camera: CameraIntrinsics
) -> CameraPoseResult:
    """T_body_camera = T_body_board · T_camera_board⁻¹, averaged over views of boards at known poses."""
    if len(views) != len(T_body_boards):
        raise CalibrationError(f"{len(views)} views but {len(T_body_boards)} known board poses")
    estimates, errors = [], []
    for view, T_body_board in zip(views, T_body_boards, strict=True):
        if view is None:
            continue
        T_camera_board, err = board_pose(view, camera)
        estimates.append(np.asarray(T_body_board, float) @ invert(T_camera_board))
        errors.append(err)
    if not estimates:
        raise CalibrationError("the ChArUco board was not detected in any extrinsics view")
    T = mean_transform(estimates)
    spread = [transform_errors(E, T) for E in estimates]
    return CameraPoseResult(T, tuple(errors), max(s[0] for s in spread), max(s[1] for s in spread))


def calibrate_hand_board(T_body_hands: list[np.ndarray], T_body_boards: list[np.ndarray]) -> HandBoardResult:
    """T_hand_board from postures with known hand poses (FK of the joint sensors) and observed board poses.

    Each posture gives T_hand_board = T_body_hand⁻¹ · T_body_board; their mean is returned.
    """
    if len(T_body_hands) != len(T_body_boards):
        raise CalibrationError(f"{len(T_body_hands)} hand poses but {len(T_body_boards)} board poses")
    if len(T_body_hands) < 3:
        raise CalibrationError(f"the hand-board offset needs at least 3 postures, got {len(T_body_hands)}")
    estimates = [
        invert(np.asarray(H, float)) @ np.asarray(B, float) for H, B in zip(T_body_hands, T_body_boards, strict=True)
    ]
    T = mean_transform(estimates)
    # Robust: drop estimates more than 3 median deviations (and > 2 mm) from the mean, then average again.
    dev = np.array([transform_errors(E, T)[0] for E in estimates])
    keep = dev <= max(3.0 * float(np.median(dev)), 0.002)
    estimates = [E for E, k in zip(estimates, keep, strict=True) if k]
    T = mean_transform(estimates)
    spread = [transform_errors(E, T) for E in estimates]
    return HandBoardResult(T, len(estimates), max(s[0] for s in spread), max(s[1] for s in spread))
