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
