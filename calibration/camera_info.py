"""The intrinsics in ROS `camera_info` YAML form (what `camera_calibration_parsers` and OpenCV users load).

Fields: image_width, image_height, camera_name, camera_matrix (3x3 K), distortion_model `plumb_bob` with
distortion_coefficients (k1, k2, p1, p2, k3), rectification_matrix (identity: a monocular camera) and
projection_matrix P = [K | 0] (3x4). Matrices are {rows, cols, data} with data row-major. Pixels [px].
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calibration.files import CalibrationError, CameraIntrinsics
from olfc.errors import OlfcError
from olfc.outputs import write_text_atomic

__all__ = ["camera_info_yaml", "write_camera_info"]


def _matrix(name: str, M: np.ndarray) -> str:
    data = ", ".join(repr(float(x)) for x in np.asarray(M, float).ravel())
    return f"{name}:\n  rows: {M.shape[0]}\n  cols: {M.shape[1]}\n  data: [{data}]\n"


def camera_info_yaml(camera: CameraIntrinsics, camera_name: str = "head_camera") -> str:
    """ROS camera_info YAML text of `camera`."""
    if not camera_name or any(c in camera_name for c in ":#\n'\"{}[],&*!|>%@`"):
        raise CalibrationError(f"camera name must be a plain word for YAML, got {camera_name!r}")
    K = camera.matrix
    P = np.hstack([K, np.zeros((3, 1))])
    return (
        f"image_width: {camera.width}\n"
        f"image_height: {camera.height}\n"
        f"camera_name: {camera_name}\n"
        + _matrix("camera_matrix", K)
        + "distortion_model: plumb_bob\n"
        + _matrix("distortion_coefficients", camera.dist.reshape(1, 5))
        + _matrix("rectification_matrix", np.eye(3))
        + _matrix("projection_matrix", P)
    )


def write_camera_info(path: Path | str, camera: CameraIntrinsics, camera_name: str = "head_camera") -> Path:
    """Write the camera_info YAML of `camera` to `path`."""
    try:
        return write_text_atomic(Path(path), camera_info_yaml(camera, camera_name))
    except OlfcError as exc:
        raise CalibrationError(str(exc)) from exc
