"""Calibration file round trip and one clear CalibrationError per broken field."""

import copy
import json

import numpy as np
import pytest

from calibration.files import (
    Calibration,
    CalibrationError,
    CameraIntrinsics,
    HandBoardSpec,
    MarkerSpec,
    calibration_to_dict,
    load_calibration,
    save_calibration,
)


def _cal():
    T = np.eye(4)
    T[:3, 3] = [0.08, -0.1, 0.4]
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    board = HandBoardSpec((1, 2, 3, 4), 0.035, ((-0.02, 0.02), (0.02, 0.02), (-0.02, -0.02), (0.02, -0.02)))
    return Calibration(
        CameraIntrinsics(1280, 960, 685.6, 685.7, 639.5, 479.5),
        T,
        MarkerSpec("DICT_4X4_50", 0, 0.05, board),
        np.eye(4),
        {"seed": 0},
    )


def test_round_trip(tmp_path):
    """save → load gives back every value."""
    cal = _cal()
    save_calibration(tmp_path / "c.json", cal)
    back = load_calibration(tmp_path / "c.json")
    assert back.camera == cal.camera and back.markers == cal.markers
    np.testing.assert_array_equal(back.T_body_camera, cal.T_body_camera)
    np.testing.assert_array_equal(back.T_hand_board, cal.T_hand_board)


def _set(d, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        d = d[k]
    if value is _DELETE:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


_DELETE = object()
_ROT = [[1, 0, 0, 0], [0, 1, 0.1, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("schema_version", 7, "schema_version"),
        ("schema_version", _DELETE, "schema_version"),
        ("camera.fx", _DELETE, "camera.fx"),
        ("camera.fx", "685", "camera.fx"),
        ("camera.fy", -1.0, "camera.fy"),
        ("camera.cx", float("nan"), "camera.cx"),
        ("camera.width", 12.5, "camera.width"),
        ("camera.distortion", [0, 0, 0], "camera.distortion"),
        ("T_body_camera", [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "T_body_camera"),
        ("T_body_camera", _ROT, "orthonormal"),
        ("T_hand_board", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]], "T_hand_board"),
        ("T_hand_board", _DELETE, "T_hand_board"),
        ("markers.dictionary", 4, "markers.dictionary"),
        ("markers.desk_marker_size", 0, "markers.desk_marker_size"),
        ("markers.hand_board.ids", [1, 1, 2, 3], "duplicates"),
        ("markers.hand_board.centers", [[0, 0]], "markers.hand_board.centers"),
        ("markers.hand_board.marker_size", None, "markers.hand_board.marker_size"),
        ("camera.cx", -5000.0, "camera.cx"),
        ("camera.cy", 1e6, "camera.cy"),
        ("markers.desk_marker_id", 3, "markers.desk_marker_id"),
        ("markers.desk_marker_id", -1, "markers.desk_marker_id"),
        ("markers.hand_board.ids", [1, 2, -3, 4], "markers.hand_board.ids"),
    ],
)
def test_broken_field_is_named(tmp_path, path, value, message):
    """Each broken field raises CalibrationError whose message names that field (or the defect)."""
    d = copy.deepcopy(calibration_to_dict(_cal()))
    _set(d, path, value)
    (tmp_path / "c.json").write_text(json.dumps(d))
    with pytest.raises(CalibrationError, match=message.replace(".", r"\.")):
        load_calibration(tmp_path / "c.json")


def test_corrupt_json_and_missing_file(tmp_path):
    """Corrupt JSON and a missing file are CalibrationErrors, not JSON/OS errors."""
    (tmp_path / "c.json").write_text('{"schema_version": 1,')
    with pytest.raises(CalibrationError, match="not valid JSON"):
        load_calibration(tmp_path / "c.json")
    with pytest.raises(CalibrationError, match="cannot read"):
        load_calibration(tmp_path / "missing.json")


def test_a_file_that_is_not_utf8_is_a_calibration_error(tmp_path):
    (tmp_path / "c.json").write_bytes(b'{"schema_version": 1, "info": "\xff\xfe"}')
    with pytest.raises(CalibrationError, match="not UTF-8"):
        load_calibration(tmp_path / "c.json")
