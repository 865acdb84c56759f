"""Camera intrinsics from ChArUco board views (OpenCV), and the ChArUco target shared with extrinsics.

Distortion is fixed to zero by default: a MuJoCo render is an ideal pinhole, and with free
distortion terms the optimiser trades focal length against invented radial terms (k3 ≈ 0.5 was
seen), which biases fx, fy. For a real lens pass `fix_distortion=False`.
Board frame (OpenCV): origin at the top-left outer chessboard corner, x right, y down, z into the board [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from calibration.files import CalibrationError, CameraIntrinsics

__all__ = ["CharucoTarget", "CharucoView", "IntrinsicsResult", "calibrate_intrinsics"]


@dataclass(frozen=True)
class CharucoView:
    """ChArUco detections of one image: corner ids (N,), image points (N, 2) [px], object points (N, 3) [m]."""

    ids: np.ndarray
    image_points: np.ndarray
    object_points: np.ndarray


class CharucoTarget:
    """A ChArUco board: `squares` (x, y), `square` and `marker` sides [m], OpenCV `dictionary` name."""

    def __init__(self, squares: tuple[int, int], square: float, marker: float, dictionary: str) -> None:
        code = getattr(cv2.aruco, dictionary, None)
        if not isinstance(code, int):
            raise CalibrationError(f"unknown ArUco dictionary {dictionary!r} for the ChArUco board")
        if not 0 < marker < square:
            raise CalibrationError(f"ChArUco marker side {marker} m must be in (0, square side {square} m)")
        self.squares, self.square, self.marker, self.dictionary = tuple(squares), square, marker, dictionary
        self.board = cv2.aruco.CharucoBoard(self.squares, square, marker, cv2.aruco.getPredefinedDictionary(code))
        params = cv2.aruco.CharucoParameters()
        params.tryRefineMarkers = True
        self._detector = cv2.aruco.CharucoDetector(self.board, params)

    def __repr__(self) -> str:
        return f"CharucoTarget({self.squares}, square={self.square} m, marker={self.marker} m, {self.dictionary})"

    def detect(self, image: np.ndarray, min_corners: int = 6) -> CharucoView | None:
        """Chessboard corners in an RGB or gray uint8 image; None with fewer than `min_corners`."""
        img = np.asarray(image)
        gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img
        corners, ids, _, _ = self._detector.detectBoard(gray)
        if ids is None or len(ids) < max(4, min_corners):
            return None
        obj, imgp = self.board.matchImagePoints(corners, ids)  # asserts without ids: guarded above
        if obj is None or len(obj) < max(4, min_corners):
            return None
        return CharucoView(np.asarray(ids).ravel(), imgp.reshape(-1, 2).astype(float), obj.reshape(-1, 3).astype(float))


@dataclass(frozen=True)
class IntrinsicsResult:
    """Calibrated `camera`, overall RMS reprojection error [px], per-view RMS [px], views used."""

    camera: CameraIntrinsics
    rms_px: float
    per_view_rms_px: tuple[float, ...]
    n_views: int


def calibrate_intrinsics(
    views: list[CharucoView], width: int, height: int, fix_distortion: bool = True, min_views: int = 10
) -> IntrinsicsResult:
    """cv2.calibrateCamera over ChArUco views of an image `width` x `height` [px]."""
    views = [v for v in views if v is not None]
    if len(views) < min_views:
        raise CalibrationError(f"intrinsics need at least {min_views} usable ChArUco views, got {len(views)}")
    obj = [v.object_points.astype(np.float32) for v in views]
    img = [v.image_points.astype(np.float32) for v in views]
    f0 = 0.5 * height / np.tan(np.deg2rad(30.0))
    K0 = np.array([[f0, 0.0, (width - 1) / 2.0], [0.0, f0, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    flags = cv2.CALIB_USE_INTRINSIC_GUESS
    if fix_distortion:
        flags |= cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST
    try:
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, (width, height), K0, np.zeros(5), flags=flags)
    except cv2.error as exc:
        raise CalibrationError(f"cv2.calibrateCamera failed: {str(exc).strip().splitlines()[-1]}") from exc
    per_view = []
    for o, i, r, t in zip(obj, img, rvecs, tvecs, strict=True):
        p, _ = cv2.projectPoints(o, r, t, K, dist)
        per_view.append(float(np.sqrt(np.mean(np.sum((p.reshape(-1, 2) - i) ** 2, axis=1)))))
    return IntrinsicsResult(
        CameraIntrinsics.from_matrix(K, width, height, dist), float(rms), tuple(per_view), len(views)
    )
