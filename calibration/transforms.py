"""Rigid transforms as 4x4 homogeneous matrices (m, rad), and the errors between them.

`T_a_b` maps coordinates in frame b to frame a: p_a = T_a_b @ p_b.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = [
    "invert",
    "make_transform",
    "mean_transform",
    "rotation_angle",
    "rvec_tvec",
    "transform_errors",
    "transform_from_rvec",
]


def make_transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """4x4 transform from a rotation (3, 3) and a translation [m], (3,)."""
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = np.asarray(translation, float).reshape(3)
    return T


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    R, t = T[:3, :3], T[:3, 3]
    return make_transform(R.T, -R.T @ t)


def transform_from_rvec(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    """4x4 transform from OpenCV's Rodrigues vector [rad] and translation [m]."""
    R, _ = cv2.Rodrigues(np.asarray(rvec, float).reshape(3, 1))
    return make_transform(R, tvec)


def rvec_tvec(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV (rvec [rad], tvec [m]), each (3, 1), of a 4x4 transform."""
    rvec, _ = cv2.Rodrigues(np.ascontiguousarray(T[:3, :3]))
    return rvec.reshape(3, 1), T[:3, 3].reshape(3, 1).copy()


def rotation_angle(R: np.ndarray) -> float:
    """Angle [rad] of a rotation matrix (3, 3)."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def transform_errors(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """(position error [m], rotation error [rad]) between two transforms of the same frame."""
    return (
        float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3])),
        rotation_angle(T_est[:3, :3].T @ T_true[:3, :3]),
    )


def mean_transform(transforms: list[np.ndarray]) -> np.ndarray:
    """Mean of rigid transforms: arithmetic mean translation, chordal (SVD-projected) mean rotation."""
    Ts = np.asarray(transforms, float)
    if Ts.ndim != 3 or Ts.shape[1:] != (4, 4) or len(Ts) == 0:
        raise ValueError(f"need a non-empty list of 4x4 transforms, got shape {Ts.shape}")
    U, _, Vt = np.linalg.svd(Ts[:, :3, :3].sum(axis=0))
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return make_transform(R, Ts[:, :3, 3].mean(axis=0))
