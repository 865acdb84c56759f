"""The SE(3)/SO(3) helpers of calibration.transforms: their algebra, and agreement with OpenCV and MuJoCo."""

import cv2
import mujoco
import numpy as np
import pytest

from calibration.transforms import (
    invert,
    look_at_rotation,
    make_transform,
    quaternion_wxyz,
    rotation_about,
    rotation_angle,
    rotation_between,
    rotation_from_vector,
    rotation_vector,
    rvec_tvec,
    transform_from_rvec,
)

RNG = np.random.default_rng(0)
VECTORS = [v / np.linalg.norm(v) * s for v, s in zip(RNG.normal(size=(4, 3)), (1e-9, 0.1, 1.0, 3.0), strict=True)] + [
    np.array([0.0, 0.0, np.pi - 1e-6])
]


@pytest.mark.parametrize("w", VECTORS)
def test_rotation_vector_matches_opencv_rodrigues(w):
    """exp of a rotation vector (angle < π) equals OpenCV's Rodrigues (1e-12); log gives the vector back (1e-6)."""
    R = rotation_from_vector(w)
    np.testing.assert_allclose(R, cv2.Rodrigues(w)[0], atol=1e-12)
    np.testing.assert_allclose(rotation_vector(R), w, atol=1e-6)


def test_rvec_tvec_round_trip():
    """transform_from_rvec(rvec_tvec(T)) == T for a random rigid transform, with OpenCV's (3, 1) shapes."""
    T = make_transform(rotation_from_vector(RNG.normal(size=3)), RNG.normal(size=3))
    rvec, tvec = rvec_tvec(T)
    assert rvec.shape == tvec.shape == (3, 1)
    np.testing.assert_allclose(transform_from_rvec(rvec, tvec), T, atol=1e-12)
    np.testing.assert_allclose(invert(T) @ T, np.eye(4), atol=1e-12)


def test_rotation_about_is_right_handed():
    """A quarter turn about z takes x to y, about x takes y to z, about y takes z to x; an angle of a gives a."""
    x, y, z = np.eye(3)
    np.testing.assert_allclose(rotation_about("z", np.pi / 2) @ x, y, atol=1e-15)
    np.testing.assert_allclose(rotation_about("x", np.pi / 2) @ y, z, atol=1e-15)
    np.testing.assert_allclose(rotation_about(1, np.pi / 2) @ z, x, atol=1e-15)
    assert rotation_angle(rotation_about("y", 0.3)) == pytest.approx(0.3)
    with pytest.raises(ValueError, match="axis"):
        rotation_about("w", 0.1)


@pytest.mark.parametrize(
    "a,b", [((0, 0, 1), (0.1, -0.2, 0.9)), ((1, 0, 0), (1, 0, 0)), ((0, 0, 1), (0, 0, -1)), ((1, 2, 3), (-3, 1, 0))]
)
def test_rotation_between_takes_a_to_b_by_the_smallest_angle(a, b):
    """R a ∥ b, and the angle of R is the angle between a and b (antiparallel: π)."""
    a, b = np.array(a, float), np.array(b, float)
    R = rotation_between(a, b)
    np.testing.assert_allclose(R @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-12)
    angle = np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))
    assert rotation_angle(R) == pytest.approx(angle, abs=1e-7)


def test_quaternion_matches_mujoco():
    """quaternion_wxyz equals mju_mat2Quat (sign included) for random rotations and a look-at camera."""
    Rs = [rotation_from_vector(RNG.normal(size=3)) for _ in range(20)]
    Rs.append(look_at_rotation(np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.0, -0.3])))
    for R in Rs:
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, R.reshape(9))
        np.testing.assert_allclose(quaternion_wxyz(R), q, atol=1e-15)


def test_look_at_rotation_points_camera_minus_z_at_target():
    """The camera's −z axis points from the position to the target; its x axis is horizontal."""
    p, t = np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.0, -0.3])
    R = look_at_rotation(p, t)
    np.testing.assert_allclose(-R[:, 2], (t - p) / np.linalg.norm(t - p), atol=1e-15)
    assert abs(R[2, 0]) < 1e-15 and np.linalg.det(R) == pytest.approx(1.0)
