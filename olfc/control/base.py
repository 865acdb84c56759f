"""The feedback-controller base: one question, `delta_length(state, theta_ref)`.

Every subclass's `delta_length` checks θ_ref before it runs (`check_theta_ref`): a finite vector
[rad], one angle per joint of the controller's design, inside its `joint_limits` [rad], (n_joints, 2);
anything else raises `InvalidTargetError` naming the joint, the value and the limits.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod

import numpy as np

from olfc.body import BodyState
from olfc.design import Design, get_design
from olfc.errors import InvalidInputError, InvalidTargetError, OlfcError

__all__ = ["FeedbackController", "check_theta_ref"]

_LIMIT_TOLERANCE_RAD = 1e-6  # rounding of limits converted between deg and rad


def check_theta_ref(
    theta_ref,
    joint_limits: np.ndarray | None = None,
    name: str = "theta_ref",
    joint_names: tuple[str, ...] | None = None,
) -> np.ndarray:
    """θ_ref [rad] as a float (n_joints,) array; `InvalidTargetError` for a wrong type or shape, NaN/inf or a
    joint outside `joint_limits` [rad], (n_joints, 2) (default: the default design's limits and names).
    `joint_names` name the joints in messages (default: the default design's when the sizes agree)."""
    if joint_limits is None:
        default = get_design()
        limits, joint_names = default.joint_limits, joint_names or default.joint_names
    else:
        limits = np.asarray(joint_limits, dtype=float)
    n = len(limits)
    if joint_names is None or len(joint_names) != n:
        default = get_design()
        joint_names = default.joint_names if default.n_joints == n else tuple(f"joint {j}" for j in range(n))
    try:
        theta = np.array(theta_ref, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidTargetError(f"{name} must be {n} joint angles in rad, got {theta_ref!r}") from exc
    if theta.shape != (n,):
        raise InvalidTargetError(f"{name} must have shape ({n},) [rad] ({', '.join(joint_names)}), got {theta.shape}")
    bad = ~np.isfinite(theta)
    if bad.any():
        raise InvalidTargetError(f"{name} is NaN/inf for joints {[joint_names[i] for i in np.flatnonzero(bad)]}")
    for j, joint in enumerate(joint_names):
        lo, hi = limits[j]
        if not lo - _LIMIT_TOLERANCE_RAD <= theta[j] <= hi + _LIMIT_TOLERANCE_RAD:
            raise InvalidTargetError(
                f"{name} {joint} = {np.rad2deg(theta[j]):.1f} deg is outside the joint limits "
                f"[{np.rad2deg(lo):.1f}, {np.rad2deg(hi):.1f}] deg"
            )
    return theta


class FeedbackController(ABC):
    """Maps the current state and a target posture θ_ref [rad], (n_joints,), to a length change Δl [m],
    (n_muscles,).

    The protocol owns the loop l_ref ← l_ref + Δl and the safety guard; a controller never steps
    the body itself.

    Attributes:
        design: the design the controller's models belong to (None: the default design); subclasses set it
            from their model.
        joint_limits: limits θ_ref is checked against [rad], (n_joints, 2): the design's unless set.
    """

    name: str = "controller"
    design: Design | None = None

    @property
    def joint_limits(self) -> np.ndarray:
        limits = self.__dict__.get("_joint_limits")
        return get_design(self.design).joint_limits if limits is None else limits

    @joint_limits.setter
    def joint_limits(self, value: np.ndarray) -> None:
        self._joint_limits = np.asarray(value, dtype=float)

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        method = cls.__dict__.get("delta_length")
        if method is None or getattr(method, "__isabstractmethod__", False) or hasattr(method, "_checks_target"):
            return

        @functools.wraps(method)
        def checked(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
            names = get_design(self.design).joint_names
            return method(self, state, check_theta_ref(theta_ref, self.joint_limits, joint_names=names))

        checked._checks_target = True
        cls.delta_length = checked

    @abstractmethod
    def delta_length(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        """Δl [m], (n_muscles,)."""

    def reset(self) -> None:  # noqa: B027 - optional hook, most controllers are stateless
        """Called by the protocol at the start of every episode (stateful controllers clear memory)."""

    def current_theta(self, state: BodyState) -> np.ndarray:
        """θ_cur [rad] of a state, one angle per joint of the controller's design; a clear error for a body
        without joint sensors or angles of another form."""
        if state.theta is None:
            raise OlfcError("this controller needs θ_cur: the body has no joint sensors and no θ_est was given")
        try:
            theta = np.asarray(state.theta, dtype=float)
        except (TypeError, ValueError):
            theta = np.full(1, np.nan)
        design = getattr(self, "design", None)
        n_joints = len(design.joint_names) if design is not None else theta.size
        if theta.ndim != 1 or theta.size == 0 or theta.size != n_joints or not np.all(np.isfinite(theta)):
            raise InvalidInputError(
                f"θ_cur (state.theta) must be finite angles [rad], one per joint, got {state.theta!r}"
            )
        return state.theta

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
