"""Camera pose in the body frame and the hand-board offset together, from recorded postures (no jig).

The head camera is fixed to the body and the board to the hand, so every posture i gives
    T_camera_board_i = T_camera_body · T_body_hand_i · T_hand_board,
with T_body_hand_i from forward kinematics of the recorded joint angles. That is OpenCV's robot-world /
hand-eye problem A_i X = Z B_i (`cv2.calibrateRobotWorldHandEye`): its "world" is our board, its "camera"
our camera, its "gripper" our body and its "base" our hand. The closed-form solution is then refined by
minimising the board corners' reprojection error [px] over both transforms (robust soft-L1 loss), which is
what the estimator's accuracy depends on. The refinement can also fit a few parameters of the arm's
kinematics (`HandPoseModel`, e.g. a link-length correction): a body's link-length errors otherwise move
the camera pose by millimetres. Frames: OpenCV camera (x right, y down, z forward); m, rad.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares

from calibration.files import CalibrationError, CameraIntrinsics
from calibration.transforms import invert, make_transform, rvec_tvec, transform_errors, transform_from_rvec

__all__ = ["BoardCorners", "HandEyeResult", "HandPoseModel", "calibrate_hand_eye"]

#: Soft-L1 scale of the reprojection refinement [px]: residuals beyond it count linearly, not squared.
_ROBUST_SCALE_PX = 1.0


@dataclass(frozen=True)
class BoardCorners:
    """Detected board corners of one image: object points (N, 3) [m] in the board frame, image points (N, 2) [px]."""

    object_points: np.ndarray
    image_points: np.ndarray


@dataclass(frozen=True)
class HandPoseModel:
    """Hand poses of the recorded postures as a function of `n_params` kinematic parameters:
    `poses(p)` → list of T_body_hand (4, 4) [m], one per posture, with `poses(zeros)` the nominal model."""

    n_params: int
    poses: Callable[[np.ndarray], list[np.ndarray]]


@dataclass(frozen=True)
class HandEyeResult:
    """`T_body_camera`, `T_hand_board` (4, 4); RMS reprojection per posture [px]; the closed-form solution's
    change under refinement [m, rad]; postures used; the fitted kinematic parameters (empty without a model)."""

    T_body_camera: np.ndarray
    T_hand_board: np.ndarray
    reprojection_px: tuple[float, ...]
    refinement_shift: tuple[float, float]
    n_postures: int
    kinematic_params: tuple[float, ...] = ()

    @property
    def rms_px(self) -> float:
        """Overall RMS reprojection error [px]."""
        return float(np.sqrt(np.mean(np.square(self.reprojection_px))))


def _closed_form(T_body_hands: list[np.ndarray], T_camera_boards: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(T_body_camera, T_hand_board) from `cv2.calibrateRobotWorldHandEye` (Shah's method)."""
    R_w2c = [np.ascontiguousarray(T[:3, :3]) for T in T_camera_boards]
    t_w2c = [np.ascontiguousarray(T[:3, 3]).reshape(3, 1) for T in T_camera_boards]
    R_b2g = [np.ascontiguousarray(T[:3, :3]) for T in T_body_hands]
    t_b2g = [np.ascontiguousarray(T[:3, 3]).reshape(3, 1) for T in T_body_hands]
    try:
        R_b2w, t_b2w, R_g2c, t_g2c = cv2.calibrateRobotWorldHandEye(
            R_w2c, t_w2c, R_b2g, t_b2g, method=cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH
        )
    except cv2.error as exc:
        raise CalibrationError(f"cv2.calibrateRobotWorldHandEye failed: {str(exc).strip().splitlines()[-1]}") from exc
    T_board_hand = make_transform(R_b2w, t_b2w)  # OpenCV's wTb: hand ("base") → board ("world")
    T_camera_body = make_transform(R_g2c, t_g2c)  # OpenCV's cTg: body ("gripper") → camera
    return invert(T_camera_body), invert(T_board_hand)


