"""Pose solving and planar-flip rejection of stamp_task.vision on synthetic projections."""

import cv2
import numpy as np
import pytest

from calibration.files import CameraIntrinsics, HandBoardSpec
from calibration.transforms import make_transform, rotation_angle, rotation_from_vector, rvec_tvec, transform_errors
from stamp_task.vision import FlipPolicy, select_planar_solution, solve_planar_pose

CAM = CameraIntrinsics(640, 480, 554.0, 554.0, 319.5, 239.5)
BOARD = HandBoardSpec((1, 2, 3, 4), 0.035, ((-0.0205, 0.0205), (0.0205, 0.0205), (-0.0205, -0.0205), (0.0205, -0.0205)))


def _project(T, pts):
    rvec, tvec = rvec_tvec(T)
    uv, _ = cv2.projectPoints(pts, rvec, tvec, CAM.matrix, CAM.dist)
    return uv.reshape(-1, 2)


def _rot(rx, ry):
    return rotation_from_vector(np.array([rx, ry, 0.0]))


@pytest.mark.parametrize("tilt", [(0.3, -0.2), (-0.5, 0.4), (0.1, 0.7)])
def test_board_pose_recovered_from_projected_corners(tilt):
    """Projecting the board's known 3D corners with a known camera and solving recovers the pose (< 0.1 mm, 0.01°)."""
    T_true = make_transform(_rot(*tilt), [0.05, -0.03, 0.5])
    obj = np.vstack([BOARD.object_corners(i) for i in BOARD.ids])
    T, err, _, reason = solve_planar_pose(obj, _project(T_true, obj), CAM)
    assert T is not None, reason
    dp, dr = transform_errors(T, T_true)
    assert dp < 1e-4 and np.rad2deg(dr) < 0.01 and err < 0.01


def test_flip_rejected_on_ambiguous_single_marker():
    """A small, far, nearly fronto-parallel marker with pixel noise is ambiguous: without a prior it is rejected;
    with a prior the solution near the prior is chosen, never the flipped one."""
    rng = np.random.default_rng(3)
    h = 0.01
    obj = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0.0]])
    T_true = make_transform(_rot(0.25, 0.0), [0.0, 0.0, 1.2])
    found_ambiguous, resolved = False, 0
    for _ in range(30):
        img = _project(T_true, obj) + rng.normal(0, 0.3, (4, 2))
        T, _, ratio, reason = solve_planar_pose(obj, img, CAM, square=True)
        if ratio < FlipPolicy().min_error_ratio:
            found_ambiguous = True
            assert T is None and "ambiguous" in reason
            T2, *_ = solve_planar_pose(obj, img, CAM, square=True, T_prior=T_true)
            if T2 is not None:
                resolved += 1
                assert np.rad2deg(rotation_angle(T2[:3, :3].T @ T_true[:3, :3])) < 20.0
    assert found_ambiguous and resolved > 0


def test_select_planar_solution_prefers_prior_when_ambiguous():
    """With equal reprojection errors the solution within max_prior_deg of the prior wins; none close → rejected."""
    A = make_transform(_rot(0.3, 0.0), [0, 0, 1])
    B = make_transform(_rot(-0.3, 0.0), [0, 0, 1])
    policy = FlipPolicy()
    assert select_planar_solution([A, B], [0.2, 0.21], B, policy)[0] == 1
    assert select_planar_solution([A, B], [0.2, 0.21], None, policy)[0] is None
    far = make_transform(_rot(0.0, 1.5), [0, 0, 1])
    assert select_planar_solution([A, B], [0.2, 0.21], far, policy)[0] is None
    assert select_planar_solution([A, B], [0.1, 0.9], None, policy)[0] == 0


def test_too_few_points_is_not_an_exception():
    """Fewer than 4 points give a reason, not an OpenCV exception."""
    T, _, _, reason = solve_planar_pose(np.zeros((3, 3)), np.zeros((3, 2)), CAM)
    assert T is None and "4" in reason


def test_unambiguous_solution_is_vetoed_only_by_a_clear_contradiction():
    """An unambiguous best pose is kept when it is 30° from the prior, and rejected when it is more than
    veto_prior_deg (45°) from the prior while the other solution fits the prior (a temporal flip)."""
    policy = FlipPolicy()
    prior = make_transform(np.eye(3), [0, 0, 1])
    best_30 = make_transform(_rot(np.deg2rad(30), 0.0), [0, 0, 1])
    best_60 = make_transform(_rot(np.deg2rad(60), 0.0), [0, 0, 1])
    other_fits = make_transform(_rot(np.deg2rad(5), 0.0), [0, 0, 1])
    assert select_planar_solution([best_30, other_fits], [0.1, 0.9], prior, policy)[0] == 0
    idx, _, reason = select_planar_solution([best_60, other_fits], [0.1, 0.9], prior, policy)
    assert idx is None and "prior" in reason


def _grid_board_image(side: int) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """A gray image with the hand board's markers drawn on the pixel grid (`side` px each) and their true outer
    corners [px] in OpenCV's convention (integer coordinates at pixel centres: a marker covering pixels x0..x1 has
    its edges at x0 − 0.5 and x1 + 0.5)."""
    dic = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    img = np.full((CAM.height, CAM.width), 255, np.uint8)
    true = {}
    for i, (col, row) in zip(BOARD.ids, ((0, 0), (1, 0), (0, 1), (1, 1)), strict=True):
        x0, y0 = 200 + col * (side + 20), 120 + row * (side + 20)
        img[y0 : y0 + side, x0 : x0 + side] = cv2.aruco.generateImageMarker(dic, i, side)
        a, b = x0 - 0.5, x0 + side - 0.5
        c, d = y0 - 0.5, y0 + side - 0.5
        true[i] = np.array([[a, c], [b, c], [b, d], [a, d]])
    return img, true


@pytest.mark.parametrize("side", [60, 96])
def test_detected_corners_use_the_opencv_pixel_convention(side):
    """Markers drawn exactly on the pixel grid are detected at their true corners (< 0.1 px), in the convention
    of the calibrated camera; AprilTag's raw corners sit half a pixel right and below."""
    from calibration.files import Calibration, MarkerSpec
    from stamp_task.vision import APRILTAG_PIXEL_SHIFT, MarkerTracker

    tracker = MarkerTracker(Calibration(CAM, np.eye(4), MarkerSpec("DICT_4X4_50", 0, 0.05, BOARD), np.eye(4)))
    img, true = _grid_board_image(side)
    corners = tracker.detect(img)
    assert set(BOARD.ids) <= corners.keys()
    for i in BOARD.ids:
        np.testing.assert_allclose(corners[i], true[i], atol=0.1)
    p = cv2.aruco.DetectorParameters()
    p.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_APRILTAG
    raw, ids, _ = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), p).detectMarkers(
        img
    )
    for c, i in zip(raw, ids.ravel(), strict=True):
        np.testing.assert_allclose(c.reshape(4, 2) + APRILTAG_PIXEL_SHIFT, true[int(i)], atol=0.1)
