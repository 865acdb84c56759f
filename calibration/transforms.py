"""Rigid transforms and rotations (m, rad): the project's one home of SE(3)/SO(3) helpers, on Pinocchio.

`T_a_b` is a 4x4 homogeneous matrix mapping coordinates in frame b to frame a: p_a = T_a_b @ p_b. Rotation
vectors (axis · angle [rad], OpenCV's "rvec") go through `pin.exp3` / `pin.log3`; quaternions are MuJoCo's
(w, x, y, z) order.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = [
    "invert",
    "look_at_rotation",
    "make_transform",
    "mean_transform",
    "quaternion_wxyz",
    "rotation_about",
    "rotation_angle",
    "rotation_between",
    "rotation_from_vector",
    "rotation_vector",
    "rvec_tvec",
    "transform_errors",
    "transform_from_rvec",
]

_AXES = {"x": 0, "y": 1, "z": 2}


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


def rotation_about(axis: str | int, angle: float) -> np.ndarray:
    """Rotation (3, 3) by `angle` [rad] about the coordinate axis "x", "y", "z" (or 0, 1, 2)."""
    index = _AXES.get(axis, axis) if isinstance(axis, str) else axis
    if index not in (0, 1, 2):
        raise ValueError(f"axis must be one of 'x', 'y', 'z' or 0, 1, 2, got {axis!r}")
    w = np.zeros(3)
    w[index] = angle
    return rotation_from_vector(w)


def rotation_from_vector(rvec: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) of a rotation vector (axis · angle [rad]) (3,) or (3, 1): the exponential map."""
    return np.asarray(pin.exp3(np.asarray(rvec, float).reshape(3)))


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis · angle [rad]) (3,) of a rotation (3, 3), angle in [0, π]: the logarithm map."""
    return np.asarray(pin.log3(np.ascontiguousarray(R, dtype=float)))


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation (3, 3) taking the direction `a` (3,) to `b` (3,) (about their common normal)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    n = np.cross(a, b)
    s = float(np.linalg.norm(n))
    angle = float(np.arctan2(s, a @ b))
    if s < 1e-12:
        if angle < 1.0:
            return np.eye(3)
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        n = np.cross(a, helper)
        s = float(np.linalg.norm(n))
    return rotation_from_vector(n / s * angle)


def look_at_rotation(
    position: np.ndarray, target: np.ndarray, up: np.ndarray = np.array([0.0, 0.0, 1.0])
) -> np.ndarray:
    """Rotation (3, 3) of a MuJoCo camera at `position` looking at `target` (camera -z forward, +y up)."""
    forward = np.asarray(target, float) - np.asarray(position, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, forward)
    return np.column_stack([right, cam_up, -forward])


def quaternion_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) (4,) of a rotation (3, 3), MuJoCo's order (sign as `mju_mat2Quat`)."""
    x, y, z, w = pin.Quaternion(np.ascontiguousarray(R, dtype=float)).coeffs()
    return np.array([w, x, y, z])


def transform_from_rvec(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    """4x4 transform from OpenCV's rotation vector [rad] and translation [m]."""
    return make_transform(rotation_from_vector(rvec), tvec)


def rvec_tvec(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV (rvec [rad], tvec [m]), each (3, 1), of a 4x4 transform."""
    return rotation_vector(T[:3, :3]).reshape(3, 1), T[:3, 3].reshape(3, 1).copy()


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
