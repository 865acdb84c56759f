import mujoco
import numpy as np

from olfc.design import DESIGN_MJCF, get_design
from olfc.geometric import GeometricModel, muscle_routes

JOINT_LIMITS_DEG = get_design().joint_limits_deg


def _random_postures(rng, n):
    lim = np.deg2rad(JOINT_LIMITS_DEG)
    return rng.uniform(lim[:, 0], lim[:, 1], size=(n, 5))


def test_jacobian_matches_finite_differences(rng):
    """∂h_geo/∂θ from Pinocchio frame Jacobians equals central finite differences."""
    geo = GeometricModel()
    eps = 1e-6
    for q in _random_postures(rng, 10):
        J = geo.jacobian(q)
        fd = np.stack([(geo.lengths(q + eps * e) - geo.lengths(q - eps * e)) / (2 * eps) for e in np.eye(5)], axis=1)
        np.testing.assert_allclose(J, fd, atol=1e-7)


def test_batched_lengths_equal_single(rng):
    """lengths((N,5)) row i equals lengths(θ_i); shapes (N,10) and (10,)."""
    geo = GeometricModel()
    q = _random_postures(rng, 7)
    batch = geo.lengths(q)
    assert batch.shape == (7, 10)
    for i in range(7):
        np.testing.assert_allclose(batch[i], geo.lengths(q[i]))
    assert geo.jacobian(q).shape == (7, 10, 5)


def test_straight_muscles_match_mujoco_design(rng):
    """For muscles without wrap geoms, h_geo equals MuJoCo's tendon length on the design model."""
    geo = GeometricModel()
    model = mujoco.MjModel.from_xml_path(str(DESIGN_MJCF))
    data = mujoco.MjData(model)
    straight = [
        i
        for i, (name, route) in enumerate(muscle_routes().items())
        if model.tendon_num[model.tendon(name).id] == len(route)
    ]
    assert len(straight) >= 5
    for q in _random_postures(rng, 5):
        data.qpos[:] = q
        mujoco.mj_fwdPosition(model, data)
        np.testing.assert_allclose(geo.lengths(q)[straight], data.ten_length[straight], atol=1e-9)


def test_zero_offset_maps_zero_posture(arm, geo):
    """motor_lengths(0) equals the body's zero-posture lengths after the offset calibration."""
    np.testing.assert_allclose(geo.motor_lengths(np.zeros(5)), arm.zero_posture_lengths(), atol=1e-12)


def test_vectorised_kinematics_match_pinocchio(rng):
    """The batched NumPy lengths and Jacobian equal Pinocchio's per-posture results."""
    geo = GeometricModel()
    q = _random_postures(rng, 40)
    np.testing.assert_allclose(geo.lengths(q), np.array([geo.lengths_pinocchio(x) for x in q]), atol=1e-12)
    np.testing.assert_allclose(geo.jacobian(q), geo.jacobian_pinocchio(q), atol=1e-12)


def test_fused_lengths_and_jacobian_equal_the_separate_ones(rng, geo):
    """motor_lengths_and_jacobian (one pass, batched) equals motor_lengths and jacobian, offset included, for 1 and
    3 postures."""
    q = _random_postures(rng, 3)
    lengths, jac = geo.motor_lengths_and_jacobian(q)
    assert lengths.shape == (3, 10) and jac.shape == (3, 10, 5)
    np.testing.assert_allclose(lengths, np.array([geo.motor_lengths(x) for x in q]), atol=1e-12)
    np.testing.assert_allclose(jac, np.array([geo.jacobian_pinocchio(x) for x in q]), atol=1e-12)
    one_l, one_j = geo.motor_lengths_and_jacobian(q[0])
    np.testing.assert_allclose(one_l[0], geo.motor_lengths(q[0]), atol=1e-12)
    np.testing.assert_allclose(one_j[0], geo.jacobian(q[0]), atol=1e-12)
