"""OLFC with a Type A network: Δl = h_A(θ_cur, θ_ref)."""

from __future__ import annotations

import numpy as np

from olfc.body import BodyState
from olfc.control.base import FeedbackController
from olfc.networks.transition import TypeANetwork

__all__ = ["TypeAController"]


class TypeAController(FeedbackController):
    name = "TypeA"

    def __init__(self, network: TypeANetwork) -> None:
        self.network = network
        self.design = network.design

    def delta_length(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        return self.network.delta_length(self.current_theta(state), np.asarray(theta_ref, float))
