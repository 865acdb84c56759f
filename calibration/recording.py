"""Recorded data: a folder of images and a poses file naming, per image, what the arm reported when it was taken.

Poses file (JSON, `POSES_FORMAT` version 1)::

    {"format": "olfc-poses", "version": 1,
     "angle_unit": "rad" | "deg", "length_unit": "m" | "mm", "tension_unit": "N",
     "joint_names": [5 names], "muscle_names": [10 names],          (optional, checked when given)
     "zero_posture_lengths": [10 numbers],                          (optional; motor lengths at θ = 0)
     "frames": [{"image": "pose_000.png",                           (a file in the images folder)
                 "theta": [5 numbers] | null,                       (joint angles; null without joint sensors)
                 "length": [10 numbers],                            (optional: motor-side muscle lengths)
                 "tension": [10 numbers]}, ...]}                    (optional: muscle tensions)

ChArUco views for the intrinsics are the images named `charuco_*.png` / `.jpg` in the same folder.
Ground truth, where there is one (simulation), lives in a separate `truth.json` that no solver reads.
Every problem is a `RecordingError` whose one-line message names the file and the field. Units: SI inside.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from calibration.files import CalibrationError

__all__ = [
    "POSES_FORMAT",
    "TRUTH_FILE",
    "PoseFrame",
    "Recording",
    "RecordingError",
    "charuco_image_paths",
    "load_recording",
    "poses_to_dict",
    "read_image",
]

POSES_FORMAT = "olfc-poses"
#: Ground truth of a simulated recording; read only to report accuracy, never by a solver.
TRUTH_FILE = "truth.json"
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
_N_JOINTS, _N_MUSCLES = 5, 10
_ANGLE_SCALE = {"rad": 1.0, "deg": math.pi / 180.0}
_LENGTH_SCALE = {"m": 1.0, "mm": 1e-3}


class RecordingError(CalibrationError):
    """A recorded-data folder or poses file is missing, unreadable, malformed or inconsistent."""


@dataclass(frozen=True)
class PoseFrame:
    """One recorded image: its file name, θ [rad] (5,) or None, motor lengths [m] (10,) and tensions [N] (10,)."""

    image: str
    theta: np.ndarray | None = None
    length: np.ndarray | None = None
    tension: np.ndarray | None = None


@dataclass(frozen=True)
class Recording:
    """A validated recording: the images folder, its pose frames, the zero-posture lengths [m] if given."""

    images_dir: Path
    frames: tuple[PoseFrame, ...]
    zero_posture_lengths: np.ndarray | None = None

    def image_path(self, frame: PoseFrame) -> Path:
        """Path of a frame's image."""
        return self.images_dir / frame.image


def _vector(value: object, n: int, where: str, scale: float) -> np.ndarray:
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__"):
        raise RecordingError(f"{where} must be a list of {n} numbers, got {type(value).__name__}")
    if len(value) != n or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
        raise RecordingError(f"{where} must be a list of {n} numbers, got {value!r}"[:200])
    arr = np.asarray(value, float) * scale
    if not np.isfinite(arr).all():
        raise RecordingError(f"{where} contains NaN or inf")
    return arr


def _unit(data: dict, key: str, table: dict, default: str, where: str) -> float:
    unit = data.get(key, default)
    if unit not in table:
        raise RecordingError(f"{where}: {key} must be one of {sorted(table)}, got {unit!r}")
    return table[unit]


def _read_json(path: Path, what: str) -> object:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise RecordingError(f"{what} {str(path)!r} does not exist") from exc
    except IsADirectoryError as exc:
        raise RecordingError(f"{what} {str(path)!r} is a folder, not a file") from exc
    except OSError as exc:
        raise RecordingError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise RecordingError(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start})") from exc
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        detail = f"{exc.msg} at line {exc.lineno}" if isinstance(exc, json.JSONDecodeError) else "nested too deeply"
        raise RecordingError(f"{what} {str(path)!r} is not valid JSON: {detail}") from exc


