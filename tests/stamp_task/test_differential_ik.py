"""pink's differential IK iterated to a fixed point (stamp_task.differential_ik), and StampIK on it."""

import numpy as np
import pinocchio as pin
import pytest

from stamp_task.differential_ik import DifferentialIK, DifferentialIKError
from stamp_task.kinematics import ArmKinematics
from stamp_task.scene import SceneConfig
from stamp_task.targets import StampIK


@pytest.fixture(scope="module")
def kin():
    return ArmKinematics()


def test_target_beyond_a_limit_ends_on_the_limit_not_past_it(kin):
    """A hand pose that needs the elbow 20° past its upper limit: θ ends within the limits with the elbow at the
    limit (to 0.01°) — the constrained optimum, not a clipped step."""
    q = np.deg2rad([30.0, -30.0, 30.0, 25.0, 30.0])  # elbow 20° above its +5° limit
    ik = DifferentialIK(kin.model, "hand", 1.0, 1.0, max_iterations=500)
    fixed = ik.solve(np.deg2rad([30.0, -30.0, 30.0, -60.0, 30.0]), pin.SE3(kin.fk(q)))
    assert fixed.converged
    assert np.all(fixed.q >= kin.lower) and np.all(fixed.q <= kin.upper)
    assert np.rad2deg(kin.upper[3] - fixed.q[3]) < 0.01


def test_retargeting_function_is_called_with_the_current_pose(kin):
    """With a target function returning the current pose, the first step is zero: converged in one iteration."""
    ik = DifferentialIK(kin.model, "hand", 1.0, 1.0)
    q0 = np.deg2rad([30.0, -30.0, 30.0, -60.0, 30.0])
    fixed = ik.solve(q0, lambda T: T)
    assert fixed.converged and fixed.iterations == 1
    np.testing.assert_allclose(fixed.q, q0, atol=1e-12)


def test_bad_settings_are_clear_errors(kin):
    """An unknown frame or a limit gain outside (0, 1] is a DifferentialIKError naming the value."""
    with pytest.raises(DifferentialIKError, match="no frame 'wrist'"):
        DifferentialIK(kin.model, "wrist", 1.0, 1.0)
    with pytest.raises(DifferentialIKError, match="limit_gain"):
        DifferentialIK(kin.model, "hand", 1.0, 1.0, limit_gain=1.5)


def test_stamp_ik_tilted_axis_and_repeatable_restarts(kin):
    """A tilt of (3°, −2°) is met (axis within 0.1° of axis_for(tilt), face within 0.1 mm); from the hanging arm,
    which needs the seeded restarts, two solves give the same θ."""
    ik = StampIK(SceneConfig().stamp_face_center_hand, kin)
    x = np.array([0.25, 0.02, -0.27])
    tilt = (np.deg2rad(3.0), np.deg2rad(-2.0))
    r = ik.solve(x, np.deg2rad([50.0, -5.0, -25.0, -120.0, 30.0]), tilt)
    p, a = ik.face_pose(r.theta)
    assert np.linalg.norm(p - x) < 1e-4 and np.rad2deg(np.arccos(a @ ik.axis_for(tilt))) < 0.1
    r1, r2 = ik.solve(x, np.zeros(5)), ik.solve(x, np.zeros(5))
    np.testing.assert_array_equal(r1.theta, r2.theta)
