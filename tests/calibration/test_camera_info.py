"""ROS camera_info YAML export: every field ROS reads, with K, D, R, P consistent with the intrinsics."""

import numpy as np
import pytest

from calibration.camera_info import camera_info_yaml, write_camera_info
from calibration.files import CalibrationError, CameraIntrinsics

yaml = pytest.importorskip("yaml")


def test_camera_info_fields_and_matrices(tmp_path):
    """The YAML parses; sizes, name, plumb_bob and the 3x3 / 1x5 / 3x3 / 3x4 matrices hold the intrinsics."""
    cam = CameraIntrinsics(1280, 960, 685.7, 686.1, 639.6, 479.4, (0.01, -0.02, 0.001, 0.002, 0.003))
    path = write_camera_info(tmp_path / "head.yaml", cam, "head_camera")
    info = yaml.safe_load(path.read_text())
    assert set(info) == {
        "image_width",
        "image_height",
        "camera_name",
        "camera_matrix",
        "distortion_model",
        "distortion_coefficients",
        "rectification_matrix",
        "projection_matrix",
    }
    assert (info["image_width"], info["image_height"], info["camera_name"]) == (1280, 960, "head_camera")
    assert info["distortion_model"] == "plumb_bob"

    def mat(key):
        m = info[key]
        return np.array(m["data"], float).reshape(m["rows"], m["cols"])

    assert np.array_equal(mat("camera_matrix"), cam.matrix)
    assert np.array_equal(mat("distortion_coefficients").ravel(), cam.dist)
    assert np.array_equal(mat("rectification_matrix"), np.eye(3))
    P = mat("projection_matrix")
    assert P.shape == (3, 4) and np.array_equal(P[:, :3], cam.matrix) and np.array_equal(P[:, 3], np.zeros(3))


def test_camera_name_must_be_plain():
    """A name YAML would misread is a CalibrationError."""
    with pytest.raises(CalibrationError, match="camera name"):
        camera_info_yaml(CameraIntrinsics(640, 480, 500.0, 500.0, 320.0, 240.0), "head: camera")
