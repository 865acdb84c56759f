"""The feedback-controller base: one question, `delta_length(state, theta_ref)`.

Every subclass's `delta_length` checks θ_ref before it runs (`check_theta_ref`): a (5,) finite
vector [rad] inside the controller's `joint_limits` [rad], (5, 2); anything else raises
`InvalidTargetError` naming the joint, the value and the limits.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod

import numpy as np

from olfc.body import JOINT_LIMITS_DEG, JOINT_NAMES, BodyState
from olfc.errors import InvalidInputError, InvalidTargetError, OlfcError

__all__ = ["FeedbackController", "check_theta_ref"]

_LIMIT_TOLERANCE_RAD = 1e-6  # rounding of limits converted between deg and rad


def check_theta_ref(theta_ref, joint_limits: np.ndarray | None = None, name: str = "theta_ref") -> np.ndarray:
    """θ_ref [rad] as a float (5,) array; `InvalidTargetError` for a wrong type or shape, NaN/inf or a
    joint outside `joint_limits` [rad], (5, 2) (default: the design limits `JOINT_LIMITS_DEG`)."""
    try:
        theta = np.array(theta_ref, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidTargetError(f"{name} must be 5 joint angles in rad, got {theta_ref!r}") from exc
    if theta.shape != (len(JOINT_NAMES),):
        raise InvalidTargetError(f"{name} must have shape (5,) [rad] ({', '.join(JOINT_NAMES)}), got {theta.shape}")
    bad = ~np.isfinite(theta)
    if bad.any():
        raise InvalidTargetError(f"{name} is NaN/inf for joints {[JOINT_NAMES[i] for i in np.flatnonzero(bad)]}")
    limits = np.deg2rad(JOINT_LIMITS_DEG) if joint_limits is None else np.asarray(joint_limits, dtype=float)
    for j, joint in enumerate(JOINT_NAMES):
        lo, hi = limits[j]
        if not lo - _LIMIT_TOLERANCE_RAD <= theta[j] <= hi + _LIMIT_TOLERANCE_RAD:
            raise InvalidTargetError(
                f"{name} {joint} = {np.rad2deg(theta[j]):.1f} deg is outside the joint limits "
                f"[{np.rad2deg(lo):.1f}, {np.rad2deg(hi):.1f}] deg"
            )
    return theta


class FeedbackController(ABC):
    """Maps the current state and a target posture θ_ref [rad], (5,), to a length change Δl [m], (10,).

    The protocol owns the loop l_ref ← l_ref + Δl and the safety guard; a controller never steps
    the body itself.

    Attributes:
        joint_limits: limits θ_ref is checked against [rad], (5, 2) (default: the design's).
    """

    name: str = "controller"
    joint_limits: np.ndarray = np.deg2rad(JOINT_LIMITS_DEG)

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        method = cls.__dict__.get("delta_length")
        if method is None or getattr(method, "__isabstractmethod__", False) or hasattr(method, "_checks_target"):
            return

        @functools.wraps(method)
        def checked(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
            return method(self, state, check_theta_ref(theta_ref, self.joint_limits))

        checked._checks_target = True
        cls.delta_length = checked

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
        try:
            theta = np.asarray(state.theta, dtype=float)
        except (TypeError, ValueError):
            theta = np.full(1, np.nan)
        if theta.shape != (len(JOINT_NAMES),) or not np.all(np.isfinite(theta)):
            raise InvalidInputError(f"θ_cur (state.theta) must be 5 finite angles [rad], got {state.theta!r}")
        return state.theta

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
