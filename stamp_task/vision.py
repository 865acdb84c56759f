"""Vision: render the head camera → detect ArUco markers → marker and hand-board poses in the camera frame.

The camera model comes from the calibration file (`calibration.files.Calibration`), never from the
simulator. Poses are OpenCV camera frame (x right, y down, z forward) in m. Planar targets have two
pose solutions; the wrong one ("flip") is rejected as `stamp_task.planar_pose` describes. The hand
board is searched in a region around its expected position first (`stamp_task.board_region`).
A frame without a usable marker gives `observed=False` and a reason, never an OpenCV exception.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from calibration.files import Calibration, HandBoardSpec
from calibration.transforms import invert, rvec_tvec
from stamp_task.board_region import PixelRegion, RegionConfig, project_points
from stamp_task.planar_pose import FlipPolicy, select_planar_solution, solve_planar_pose
from stamp_task.scene_camera import SceneCamera, VisionError

__all__ = [
    "APRILTAG_PIXEL_SHIFT",
    "BoardObservation",
    "FlipPolicy",
    "FrameObservation",
    "MarkerObservation",
    "MarkerTracker",
    "SceneCamera",
    "VisionError",
    "select_planar_solution",
    "solve_planar_pose",
]


#: Shift [px] from the corners of `CORNER_REFINE_APRILTAG` to OpenCV's pixel convention. OpenCV's AprilTag quad fit
#: takes (0, 0) at the top-left corner of the top-left pixel (the AprilTag library's convention), OpenCV and the
#: calibrated camera at that pixel's centre: its corners come out half a pixel right of and below the others'
#: (exactly, on a marker drawn on the pixel grid; `tests/stamp_task/test_vision.py`).
APRILTAG_PIXEL_SHIFT = -0.5


@dataclass(frozen=True)
class MarkerObservation:
    """One detected marker: `id`, `T_camera_marker` (4, 4) [m], RMS `reprojection_error` [px], `corners` (4, 2) [px]."""

    id: int
    T_camera_marker: np.ndarray
    reprojection_error: float
    corners: np.ndarray


@dataclass(frozen=True)
class BoardObservation:
    """The hand board in one frame; `observed=False` comes with a `reason` and no pose.

    `T_camera_board` (4, 4) [m]; `reprojection_error` RMS [px]; `marker_ids` used; `error_ratio`: reprojection
    error of the rejected planar solution over the chosen one (large = unambiguous).
    """

    observed: bool
    reason: str = ""
    T_camera_board: np.ndarray | None = None
    reprojection_error: float = float("nan")
    marker_ids: tuple[int, ...] = ()
    error_ratio: float = float("nan")


@dataclass(frozen=True)
class FrameObservation:
    """All detections of one image: raw corners per id [px], single-marker poses, the hand board."""

    corners: dict[int, np.ndarray]
    markers: dict[int, MarkerObservation]
    board: BoardObservation
    rejected_markers: dict[int, str] = field(default_factory=dict)


class MarkerTracker:
    """Detects the calibration's markers in images and solves their poses with the calibrated camera.

    Args:
        calibration: camera intrinsics, marker dictionary, desk marker and hand board.
        policy: flip rejection thresholds.
        max_reprojection_px: a pose reprojecting worse than this [px] is rejected.
        min_board_markers: fewest hand-board markers for a board pose.
        region: board search region (`stamp_task.board_region`); None always searches the full frame.
    """

    def __init__(
        self,
        calibration: Calibration,
        policy: FlipPolicy | None = None,
        max_reprojection_px: float = 1.5,
        min_board_markers: int = 1,
        region: RegionConfig | None = RegionConfig(),
    ) -> None:
        self.calibration = calibration
        self.policy = policy or FlipPolicy()
        self.max_reprojection_px = max_reprojection_px
        self.min_board_markers = min_board_markers
        self.region = region
        code = getattr(cv2.aruco, calibration.markers.dictionary, None)
        if not isinstance(code, int):
            raise VisionError(f"unknown ArUco dictionary {calibration.markers.dictionary!r} in the calibration")
        # Two detectors: AprilTag edge-fit corner refinement first (on 1280x960 renders of a ~75 px hand board of
        # 1 mm thick marker plates: board positions 1.3 mm median / 3.0 mm max off, SUBPIX 3.4 / 6.6 mm; 18 ms
        # instead of 3 ms), then SUBPIX for the markers it missed (it drops about one in five obliquely seen boards).
        # Each detector comes with the shift [px] that puts its corners in OpenCV's pixel convention
        # (`APRILTAG_PIXEL_SHIFT`).
        self._detectors = []
        for method, shift in (
            (cv2.aruco.CORNER_REFINE_APRILTAG, APRILTAG_PIXEL_SHIFT),
            (cv2.aruco.CORNER_REFINE_SUBPIX, 0.0),
        ):
            params = cv2.aruco.DetectorParameters()
            params.cornerRefinementMethod = method
            detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(code), params)
            self._detectors.append((detector, np.full(2, shift)))
        self._expected_ids = {calibration.markers.desk_marker_id, *calibration.markers.hand_board.ids}
        self._board_corners = np.vstack([self.board.object_corners(i) for i in self.board.ids])  # (4n, 3) [m]
        self.T_camera_board_prev = None
        self.last_region: PixelRegion | None = None  # the crop the last `observe` used (None: the full frame)

    @property
    def T_camera_board_prev(self) -> np.ndarray | None:
        """The last observed board pose (4, 4) [m] (flip prior, search region). Setting it forgets the last detected
        board corners (`observe` records them with the pose)."""
        return self._T_camera_board_prev

    @T_camera_board_prev.setter
    def T_camera_board_prev(self, T: np.ndarray | None) -> None:
        self._T_camera_board_prev = T
        self._board_pixels_prev: np.ndarray | None = None

    def __repr__(self) -> str:
        c = self.calibration.camera
        return f"MarkerTracker({self.calibration.markers.dictionary}, {c.width}x{c.height}, board ids {self.board.ids})"

    @property
    def board(self) -> HandBoardSpec:
        """The hand board layout."""
        return self.calibration.markers.hand_board

    def detect(
        self, image: np.ndarray, region: PixelRegion | None = None, cropped: bool = False
    ) -> dict[int, np.ndarray]:
        """Marker corners per id (4, 2) [px, full image] in an RGB (H, W, 3) or gray (H, W) uint8 image, searched in
        `region` only if given (the second detector then runs only for missing hand-board markers). `cropped`: the
        image is that region of the frame already (a region render), not the whole frame."""
        img = np.asarray(image)
        cam = self.calibration.camera
        shape = (cam.height, cam.width)
        if cropped and region is not None:
            shape = (region.y1 - region.y0, region.x1 - region.x0)
        if img.ndim not in (2, 3) or img.shape[:2] != shape:
            raise VisionError(
                f"image of shape {img.shape} does not match the calibrated {cam.width}x{cam.height} camera"
                + ("" if shape == (cam.height, cam.width) else f" region {shape[1]}x{shape[0]}")
            )
        if region is not None and not cropped:
            img = region.crop(img)
        gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img
        offset = np.zeros(2) if region is None else region.offset
        expected = self._expected_ids if region is None else set(self.board.ids)
        out: dict[int, np.ndarray] = {}
        for detector, convention in self._detectors:
            corners, ids, _ = detector.detectMarkers(gray)
            if ids is not None:
                shift = offset + convention
                for c, i in zip(corners, np.asarray(ids).ravel(), strict=True):
                    out.setdefault(int(i), np.asarray(c, float).reshape(4, 2) + shift)  # first detector wins
            if expected <= out.keys():
                break
        return out

    def board_region(self, T_camera_board: np.ndarray | None) -> PixelRegion | None:
        """Search region around the board corners projected with `T_camera_board` and the last detected ones; None
        when the region search is off or there is neither."""
        cam = self.calibration.camera
        points = [] if self._board_pixels_prev is None else [self._board_pixels_prev]
        if T_camera_board is not None:
            points.append(project_points(T_camera_board, self._board_corners, cam))
        if self.region is None or not points:
            return None
        return PixelRegion.around(np.vstack(points), cam.width, cam.height, self.region)

    def observe(
        self, image: np.ndarray, T_camera_board_prior: np.ndarray | None = None, search_region: bool = True
    ) -> FrameObservation:
        """Detect markers and solve the desk-marker and hand-board poses in one image.

        The board prior (for flip rejection) is `T_camera_board_prior` or else the last observed board pose. With a
        prior or a last detection (and `region` set), markers are searched in the board's region first; the full
        frame is searched when the board is not observed there or its projected corners leave the region. The desk
        marker is then reported only if it lies in the region (the full frame always reports it).
        `search_region=False` searches the full frame only.
        """
        prior = T_camera_board_prior if T_camera_board_prior is not None else self.T_camera_board_prev
        region, corners, board = self._observe_in_region(image, prior) if search_region else (None, {}, None)
        if region is None:
            corners = self.detect(image)
            board = self.observe_board(corners, prior)
        self.last_region = region
        return self._frame(corners, board)

    def _frame(self, corners: dict[int, np.ndarray], board: BoardObservation) -> FrameObservation:
        """The frame's observation: the desk marker's pose if detected; remembers an observed board."""
        markers: dict[int, MarkerObservation] = {}
        rejected: dict[int, str] = {}
        desk = self.calibration.markers.desk_marker_id
        if desk in corners:
            h = self.calibration.markers.desk_marker_size / 2.0
            obj = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
            T, err, _, reason = solve_planar_pose(obj, corners[desk], self.calibration.camera, True, None, self.policy)
            if T is not None:
                markers[desk] = MarkerObservation(desk, T, err, corners[desk])
            else:
                rejected[desk] = reason
        if board.observed:
            self.T_camera_board_prev = board.T_camera_board
            self._board_pixels_prev = np.vstack([corners[i] for i in board.marker_ids])
        return FrameObservation(corners, markers, board, rejected)

    def observe_region(
        self, crop: np.ndarray, region: PixelRegion, T_camera_board_prior: np.ndarray | None = None
    ) -> FrameObservation | None:
        """Like `observe`, on `crop`, the image of `region` only (e.g. `SceneCamera.render(data, region)`); None when
        the region does not hold the observed board: then observe the full frame."""
        prior = T_camera_board_prior if T_camera_board_prior is not None else self.T_camera_board_prev
        corners = self.detect(crop, region, cropped=True)
        board = self.observe_board(corners, prior)
        if not (board.observed and region.holds(self._board_pixels(board), (self.region or RegionConfig()).edge_px)):
            return None
        self.last_region = region
        return self._frame(corners, board)

    def _observe_in_region(
        self, image: np.ndarray, prior: np.ndarray | None
    ) -> tuple[PixelRegion | None, dict[int, np.ndarray], BoardObservation | None]:
        """Board search in the expected region and, when the board seen there reaches beyond it, once more in the
        region around that board; (None, {}, None) when neither crop holds the observed board (or no region)."""
        region = self.board_region(prior)
        for _ in range(2):
            if region is None or region.is_full_frame:
                return None, {}, None
            corners = self.detect(image, region)
            board = self.observe_board(corners, prior)
            if not board.observed:
                return None, {}, None
            pixels = self._board_pixels(board)
            if region.holds(pixels, self.region.edge_px):
                return region, corners, board
            region = PixelRegion.around(pixels, region.width, region.height, self.region)
        return None, {}, None

    def _board_pixels(self, board: BoardObservation) -> np.ndarray:
        """All board marker corners (4n, 2) [px] projected with the observed board pose."""
        return project_points(board.T_camera_board, self._board_corners, self.calibration.camera)

    def observe_board(self, corners: dict[int, np.ndarray], T_prior: np.ndarray | None = None) -> BoardObservation:
        """Hand-board pose from all detected board corners in one solvePnP."""
        ids = tuple(i for i in self.board.ids if i in corners)
        if len(ids) < self.min_board_markers or not ids:
            return BoardObservation(
                False, f"{len(ids)} hand-board marker(s) detected, need {max(1, self.min_board_markers)}"
            )
        obj = np.vstack([self.board.object_corners(i) for i in ids])
        img = np.vstack([corners[i] for i in ids])
        T, err, ratio, reason = solve_planar_pose(obj, img, self.calibration.camera, False, T_prior, self.policy)
        if T is None:
            return BoardObservation(False, reason, None, err, ids, ratio)
        if err > self.max_reprojection_px:
            return BoardObservation(
                False, f"reprojection error {err:.2f} px > {self.max_reprojection_px} px", None, err, ids, ratio
            )
        return BoardObservation(True, "", T, err, ids, ratio)

    def T_body_board(self, board: BoardObservation) -> np.ndarray:
        """Observed board pose (4, 4) in the body frame: T_body_camera · T_camera_board."""
        if not board.observed or board.T_camera_board is None:
            raise VisionError(f"the hand board was not observed: {board.reason}")
        return self.calibration.T_body_camera @ board.T_camera_board

    def T_body_hand(self, board: BoardObservation) -> np.ndarray:
        """Observed hand pose (4, 4) in the body frame: T_body_camera · T_camera_board · T_board_hand."""
        return self.T_body_board(board) @ invert(self.calibration.T_hand_board)

    def draw(self, image: np.ndarray, frame: FrameObservation) -> np.ndarray:
        """Copy of an RGB image with detected markers, ids and board / marker axes drawn."""
        out = np.ascontiguousarray(np.asarray(image).copy())
        if frame.corners:
            ids = np.array(list(frame.corners), dtype=np.int32).reshape(-1, 1)
            cs = [c.reshape(1, 4, 2).astype(np.float32) for c in frame.corners.values()]
            cv2.aruco.drawDetectedMarkers(out, cs, ids)
        K, dist = self.calibration.camera.matrix, self.calibration.camera.dist
        poses = [(m.T_camera_marker, self.calibration.markers.desk_marker_size) for m in frame.markers.values()]
        if frame.board.observed:
            poses.append((frame.board.T_camera_board, self.board.marker_size * 1.5))
        for T, length in poses:
            rvec, tvec = rvec_tvec(T)
            cv2.drawFrameAxes(out, K, dist, rvec, tvec, length, 2)
        text = "board: " + (
            f"{len(frame.board.marker_ids)} markers, {frame.board.reprojection_error:.2f} px"
            if frame.board.observed
            else f"not observed ({frame.board.reason})"
        )
        cv2.putText(out, text, (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 255, 0), 2)
        return out