def load_recording(images_dir: Path | str, poses_file: Path | str, require: tuple[str, ...] = ()) -> Recording:
    """Read and validate a poses file against its images folder.

    `require`: per-frame fields that must be present in every frame ("theta", "length", "tension").
    Checks: format and version, units, names, vector sizes, finite values, unique image names, every named
    image exists in `images_dir` and no image is listed twice.
    """
    images_dir, poses_file = Path(images_dir), Path(poses_file)
    if not images_dir.is_dir():
        raise RecordingError(f"--images {str(images_dir)!r} is not a folder")
    data = _read_json(poses_file, "poses file")
    where = f"poses file {str(poses_file)!r}"
    if not isinstance(data, dict):
        raise RecordingError(f"{where} must hold a JSON object, got {type(data).__name__}")
    if data.get("format") != POSES_FORMAT or data.get("version") != 1:
        raise RecordingError(
            f"{where}: expected format {POSES_FORMAT!r} version 1, got {data.get('format')!r} {data.get('version')!r}"
        )
    angle = _unit(data, "angle_unit", _ANGLE_SCALE, "rad", where)
    length = _unit(data, "length_unit", _LENGTH_SCALE, "m", where)
    for key, n in (("joint_names", _N_JOINTS), ("muscle_names", _N_MUSCLES)):
        names = data.get(key)
        if names is not None and (not isinstance(names, list) or len(names) != n):
            raise RecordingError(f"{where}: {key} must list {n} names, got {names!r}"[:200])
    zero = data.get("zero_posture_lengths")
    zero = None if zero is None else _vector(zero, _N_MUSCLES, f"{where}: zero_posture_lengths", length)
    frames_in = data.get("frames")
    if not isinstance(frames_in, list) or not frames_in:
        raise RecordingError(f"{where}: 'frames' must be a non-empty list")
    frames, seen = [], set()
    for k, f in enumerate(frames_in):
        at = f"{where}: frames[{k}]"
        if not isinstance(f, dict):
            raise RecordingError(f"{at} must be an object, got {type(f).__name__}")
        image = f.get("image")
        if not isinstance(image, str) or not image or Path(image).name != image:
            raise RecordingError(f"{at}.image must be a file name in the images folder, got {image!r}")
        if image in seen:
            raise RecordingError(f"{at}.image {image!r} is listed twice")
        seen.add(image)
        if not (images_dir / image).is_file():
            raise RecordingError(f"{at}: image {image!r} is missing from {str(images_dir)!r}")
        fields = {}
        for key, n, scale in (("theta", _N_JOINTS, angle), ("length", _N_MUSCLES, length), ("tension", _N_MUSCLES, 1)):
            value = f.get(key)
            if value is None:
                if key in require:
                    raise RecordingError(f"{at} has no {key!r} (needed here)")
                fields[key] = None
            else:
                fields[key] = _vector(value, n, f"{at}.{key}", scale)
        frames.append(PoseFrame(image, **fields))
    listed = {p.name for p in images_dir.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES}
    unlisted = sorted(listed - seen - {p.name for p in charuco_image_paths(images_dir)})
    if unlisted:
        raise RecordingError(
            f"{where} lists {len(frames)} images but {str(images_dir)!r} holds {len(unlisted)} more pose image(s) "
            f"it does not name (first: {unlisted[0]!r}); ChArUco views must be named charuco_*"
        )
    return Recording(images_dir, tuple(frames), zero)


def charuco_image_paths(images_dir: Path | str) -> list[Path]:
    """The ChArUco views of a recording folder (`charuco_*.png|jpg|jpeg`), sorted by name."""
    return sorted(p for p in Path(images_dir).glob("charuco_*") if p.suffix.lower() in _IMAGE_SUFFIXES and p.is_file())


def read_image(path: Path | str) -> np.ndarray:
    """RGB uint8 image (H, W, 3) of an image file; `RecordingError` if it cannot be decoded."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise RecordingError(f"cannot read image {str(path)!r} (missing, empty or not an image)")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def poses_to_dict(
    frames: list[PoseFrame],
    joint_names: tuple[str, ...],
    muscle_names: tuple[str, ...],
    zero_posture_lengths: np.ndarray | None = None,
) -> dict:
    """JSON-ready poses file (rad, m, N) of `frames`."""

    def vec(v: np.ndarray | None) -> list | None:
        return None if v is None else np.asarray(v, float).tolist()

    out = {
        "format": POSES_FORMAT,
        "version": 1,
        "angle_unit": "rad",
        "length_unit": "m",
        "tension_unit": "N",
        "joint_names": list(joint_names),
        "muscle_names": list(muscle_names),
        "frames": [
            {"image": f.image, "theta": vec(f.theta), "length": vec(f.length), "tension": vec(f.tension)}
            for f in frames
        ],
    }
    if zero_posture_lengths is not None:
        out["zero_posture_lengths"] = vec(zero_posture_lengths)
    return out
