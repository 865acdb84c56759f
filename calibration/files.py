"""The calibration file: one versioned, validated JSON read by everything that uses the camera.

Schema (version 1), lengths in m, pixels in px, transforms 4x4 row-major lists:
    schema_version: 1
    camera: width, height [px]; fx, fy, cx, cy [px]; distortion: OpenCV (k1, k2, p1, p2, k3)
    T_body_camera: OpenCV camera frame (x right, y down, z forward) in the body (torso) frame
    markers: dictionary (OpenCV name), desk_marker_id, desk_marker_size [m],
             hand_board: ids (4 ints), marker_size [m], centers (N, 2) [m] in the board frame
    T_hand_board: hand board frame in the design hand frame
    info: free-form provenance (seed, date, tool); not validated
Loading checks every field and raises `CalibrationError` naming the bad one.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.errors import OlfcError
from olfc.outputs import write_text_atomic

__all__ = [
    "SCHEMA_VERSION",
    "Calibration",
    "CalibrationError",
    "CameraIntrinsics",
    "HandBoardSpec",
    "MarkerSpec",
    "calibration_from_dict",
    "calibration_to_dict",
    "load_calibration",
    "save_calibration",
]

SCHEMA_VERSION = 1


class CalibrationError(OlfcError, ValueError):
    """A calibration file or calibration input is missing, malformed or inconsistent."""


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole camera: image size [px], focal lengths and principal point [px], OpenCV distortion (5,)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def matrix(self) -> np.ndarray:
        """Camera matrix K (3, 3) [px]."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist(self) -> np.ndarray:
        """Distortion coefficients as an OpenCV array (5,)."""
        return np.asarray(self.distortion, float)

    @classmethod
    def from_matrix(cls, K: np.ndarray, width: int, height: int, dist: np.ndarray | None = None) -> CameraIntrinsics:
        """From a camera matrix (3, 3) [px] and image size [px]."""
        d = np.zeros(5) if dist is None else np.asarray(dist, float).ravel()[:5]
        return cls(
            int(width),
            int(height),
            float(K[0, 0]),
            float(K[1, 1]),
            float(K[0, 2]),
            float(K[1, 2]),
            tuple(float(x) for x in d),
        )


@dataclass(frozen=True)
class HandBoardSpec:
    """The hand marker board: marker `ids`, side `marker_size` [m], marker `centers` (N, 2) [m] in the board frame."""

    ids: tuple[int, ...]
    marker_size: float
    centers: tuple[tuple[float, float], ...]

    def object_corners(self, marker_id: int) -> np.ndarray:
        """Corners (4, 3) [m] of one marker in the board frame, OpenCV order (TL, TR, BR, BL; y up)."""
        u, v = self.centers[self.ids.index(marker_id)]
        h = self.marker_size / 2.0
        return np.array([[u - h, v + h, 0.0], [u + h, v + h, 0.0], [u + h, v - h, 0.0], [u - h, v - h, 0.0]])


@dataclass(frozen=True)
class MarkerSpec:
    """Marker dictionary (OpenCV name), the desk marker (id, side [m]) and the hand board."""

    dictionary: str
    desk_marker_id: int
    desk_marker_size: float
    hand_board: HandBoardSpec


@dataclass(frozen=True)
class Calibration:
    """Everything vision needs: intrinsics, camera pose in the body frame, markers, board-to-hand."""

    camera: CameraIntrinsics
    T_body_camera: np.ndarray
    markers: MarkerSpec
    T_hand_board: np.ndarray
    info: dict = field(default_factory=dict)


# --------------------------------------------------------------------------------- writing
def calibration_to_dict(cal: Calibration) -> dict:
    """JSON-ready dict of a calibration (schema `SCHEMA_VERSION`)."""
    c, m = cal.camera, cal.markers
    return {
        "schema_version": SCHEMA_VERSION,
        "camera": {
            "width": c.width,
            "height": c.height,
            "fx": c.fx,
            "fy": c.fy,
            "cx": c.cx,
            "cy": c.cy,
            "distortion": list(c.distortion),
        },
        "T_body_camera": np.asarray(cal.T_body_camera, float).tolist(),
        "markers": {
            "dictionary": m.dictionary,
            "desk_marker_id": m.desk_marker_id,
            "desk_marker_size": m.desk_marker_size,
            "hand_board": {
                "ids": list(m.hand_board.ids),
                "marker_size": m.hand_board.marker_size,
                "centers": [list(p) for p in m.hand_board.centers],
            },
        },
        "T_hand_board": np.asarray(cal.T_hand_board, float).tolist(),
        "info": cal.info,
    }


def save_calibration(path: Path | str, cal: Calibration) -> None:
    """Write `cal` as JSON to `path` (validated first, so a bad calibration is never written)."""
    data = calibration_to_dict(cal)
    calibration_from_dict(data)
    try:
        write_text_atomic(Path(path), json.dumps(data, indent=2))
    except OlfcError as exc:
        raise CalibrationError(str(exc)) from exc


