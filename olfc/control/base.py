"""The feedback-controller base: one question, `delta_length(state, theta_ref)`."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from olfc.body import BodyState
from olfc.errors import OlfcError

__all__ = ["FeedbackController"]


class FeedbackController(ABC):
    """Maps the current state and a target posture θ_ref [rad], (5,), to a length change Δl [m], (10,).

    The protocol owns the loop l_ref ← l_ref + Δl and the safety guard; a controller never steps
    the body itself.
    """

    name: str = "controller"

    @abstractmethod
    def delta_length(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        """Δl [m], (10,)."""

    def reset(self) -> None:  # noqa: B027 - optional hook, most controllers are stateless
        """Called by the protocol at the start of every episode (stateful controllers clear memory)."""

    @staticmethod
    def current_theta(state: BodyState) -> np.ndarray:
        """θ_cur [rad] of a state; a clear error for a body without joint sensors."""
        if state.theta is None:
            raise OlfcError("this controller needs θ_cur: the body has no joint sensors and no θ_est was given")
        return state.theta

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
