"""Robot-world / hand-eye calibration on synthetic postures: exact data give back both transforms, and a
kinematic parameter of the hand-pose model is recovered together with them."""

import cv2
import numpy as np
import pytest

from calibration.files import CalibrationError, CameraIntrinsics
from calibration.hand_eye import BoardCorners, HandPoseModel, calibrate_hand_eye
from calibration.transforms import invert, make_transform, rvec_tvec, transform_errors

CAMERA = CameraIntrinsics(640, 480, 554.0, 554.0, 319.5, 239.5)
T_BODY_CAMERA = make_transform(cv2.Rodrigues(np.array([2.0, 0.1, 0.2]))[0], [0.08, -0.1, 0.4])
T_HAND_BOARD = make_transform(cv2.Rodrigues(np.array([0.1, -0.2, 0.3]))[0], [0.01, 0.02, 0.03])
BOARD = np.array([[x, y, 0.0] for x in (-0.03, -0.01, 0.01, 0.03) for y in (-0.03, 0.03)])


def _postures(rng, n):
    """Board poses in front of the camera and the hand poses that put the board there."""
    out = []
    for _ in range(n):
        R = cv2.Rodrigues(rng.normal(0, 0.4, 3))[0]
        T_camera_board = make_transform(R, [rng.normal(0, 0.08), rng.normal(0, 0.06), rng.uniform(0.4, 0.6)])
        out.append((T_BODY_CAMERA @ T_camera_board @ invert(T_HAND_BOARD), T_camera_board))
    return out


def _corners(T_camera_board, noise_px, rng):
    rvec, tvec = rvec_tvec(T_camera_board)
    p, _ = cv2.projectPoints(BOARD, rvec, tvec, CAMERA.matrix, CAMERA.dist)
    return BoardCorners(BOARD, p.reshape(-1, 2) + rng.normal(0, noise_px, (len(BOARD), 2)))


def test_exact_postures_give_back_both_transforms():
    """Noise-free hand and board poses: T_body_camera and T_hand_board to 1e-9 m / 1e-6 rad, 0 px residual."""
    rng = np.random.default_rng(0)
    hands, boards = zip(*_postures(rng, 8), strict=True)
    res = calibrate_hand_eye(list(hands), list(boards), [_corners(B, 0.0, rng) for B in boards], CAMERA)
    for est, true in ((res.T_body_camera, T_BODY_CAMERA), (res.T_hand_board, T_HAND_BOARD)):
        dp, dr = transform_errors(est, true)
        assert dp < 1e-9 and dr < 1e-6
    assert res.rms_px < 1e-6 and res.n_postures == 8


def test_kinematic_parameter_recovered_with_the_transforms():
    """Hand poses from a model with an unknown 6 mm offset along a rotating axis (an upper-arm length error):
    the refinement recovers it (0.5 mm) and the camera pose (0.5 mm, 0.05 deg) from 0.1 px corner noise,
    while the nominal model alone leaves the camera pose further off."""
    rng = np.random.default_rng(1)
    true_offset = 0.006
    postures = _postures(rng, 20)
    # Each true hand pose = A_i · shift(true) · B_i with a random "upper-arm" frame A_i.
    splits = []
    for H, _ in postures:
        A = make_transform(cv2.Rodrigues(rng.normal(0, 0.8, 3))[0], [0.0, 0.0, 0.0])
        shift = np.eye(4)
        shift[2, 3] = true_offset
        splits.append((A, invert(A @ shift) @ H))

    def poses(p):
        shift = np.eye(4)
        shift[2, 3] = p[0]
        return [A @ shift @ B for A, B in splits]

    boards = [B for _, B in postures]
    corners = [_corners(B, 0.1, rng) for B in boards]
    nominal = poses([0.0])
    res = calibrate_hand_eye(nominal, boards, corners, CAMERA, hand_model=HandPoseModel(1, poses))
    assert abs(res.kinematic_params[0] - true_offset) < 5e-4
    dp, dr = transform_errors(res.T_body_camera, T_BODY_CAMERA)
    assert dp < 5e-4 and np.rad2deg(dr) < 0.05
    plain = calibrate_hand_eye(nominal, boards, corners, CAMERA)
    assert transform_errors(plain.T_body_camera, T_BODY_CAMERA)[0] > 2 * dp


def test_counts_and_minimum_checked():
    """Mismatched lists and fewer than 3 postures are CalibrationErrors."""
    rng = np.random.default_rng(2)
    hands, boards = zip(*_postures(rng, 3), strict=True)
    corners = [_corners(B, 0.0, rng) for B in boards]
    with pytest.raises(CalibrationError, match="counts differ"):
        calibrate_hand_eye(list(hands), list(boards[:2]), corners, CAMERA)
    with pytest.raises(CalibrationError, match="at least 3"):
        calibrate_hand_eye(list(hands[:2]), list(boards[:2]), corners[:2], CAMERA)
