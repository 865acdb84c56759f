"""A small fake body that implements the body protocol exactly (for protocol and controller tests)."""

import numpy as np

from olfc.body import BodyState
from olfc.design import get_design

_DESIGN = get_design()
JOINT_NAMES, MUSCLE_NAMES, JOINT_LIMITS_DEG = _DESIGN.joint_names, _DESIGN.muscle_names, _DESIGN.joint_limits_deg


class LinearFakeBody:
    """Muscle paths l = l0 + J θ; at rest θ solves J θ = l_ref − l0 in least squares; 30 N everywhere."""

    joint_names = JOINT_NAMES
    muscle_names = MUSCLE_NAMES

    def __init__(self, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        self.J = rng.normal(0, 0.03, (10, 5))
        self.l0 = np.full(10, 0.3)
        self.length_ref = self.l0.copy()
        self.theta = np.zeros(5)
        self.commands = 0
        self.time = 0.0

    joint_limits = property(lambda self: np.deg2rad(JOINT_LIMITS_DEG))
    length_range = property(lambda self: np.tile([0.0, 1.0], (10, 1)))
    tension_limit = property(lambda self: np.full(10, 800.0))

    def lengths(self, theta):
        return self.l0 + np.asarray(theta) @ self.J.T

    def state(self) -> BodyState:
        return BodyState(
            self.theta.copy(),
            self.length_ref.copy(),
            np.full(10, 30.0),
            self.length_ref.copy(),
            self.time,
            np.zeros(10, bool),
        )

    def command(self, length_ref, duration=3.0, settle=True) -> BodyState:
        self.commands += 1
        self.time += duration
        self.length_ref = np.asarray(length_ref, float).copy()
        self.theta = np.linalg.lstsq(self.J, self.length_ref - self.l0, rcond=None)[0]
        return self.state()

    def zero_posture_lengths(self):
        return self.l0.copy()
