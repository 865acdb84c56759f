"""Where to look for the hand board: a pixel region around its predicted or last seen corners.

Marker detection cost grows with the image area (adaptive thresholds, contours, AprilTag corner refinement), while
the hand board covers about 1 % of a 1280x960 frame. `MarkerTracker` therefore detects in a crop around the board's
expected image position (the prior board pose projected, and the last detected board corners) and falls back to
the full frame when the crop does not hold the whole board. Pixel coordinates: x right, y down, origin at the top
left pixel corner of the full image.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from calibration.files import CameraIntrinsics
from calibration.transforms import rvec_tvec

__all__ = ["PixelRegion", "RegionConfig", "project_points"]


@dataclass(frozen=True)
class RegionConfig:
    """Board search region: the expected board corners' bounding box grown by `margin_spans` times its larger side
    (at least `min_margin_px` [px]); the crop holds the board if every board corner, projected with the pose found
    in it, lies at least `edge_px` [px] inside the crop's cut edges (edges on the image border do not count)."""

    margin_spans: float = 1.0
    min_margin_px: float = 40.0
    edge_px: float = 12.0


@dataclass(frozen=True)
class PixelRegion:
    """Axis-aligned crop [x0, x1) × [y0, y1) [px] of an image of `width` x `height` px."""

    x0: int
    y0: int
    x1: int
    y1: int
    width: int
    height: int

    @classmethod
    def around(cls, points: np.ndarray, width: int, height: int, config: RegionConfig) -> PixelRegion | None:
        """Region around the points (N, 2) [px] grown by the margin and clipped to the image; None if no finite point
        falls inside the image or the region would be empty."""
        pts = np.asarray(points, float).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        inside = (pts[:, 0] >= 0) & (pts[:, 0] < width) & (pts[:, 1] >= 0) & (pts[:, 1] < height)
        if not inside.any():
            return None
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        margin = max(config.min_margin_px, config.margin_spans * float(np.max(hi - lo)))
        x0, y0 = (int(max(0, np.floor(v - margin))) for v in lo)
        x1 = int(min(width, np.ceil(hi[0] + margin)))
        y1 = int(min(height, np.ceil(hi[1] + margin)))
        if x1 - x0 < 8 or y1 - y0 < 8:
            return None
        return cls(x0, y0, x1, y1, width, height)

    @property
    def offset(self) -> np.ndarray:
        """Top-left corner (x0, y0) [px]: add it to crop coordinates to get full-image coordinates."""
        return np.array([self.x0, self.y0], float)

    @property
    def is_full_frame(self) -> bool:
        return (self.x0, self.y0, self.x1, self.y1) == (0, 0, self.width, self.height)

    def crop(self, image: np.ndarray) -> np.ndarray:
        """The region of an (H, W) or (H, W, C) image, contiguous (OpenCV needs it)."""
        return np.ascontiguousarray(image[self.y0 : self.y1, self.x0 : self.x1])

    def holds(self, points: np.ndarray, edge_px: float) -> bool:
        """Whether every point (N, 2) [px, full image] lies `edge_px` inside each cut edge of the region (an edge on
        the image border is no cut: a point beyond it is outside the image for the full frame too)."""
        pts = np.asarray(points, float).reshape(-1, 2)
        if not np.all(np.isfinite(pts)):
            return False
        x, y = pts[:, 0], pts[:, 1]
        ok = np.ones(len(pts), bool)
        if self.x0 > 0:
            ok &= x >= self.x0 + edge_px
        if self.y0 > 0:
            ok &= y >= self.y0 + edge_px
        if self.x1 < self.width:
            ok &= x <= self.x1 - edge_px
        if self.y1 < self.height:
            ok &= y <= self.y1 - edge_px
        return bool(ok.all())


def project_points(T_camera_object: np.ndarray, points: np.ndarray, camera: CameraIntrinsics) -> np.ndarray:
    """Pixel positions (N, 2) of object points (N, 3) [m] seen with pose T_camera_object (4, 4); NaN rows for points
    at or behind the camera plane. Pinhole with the calibration's distortion."""
    pts = np.asarray(points, float).reshape(-1, 3)
    p_cam = pts @ T_camera_object[:3, :3].T + T_camera_object[:3, 3]
    rvec, tvec = rvec_tvec(T_camera_object)
    uv, _ = cv2.projectPoints(pts, rvec, tvec, camera.matrix, camera.dist)
    uv = uv.reshape(-1, 2)
    uv[p_cam[:, 2] <= 1e-6] = np.nan
    return uv
