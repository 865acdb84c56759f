"""Pose of a planar target from its image points, with the planar flip rejected.

Planar targets have two pose solutions (IPPE); the wrong one ("flip") is rejected by the reprojection-error
ratio and, when that is ambiguous, by consistency with a prior pose (the previous frame or a model prediction).
Poses in the OpenCV camera frame (x right, y down, z forward) in m; image points in px.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from calibration.files import CameraIntrinsics
from calibration.transforms import rotation_angle, transform_from_rvec

__all__ = ["FlipPolicy", "select_planar_solution", "solve_planar_pose"]


@dataclass(frozen=True)
class FlipPolicy:
    """Planar-pose disambiguation: accept the best solution if the other's reprojection error is at least
    `min_error_ratio` times larger (unless it contradicts the prior by more than `veto_prior_deg` [deg] while
    the other solution fits it); otherwise pick the one within `max_prior_deg` [deg] of the prior pose."""

    min_error_ratio: float = 2.0
    max_prior_deg: float = 20.0
    veto_prior_deg: float = 45.0
    error_floor_px: float = 0.05


def select_planar_solution(
    poses: list[np.ndarray], errors: list[float], T_prior: np.ndarray | None, policy: FlipPolicy
) -> tuple[int | None, float, str]:
    """Choose among the (up to two) planar pose solutions; returns (index or None, error ratio, reason).

    Unambiguous when the other solution reprojects `policy.min_error_ratio` times worse; when ambiguous,
    the solution whose rotation is within `policy.max_prior_deg` of `T_prior` wins; with no prior it is rejected.
    """
    order = np.argsort(errors)
    best = int(order[0])
    if len(poses) < 2:
        return best, float("inf"), ""
    other = int(order[1])
    ratio = max(errors[other], policy.error_floor_px) / max(errors[best], policy.error_floor_px)
    if T_prior is not None:
        angles = [np.rad2deg(rotation_angle(T_prior[:3, :3].T @ P[:3, :3])) for P in poses]
    if ratio >= policy.min_error_ratio:
        if T_prior is not None and angles[best] > policy.veto_prior_deg and angles[other] <= policy.max_prior_deg:
            return None, ratio, f"best planar solution is {angles[best]:.0f} deg from the prior, the other fits it"
        return best, ratio, ""
    if T_prior is None:
        return None, ratio, f"ambiguous planar pose (error ratio {ratio:.2f} < {policy.min_error_ratio}) and no prior"
    close = [i for i in order if angles[i] <= policy.max_prior_deg]
    if not close:
        return None, ratio, f"ambiguous planar pose, neither solution within {policy.max_prior_deg} deg of the prior"
    return int(close[0]), ratio, ""


def solve_planar_pose(
    object_points: np.ndarray,
    image_points: np.ndarray,
    camera: CameraIntrinsics,
    square: bool = False,
    T_prior: np.ndarray | None = None,
    policy: FlipPolicy | None = None,
) -> tuple[np.ndarray | None, float, float, str]:
    """Pose of a planar target (object z = 0) from >= 4 points: (T_camera_object | None, RMS px, ratio, reason).

    `square=True` uses IPPE_SQUARE (one marker, OpenCV corner order); otherwise IPPE, then LM refinement.
    """
    policy = policy or FlipPolicy()
    obj = np.ascontiguousarray(object_points, dtype=np.float64).reshape(-1, 3)
    img = np.ascontiguousarray(image_points, dtype=np.float64).reshape(-1, 2)
    if len(obj) < 4 or len(obj) != len(img):
        return None, float("nan"), float("nan"), f"need >= 4 matching points, got {len(obj)} / {len(img)}"
    K, dist = camera.matrix, camera.dist
    flag = cv2.SOLVEPNP_IPPE_SQUARE if square else cv2.SOLVEPNP_IPPE
    try:
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, K, dist, flags=flag)
    except cv2.error as exc:
        return None, float("nan"), float("nan"), f"solvePnP failed: {str(exc).strip().splitlines()[-1]}"
    if n == 0:
        return None, float("nan"), float("nan"), "solvePnP found no solution"
    poses, errors = [], []
    for rvec, tvec in zip(rvecs, tvecs, strict=True):
        if not square:
            rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec.copy(), tvec.copy())
        proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
        errors.append(float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1)))))
        poses.append(transform_from_rvec(rvec, tvec))
    idx, ratio, reason = select_planar_solution(poses, errors, T_prior, policy)
    if idx is None:
        return None, float(min(errors)), ratio, reason
    if poses[idx][2, 3] <= 0:
        return None, errors[idx], ratio, "pose behind the camera"
    return poses[idx], errors[idx], ratio, ""