# --------------------------------------------------------------------------------- reading
def load_calibration(path: Path | str) -> Calibration:
    """Read and validate a calibration file; `CalibrationError` names the bad field."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise CalibrationError(f"cannot read calibration file {str(p)!r}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise CalibrationError(f"calibration file {str(p)!r} is not UTF-8 text (byte {exc.start})") from exc
    try:
        data = json.loads(text)
    except RecursionError as exc:
        raise CalibrationError(f"calibration file {str(p)!r} is nested too deeply to be a calibration") from exc
    except json.JSONDecodeError as exc:
        raise CalibrationError(
            f"calibration file {str(p)!r} is not valid JSON: {exc.msg} at line {exc.lineno}"
        ) from exc
    return calibration_from_dict(data)


def _get(obj: object, key: str, path: str) -> object:
    if not isinstance(obj, dict):
        raise CalibrationError(f"{path or 'calibration'} must be an object, got {type(obj).__name__}")
    if key not in obj:
        raise CalibrationError(f"missing field {(path + '.' if path else '') + key!r}")
    return obj[key]


def _number(value: object, name: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CalibrationError(f"field {name!r} must be a number, got {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        raise CalibrationError(f"field {name!r} must be finite, got {value!r}")
    if positive and not value > 0:
        raise CalibrationError(f"field {name!r} must be > 0, got {value!r}")
    return float(value)


def _integer(value: object, name: str, positive: bool = False) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise CalibrationError(f"field {name!r} must be an integer, got {type(value).__name__} {value!r}")
    if positive and value <= 0:
        raise CalibrationError(f"field {name!r} must be > 0, got {value!r}")
    return int(value)


def _array(value: object, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"field {name!r} must be a numeric array of shape {shape}, got {value!r}") from exc
    if arr.ndim != len(shape) or any(s is not None and a != s for a, s in zip(arr.shape, shape, strict=True)):
        raise CalibrationError(f"field {name!r} must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise CalibrationError(f"field {name!r} contains NaN or inf")
    return arr


def _transform(value: object, name: str) -> np.ndarray:
    T = _array(value, name, (4, 4))
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise CalibrationError(f"field {name!r}: last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > 1e-6 or np.linalg.det(R) < 0:
        raise CalibrationError(
            f"field {name!r}: rotation is not orthonormal with det +1 "
            f"(|RᵀR − I| = {err:.2e}, det = {np.linalg.det(R):.3f})"
        )
    return T


def calibration_from_dict(data: object) -> Calibration:
    """Validate a parsed calibration dict and build the `Calibration`."""
    version = _get(data, "schema_version", "")
    if version != SCHEMA_VERSION:
        raise CalibrationError(f"unknown schema_version {version!r} (this tool reads version {SCHEMA_VERSION})")
    cam = _get(data, "camera", "")
    camera = CameraIntrinsics(
        width=_integer(_get(cam, "width", "camera"), "camera.width", positive=True),
        height=_integer(_get(cam, "height", "camera"), "camera.height", positive=True),
        fx=_number(_get(cam, "fx", "camera"), "camera.fx", positive=True),
        fy=_number(_get(cam, "fy", "camera"), "camera.fy", positive=True),
        cx=_number(_get(cam, "cx", "camera"), "camera.cx"),
        cy=_number(_get(cam, "cy", "camera"), "camera.cy"),
        distortion=tuple(_array(_get(cam, "distortion", "camera"), "camera.distortion", (5,)).tolist()),
    )
    for name, value, size in (("cx", camera.cx, camera.width), ("cy", camera.cy, camera.height)):
        if not 0.0 <= value <= size:
            raise CalibrationError(f"field 'camera.{name}' must lie in the image, [0, {size}] px, got {value!r}")
    T_body_camera = _transform(_get(data, "T_body_camera", ""), "T_body_camera")
    mk = _get(data, "markers", "")
    dictionary = _get(mk, "dictionary", "markers")
    if not isinstance(dictionary, str) or not dictionary.startswith("DICT_"):
        raise CalibrationError(f"field 'markers.dictionary' must be an OpenCV dictionary name, got {dictionary!r}")
    hb = _get(mk, "hand_board", "markers")
    ids = _get(hb, "ids", "markers.hand_board")
    if not isinstance(ids, list) or len(ids) == 0:
        raise CalibrationError(f"field 'markers.hand_board.ids' must be a non-empty list of integers, got {ids!r}")
    ids_t = tuple(_integer(i, "markers.hand_board.ids") for i in ids)
    if min(ids_t) < 0:
        raise CalibrationError(f"field 'markers.hand_board.ids' must be >= 0, got {list(ids_t)}")
    if len(set(ids_t)) != len(ids_t):
        raise CalibrationError(f"field 'markers.hand_board.ids' has duplicates: {list(ids_t)}")
    centers = _array(_get(hb, "centers", "markers.hand_board"), "markers.hand_board.centers", (len(ids_t), 2))
    board = HandBoardSpec(
        ids=ids_t,
        marker_size=_number(_get(hb, "marker_size", "markers.hand_board"), "markers.hand_board.marker_size", True),
        centers=tuple((float(u), float(v)) for u, v in centers),
    )
    markers = MarkerSpec(
        dictionary=dictionary,
        desk_marker_id=_integer(_get(mk, "desk_marker_id", "markers"), "markers.desk_marker_id"),
        desk_marker_size=_number(_get(mk, "desk_marker_size", "markers"), "markers.desk_marker_size", True),
        hand_board=board,
    )
    if markers.desk_marker_id < 0 or markers.desk_marker_id in ids_t:
        raise CalibrationError(
            f"field 'markers.desk_marker_id' must be >= 0 and differ from the hand-board ids {list(ids_t)}, "
            f"got {markers.desk_marker_id}"
        )
    T_hand_board = _transform(_get(data, "T_hand_board", ""), "T_hand_board")
    info = data.get("info", {}) if isinstance(data, dict) else {}
    return Calibration(camera, T_body_camera, markers, T_hand_board, info if isinstance(info, dict) else {})
