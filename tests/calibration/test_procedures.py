"""Calibration procedures on synthetic data: hand-board offset and camera pose from known poses."""

import cv2
import numpy as np
import pytest

from calibration.extrinsics import calibrate_camera_pose, calibrate_hand_board
from calibration.files import CalibrationError, CameraIntrinsics
from calibration.intrinsics import CharucoView
from calibration.transforms import invert, make_transform, rotation_from_vector, rvec_tvec, transform_errors


def _random_T(rng, scale=0.3):
    R = rotation_from_vector(rng.normal(0, 0.5, 3))
    return make_transform(R, rng.normal(0, scale, 3))


def test_hand_board_recovered_from_consistent_poses():
    """With exact hand poses and board poses, the offset is recovered (1e-9 m, 1e-6 rad)."""
    rng = np.random.default_rng(0)
    T_hand_board = _random_T(rng, 0.05)
    hands = [_random_T(rng) for _ in range(6)]
    T = calibrate_hand_board(hands, [H @ T_hand_board for H in hands]).T_hand_board
    dp, dr = transform_errors(T, T_hand_board)
    assert dp < 1e-9 and dr < 1e-6


def test_hand_board_needs_three_postures():
    """Fewer than 3 postures is a CalibrationError."""
    with pytest.raises(CalibrationError, match="at least 3"):
        calibrate_hand_board([np.eye(4)] * 2, [np.eye(4)] * 2)


def test_camera_pose_from_board_at_known_pose():
    """Projected board points at a known board pose give back T_body_camera (< 0.01 mm)."""
    cam = CameraIntrinsics(640, 480, 554.0, 554.0, 319.5, 239.5)
    T_body_camera = make_transform(rotation_from_vector(np.array([2.0, 0.1, 0.2])), [0.08, -0.1, 0.4])
    T_camera_board = make_transform(rotation_from_vector(np.array([0.3, -0.2, 0.1])), [-0.1, -0.05, 0.5])
    gx, gy = np.meshgrid(np.arange(1, 8) * 0.04, np.arange(1, 5) * 0.04)
    obj = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    rvec, tvec = rvec_tvec(T_camera_board)
    uv, _ = cv2.projectPoints(obj, rvec, tvec, cam.matrix, cam.dist)
    view = CharucoView(np.arange(len(obj)), uv.reshape(-1, 2), obj)
    res = calibrate_camera_pose([view], [T_body_camera @ T_camera_board], cam)
    assert transform_errors(res.T_body_camera, T_body_camera)[0] < 1e-5
    assert np.allclose(invert(res.T_body_camera) @ T_body_camera, np.eye(4), atol=1e-6)
