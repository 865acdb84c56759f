"""Basic feedback control (BFC), the paper's baseline, and its geometric variant.

BFC:        Δl = h(θ_ref, f_cur) − h(θ_cur, f_cur)       (JMM h, eq. 1 of the paper)
geometric:  Δl = h_geo(θ_ref) − h_geo(θ_cur)
Both are antisymmetric in (θ_ref, θ_cur) at fixed tension, so neither can represent hysteresis.
"""

from __future__ import annotations

import numpy as np

from olfc.body import BodyState
from olfc.control.base import FeedbackController
from olfc.geometric import GeometricModel
from olfc.networks.jmm import JointMuscleMap

__all__ = ["BasicFeedback", "GeometricFeedback"]


class BasicFeedback(FeedbackController):
    """BFC with a joint-muscle mapping h(θ, f)."""

    name = "BFC"

    def __init__(self, jmm: JointMuscleMap) -> None:
        self.jmm = jmm
        self.design = jmm.design

    def delta_length(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        theta = self.current_theta(state)
        both = self.jmm.lengths(np.stack([theta_ref, theta]), np.stack([state.tension, state.tension]))
        return both[0] - both[1]


class GeometricFeedback(FeedbackController):
    """BFC with the geometric model instead of the JMM."""

    name = "BFC-geometric"

    def __init__(self, geo: GeometricModel) -> None:
        self.geo = geo
        self.design = geo.design

    def delta_length(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        theta = self.current_theta(state)
        both = self.geo.lengths(np.stack([theta_ref, theta]))
        return both[0] - both[1]
