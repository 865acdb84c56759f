"""FK/IK of the design arm (stamp_task.kinematics)."""

import numpy as np
import pytest

from stamp_task.kinematics import ArmKinematics, IKConfig


@pytest.fixture(scope="module")
def kin():
    return ArmKinematics()


def test_pose_error_jacobian_matches_finite_differences(kin):
    """∂e/∂q of the 6D pose error equals central finite differences (1e-6 rad) to 1e-5."""
    rng = np.random.default_rng(0)
    q = np.deg2rad([30, -30, 30, -60, 30])
    T_target = kin.fk(q + rng.normal(0, 0.1, 5))
    J = kin.pose_error_jacobian(q, T_target)
    eps = 1e-6
    J_fd = np.column_stack(
        [
            (kin.pose_error(q + eps * np.eye(5)[i], T_target) - kin.pose_error(q - eps * np.eye(5)[i], T_target))
            / (2 * eps)
            for i in range(5)
        ]
    )
    np.testing.assert_allclose(J, J_fd, atol=1e-5)


def test_ik_reaches_reachable_target(kin):
    """From a guess 10° off on every joint, IK reaches the pose of a known posture and recovers it (< 0.01°)."""
    q_true = np.deg2rad([25, -35, 20, -70, 15])
    res = kin.ik(kin.fk(q_true), q_true + np.deg2rad(10.0))
    assert res.success and res.position_error < 1e-6
    assert np.rad2deg(np.abs(res.q - q_true)).max() < 0.01


def test_ik_reports_failure_for_unreachable_target(kin):
    """A target 2 m away cannot be reached: success is False, q stays finite and within the limits."""
    T = np.eye(4)
    T[:3, 3] = [2.0, 0.0, 0.0]
    res = kin.ik(T, np.zeros(5), IKConfig(max_iterations=100))
    assert not res.success and res.position_error > 1.0
    assert np.isfinite(res.q).all() and (res.q >= kin.lower - 1e-12).all() and (res.q <= kin.upper + 1e-12).all()
