"""Inverse kinematics by pink's differential IK iterated to a fixed point, joint limits as QP constraints.

One iteration solves pink's quadratic program at θ: the weighted task step min ½‖W(J Δθ + e)‖² + ½ (μ +
ν‖We‖²)‖Δθ‖² (a Gauss-Newton step with Tikhonov weight μ and Levenberg-Marquardt weight ν, which damps the large
steps that make plain Gauss-Newton cycle when the target is out of reach and vanishes at an exact solution) subject
to θ + Δθ staying within the joint limits (`pink.limits.ConfigurationLimit`: each step covers at most `limit_gain`
of the distance to a limit), then θ ← integrate(θ, Δθ). It stops when ‖Δθ‖ < `step_tol` [rad] (converged) or after
`max_iterations`. θ stays within the limits by construction, and a target that needs a joint beyond its limit ends
at the constrained optimum on that limit instead of being clipped there. The QP is solved by `qpsolvers` (`solver`,
default DAQP).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pink
import pinocchio as pin
from pink.exceptions import PinkError
from pink.limits import ConfigurationLimit
from pink.tasks import FrameTask

from olfc.errors import OlfcError

__all__ = ["DEFAULT_QP_SOLVER", "DifferentialIK", "DifferentialIKError", "FixedPoint"]

#: The QP backend of `qpsolvers` (wheel `daqp`: a dual active-set solver for small dense problems).
DEFAULT_QP_SOLVER = "daqp"


class DifferentialIKError(OlfcError):
    """Pink or its QP solver failed at a configuration (the message names θ and the cause)."""


@dataclass(frozen=True)
class FixedPoint:
    """Where the iteration stopped: θ [rad] (nq,), `iterations` run, `converged` (‖Δθ‖ < step_tol)."""

    q: np.ndarray
    iterations: int
    converged: bool


class DifferentialIK:
    """Iterates one pink `FrameTask` on `frame` of `model` to a fixed point within the model's joint limits.

    `position_cost` [cost/m] and `orientation_cost` [cost/rad] (scalars or per axis of the frame) weigh the
    error twist log(T_frame⁻¹ T_target) (frame coordinates); `damping` μ [cost²/rad²]; `lm_damping` ν [1/rad²];
    `limit_gain` ∈ (0, 1].
    """

    def __init__(
        self,
        model: pin.Model,
        frame: str,
        position_cost: float | tuple[float, ...],
        orientation_cost: float | tuple[float, ...],
        damping: float = 1e-6,
        lm_damping: float = 0.1,
        step_tol: float = 1e-9,
        max_iterations: int = 300,
        limit_gain: float = 0.5,
        solver: str = DEFAULT_QP_SOLVER,
    ) -> None:
        if not model.existFrame(frame):
            raise DifferentialIKError(f"the model has no frame {frame!r}")
        if not (0.0 < limit_gain <= 1.0 and min(damping, lm_damping) >= 0.0 and step_tol > 0.0 and max_iterations >= 1):
            raise DifferentialIKError(
                "need 0 < limit_gain <= 1, damping >= 0, lm_damping >= 0, step_tol > 0 and max_iterations >= 1, got "
                f"{limit_gain}, {damping}, {lm_damping}, {step_tol}, {max_iterations}"
            )
        self.model, self.data, self.frame = model, model.createData(), frame
        self.task = FrameTask(
            frame, position_cost=_cost(position_cost), orientation_cost=_cost(orientation_cost), lm_damping=lm_damping
        )
        self.limits = [ConfigurationLimit(model, config_limit_gain=limit_gain)]
        self.damping, self.step_tol, self.max_iterations, self.solver = damping, step_tol, max_iterations, solver
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()

    def __repr__(self) -> str:
        cost = np.round(self.task.cost, 3).tolist()
        return f"DifferentialIK(frame={self.frame!r}, cost={cost}, solver={self.solver!r})"

    def solve(self, q0: np.ndarray, target: Callable[[pin.SE3], pin.SE3] | pin.SE3) -> FixedPoint:
        """Iterate from `q0` [rad] (clipped into the limits) toward `target`: a fixed pose T_world_target, or a
        function of the frame's current pose returning the pose to aim at in this iteration."""
        q = np.clip(np.asarray(q0, float), self.lower, self.upper)
        for it in range(1, self.max_iterations + 1):
            configuration = pink.Configuration(self.model, self.data, q, copy_data=False)
            aim = target(configuration.get_transform_frame_to_world(self.frame)) if callable(target) else target
            self.task.set_target(aim)
            try:
                v = pink.solve_ik(
                    configuration, [self.task], 1.0, solver=self.solver, damping=self.damping, limits=self.limits
                )
            except PinkError as exc:
                raise DifferentialIKError(
                    f"pink found no step at θ = {np.round(np.rad2deg(q), 2).tolist()} deg: {exc}"
                ) from exc
            q = np.clip(pin.integrate(self.model, q, v), self.lower, self.upper)  # clip: round-off only
            if float(np.linalg.norm(v)) < self.step_tol:
                return FixedPoint(q, it, True)
        return FixedPoint(q, self.max_iterations, False)


def _cost(cost: float | tuple[float, ...]) -> float | list[float]:
    return float(cost) if np.isscalar(cost) else [float(c) for c in cost]
