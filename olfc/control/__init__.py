"""Feedback controllers: each answers `delta_length(state, theta_ref) -> Δl` [m], (10,)."""

from olfc.control.base import FeedbackController
from olfc.control.basic import BasicFeedback, GeometricFeedback
from olfc.control.safety import GuardedOutcome, SafetyGuard, UnsafeCommandError

__all__ = [
    "BasicFeedback",
    "FeedbackController",
    "GeometricFeedback",
    "GuardedOutcome",
    "SafetyGuard",
    "UnsafeCommandError",
]
