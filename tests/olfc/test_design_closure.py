import numpy as np
from scipy.optimize import linprog

from olfc.geometric import GeometricModel
from olfc.protocol import START_RANGE_DEG, THETA_0_DEG, draw_starts


def _closed(J: np.ndarray) -> bool:
    """Antagonistic closure: rank 5 and some all-positive tension vector gives zero joint torque."""
    res = linprog(np.zeros(10), A_eq=J.T, b_eq=np.zeros(5), bounds=[(1, None)] * 10)
    return res.status == 0 and np.linalg.matrix_rank(J) == 5


def test_muscles_close_the_joints_around_the_working_range():
    """At θ_0 and in ≥ 90 % of the start box, no joint motion can slacken every muscle at once.

    Without closure the arm can drift with all wires slack and length control loses a joint (a
    design without closure at S-y leaves S-y uncontrollable at θ_0).
    """
    geo = GeometricModel()
    assert _closed(geo.jacobian(np.deg2rad(THETA_0_DEG)))
    starts = draw_starts(np.random.default_rng(0), 100, START_RANGE_DEG)
    assert np.mean([_closed(geo.jacobian(q)) for q in starts]) >= 0.9


def _closed_any(J: np.ndarray) -> bool:
    """Closure for any size: full column rank and an all-positive tension vector with zero joint torque."""
    m, n = J.shape
    res = linprog(np.zeros(m), A_eq=J.T, b_eq=np.zeros(n), bounds=[(1, None)] * m)
    return res.status == 0 and np.linalg.matrix_rank(J) == n


def test_the_planar_arm_closes_both_joints_over_its_whole_range():
    """The second design's six muscles close both joints on a 7 × 7 grid spanning the joint limits."""
    geo = GeometricModel("planar_arm")
    lim = geo.design.joint_limits
    grid = np.array(np.meshgrid(*[np.linspace(lo, hi, 7) for lo, hi in lim])).reshape(2, -1).T
    assert all(_closed_any(geo.jacobian(q)) for q in grid)