def _params(T_camera_body: np.ndarray, T_hand_board: np.ndarray) -> np.ndarray:
    r1, t1 = rvec_tvec(T_camera_body)
    r2, t2 = rvec_tvec(T_hand_board)
    return np.concatenate([r1.ravel(), t1.ravel(), r2.ravel(), t2.ravel()])


def _unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return transform_from_rvec(x[0:3], x[3:6]), transform_from_rvec(x[6:9], x[9:12])


def _reprojection(
    x: np.ndarray, T_body_hands: list[np.ndarray], corners: list[BoardCorners], camera: CameraIntrinsics
) -> list[np.ndarray]:
    """Residuals (N_i * 2,) [px] per posture of the board corners predicted by parameters `x` (12,)."""
    T_camera_body, T_hand_board = _unpack(x[:12])
    out = []
    for H, c in zip(T_body_hands, corners, strict=True):
        rvec, tvec = rvec_tvec(T_camera_body @ H @ T_hand_board)
        p, _ = cv2.projectPoints(c.object_points.astype(np.float64), rvec, tvec, camera.matrix, camera.dist)
        out.append((p.reshape(-1, 2) - c.image_points).ravel())
    return out


def calibrate_hand_eye(
    T_body_hands: list[np.ndarray],
    T_camera_boards: list[np.ndarray],
    corners: list[BoardCorners],
    camera: CameraIntrinsics,
    min_postures: int = 3,
    hand_model: HandPoseModel | None = None,
) -> HandEyeResult:
    """T_body_camera and T_hand_board from hand poses (FK of recorded θ) and observed board poses per posture.

    Args:
        T_body_hands: hand poses (4, 4) [m] in the body frame, one per posture.
        T_camera_boards: board poses (4, 4) [m] in the camera frame (e.g. solvePnP), same order.
        corners: the board corners behind each board pose, for the reprojection refinement.
        camera: the calibrated intrinsics.
        min_postures: fewest postures accepted (the closed form needs 3 with distinct rotation axes).
        hand_model: if given, its parameters are refined too and the hand poses come from it (`T_body_hands`
            only seed the closed form).
    """
    n = len(T_body_hands)
    if not n == len(T_camera_boards) == len(corners):
        raise CalibrationError(
            f"{n} hand poses, {len(T_camera_boards)} board poses and {len(corners)} corner sets: counts differ"
        )
    if n < min_postures:
        raise CalibrationError(f"hand-eye calibration needs at least {min_postures} postures, got {n}")
    T_body_camera0, T_hand_board0 = _closed_form(list(T_body_hands), list(T_camera_boards))
    if not (np.isfinite(T_body_camera0).all() and np.isfinite(T_hand_board0).all()):
        raise CalibrationError("hand-eye calibration gave a non-finite solution (postures too similar?)")
    k = 0 if hand_model is None else hand_model.n_params
    x0 = np.concatenate([_params(invert(T_body_camera0), T_hand_board0), np.zeros(k)])

    def hands_of(x: np.ndarray) -> list[np.ndarray]:
        return list(T_body_hands) if hand_model is None else hand_model.poses(x[12:])

    def residuals(x: np.ndarray) -> np.ndarray:
        return np.concatenate(_reprojection(x, hands_of(x), corners, camera))

    sol = least_squares(residuals, x0, loss="soft_l1", f_scale=_ROBUST_SCALE_PX, x_scale="jac")
    T_camera_body, T_hand_board = _unpack(sol.x[:12])
    T_body_camera = invert(T_camera_body)
    per_posture = [
        float(np.sqrt(np.mean(r.reshape(-1, 2) ** 2, axis=0).sum()))
        for r in _reprojection(sol.x, hands_of(sol.x), corners, camera)
    ]
    return HandEyeResult(
        T_body_camera,
        T_hand_board,
        tuple(per_posture),
        transform_errors(T_body_camera, T_body_camera0),
        n,
        tuple(float(v) for v in sol.x[12:]),
    )
