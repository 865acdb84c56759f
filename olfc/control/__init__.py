"""Feedback controllers: each answers `delta_length(state, theta_ref) -> Δl` [m], (n_muscles,)."""

from olfc.control.base import FeedbackController
from olfc.control.basic import BasicFeedback, GeometricFeedback
from olfc.control.safety import GuardedOutcome, SafetyGuard, UnsafeCommandError
from olfc.control.type_a import TypeAController
from olfc.control.type_b import TypeBController

__all__ = [
    "BasicFeedback",
    "FeedbackController",
    "GeometricFeedback",
    "GuardedOutcome",
    "SafetyGuard",
    "TypeAController",
    "TypeBController",
    "UnsafeCommandError",
]
