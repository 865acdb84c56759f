"""Band-edge feedback: aim every joint at the edge of its friction band, at θ_ref.

A joint held by Coulomb friction moves only while the driving torque d = −Gᵀf − g exceeds the band,
and stops where d reaches the band's edge on the side it moves toward (`olfc.statics`). So instead
of a length change that would be right without friction, each step chooses the rest state it wants:

1. the tensions f* at θ_ref for which d(θ_ref, f*) equals, per joint, the learned band edge on the
   side it has to travel (a joint already within `hold_rad` of its target keeps its present driving
   torque, clipped inside the band, so it stays put); f* nearest to `tension_nominal_N` within
   [`tension_min_N`, `tension_max_N`] (bounded least squares; every muscle taut, so none hides slack);
2. the motor lengths that give f* at θ_ref: l* = p(θ_ref) − x(f*), where the path p(θ_ref) is the
   path measured now (l_motor + x(f) of the taut muscles) moved by the model's change of length
   from θ to θ_ref (design plus learned correction);
3. Δl = l* − l_motor.

Far from the target, or when the model's last prediction failed (the error did not fall below
`stall_ratio` of the previous one), the step falls back to the basic-feedback step Δl_geo, so the
controller keeps BFC's robustness where its model is unsure. Units: m, rad, N, N·m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from olfc.body import BodyState
from olfc.control.base import FeedbackController
from olfc.errors import ConfigError
from olfc.statics import LearnedStatics

__all__ = ["BandEdgeConfig", "BandEdgeController"]


@dataclass(frozen=True)
class BandEdgeConfig:
    """Settings of the band-edge step.

    Attributes:
        tension_nominal_N: preferred tension of every muscle at the target [N].
        tension_min_N, tension_max_N: bounds of the planned tensions [N].
        hold_rad: a joint closer than this to its target [rad] is held where it rests.
        edge_fraction: the share of the band edge aimed at (1 = the edge itself).
        torque_weight: weight of the torque balance against the tension preference [1/(N·m) vs 1/N].
        stall_ratio: fall back to the BFC step when the error is above this share of the previous one.
        max_step_m: largest ‖Δl‖₂ of a band-edge step [m]; a larger plan falls back to the BFC step.
    """

    tension_nominal_N: float = 40.0
    tension_min_N: float = 3.0
    tension_max_N: float = 600.0
    hold_rad: float = np.deg2rad(0.2)
    edge_fraction: float = 1.0
    torque_weight: float = 1000.0
    stall_ratio: float = 1e9
    max_step_m: float = 0.03
    boost_Nm: float = 0.3
    hold_margin: float = 0.5
    budget_N: float = 400.0
    budget_growth: float = 1.3
    residual_price_N: float = 200.0

    def __post_init__(self) -> None:
        if not 0 <= self.tension_min_N < self.tension_nominal_N < self.tension_max_N:
            raise ConfigError("BandEdgeConfig needs 0 <= tension_min_N < tension_nominal_N < tension_max_N")
        for name in ("hold_rad", "edge_fraction", "torque_weight", "stall_ratio", "max_step_m"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ConfigError(f"BandEdgeConfig.{name} must be a positive number, got {getattr(self, name)}")


class BandEdgeController(FeedbackController):
    """Feedback on a learned quasi-static model with friction bands (see the module docstring).

    Args:
        statics: the learned statics (shared with its learner, `olfc.learning.StaticsLearner`).
        config: step settings.
    """

    name = "band_edge"

    def __init__(self, statics: LearnedStatics, config: BandEdgeConfig = BandEdgeConfig()) -> None:
        self.statics, self.config = statics, config
        self._last_error: float | None = None
        self.fallbacks = 0
        self.steps = 0
        self.reset()

    def __repr__(self) -> str:
        return f"BandEdgeController({self.statics!r}, fallbacks={self.fallbacks}/{self.steps})"

    def reset(self) -> None:
        """Forget the episode: the last posture, the edges seen and the escalation of stuck joints."""
        self._last_error = None
        self._prev_theta: np.ndarray | None = None
        self._aimed = np.zeros(5)  # side each joint was last aimed at (−1, 0 = hold, +1)
        self._edge_seen = np.full((5, 2), np.nan)  # band edges met in this episode [N·m]
        self._boost = np.zeros((5, 2))  # extra edge torque after a stuck step [N·m]
        self._budget = self.config.budget_N  # tension budget of the plan [N], raised while stuck

    def _remember(self, theta: np.ndarray, d_now: np.ndarray) -> None:
        """Update the episode memory from the rest reached by the previous step."""
        if self._prev_theta is None:
            return
        moved = theta - self._prev_theta
        c = self.config
        for j in range(5):
            if abs(moved[j]) > self.statics.config.moved_rad:
                side = int(moved[j] > 0)
                if np.sign(d_now[j]) == (1 if side else -1):
                    self._edge_seen[j, side] = d_now[j]
                    self._boost[j, side] = 0.0
            elif self._aimed[j] != 0:
                side = int(self._aimed[j] > 0)
                self._boost[j, side] += c.boost_Nm

    def delta_length(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        theta = self.current_theta(state)
        theta_ref = np.asarray(theta_ref, float)
        stalled = self._after_step(state, theta_ref)
        self._prev_theta = theta.copy()
        self.steps += 1
        if stalled:
            self.fallbacks += 1
            return self._bfc_step(theta, theta_ref)
        return self.plan_step(state, theta_ref)

    def plan_step(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        """Δl [m], (10,) of the band-edge plan from `state` (the BFC step if the plan is unusable)."""
        theta = self.current_theta(state)
        dl = self.plan(state, theta_ref) - np.asarray(state.length, float)
        if not np.all(np.isfinite(dl)) or np.linalg.norm(dl) > self.config.max_step_m:
            self.fallbacks += 1
            return self._bfc_step(theta, theta_ref)
        return dl

    def learn_from_rollout(self, state: BodyState, outcome: BodyState, theta_ref: np.ndarray) -> None:
        """Update the episode memory as if the last plan had taken the body from `state` to `outcome`."""
        self._prev_theta, self._last_error = np.asarray(state.theta, float), None
        self._last_error = float(np.linalg.norm(theta_ref - state.theta))
        self._after_step(outcome, theta_ref)
        self._prev_theta = np.asarray(state.theta, float)
        self._last_error = float(np.linalg.norm(theta_ref - state.theta))

    def _bfc_step(self, theta: np.ndarray, theta_ref: np.ndarray) -> np.ndarray:
        both = self.statics.geo.lengths(np.stack([theta_ref, theta]))
        return both[0] - both[1]

    def _after_step(self, state: BodyState, theta_ref: np.ndarray) -> bool:
        """Learn from the rest the previous step reached; True if the error stalled (BFC fallback)."""
        st, c = self.statics, self.config
        theta = np.asarray(state.theta, float)
        error = float(np.linalg.norm(theta_ref - theta))
        stalled = False
        if self._last_error is not None:
            stalled = error > c.stall_ratio * self._last_error
            if error > 0.9 * self._last_error:
                self._budget = min(self._budget * c.budget_growth, c.tension_max_N)
        self._last_error = error
        self._remember(theta, st.driving_torque_Nm(theta, state.tension, st.corrected_jacobian(theta)))
        return stalled

    def planned_tension(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        """f* [N], (10,): tensions at θ_ref whose driving torque sits on the wanted band edges.

        A linear programme: minimise the largest tension (plus a small share of their sum) subject
        to d_j = edge of the side joint j must travel (moving joints) or d_j inside its band with a
        margin (held joints), every f within [`tension_min_N`, budget]; torque residuals are allowed
        at a price that grows with the joint's error, so under the budget the joints farthest from
        their target are served first.
        """
        c, st = self.config, self.statics
        theta = np.asarray(state.theta, float)
        error = theta_ref - theta
        d_now = st.driving_torque_Nm(theta, state.tension, st.corrected_jacobian(theta))
        edges = st.edge_torque_Nm()  # (5, 2)
        seen = np.isfinite(self._edge_seen)
        edges = np.where(seen, self._edge_seen, edges) + np.array([-1.0, 1.0]) * self._boost
        moving = np.abs(error) > c.hold_rad
        self._aimed = np.where(moving, np.sign(error), 0.0)
        goal = c.edge_fraction * np.where(error > 0, edges[:, 1], edges[:, 0])
        lo = np.minimum(edges[:, 0] * c.hold_margin, d_now)
        hi = np.maximum(edges[:, 1] * c.hold_margin, d_now)
        G = st.corrected_jacobian(theta_ref)  # (10, 5)
        g = st.gravity_Nm(theta_ref)
        return _allocate(G, g, moving, goal, lo, hi, np.abs(error), c, self._budget)

    def plan(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        """l* [m], (10,): the motor lengths that hold f* at θ_ref."""
        st = self.statics
        theta = np.asarray(state.theta, float)
        measured = st.measured_path(state)
        modelled = st.predicted_path(theta)
        path_now = np.where(np.isfinite(measured), measured, np.minimum(modelled, state.length))
        path_ref = path_now + st.predicted_path(theta_ref) - modelled
        return path_ref - st.wire.elongation(self.planned_tension(state, theta_ref))


def _allocate(G, g, moving, goal, lo, hi, weight_rad, c: BandEdgeConfig, budget_N: float) -> np.ndarray:
    """The tension LP of `BandEdgeController.planned_tension` (HiGHS). Variables: f (10), t, r⁺ (5), r⁻ (5)."""
    n = G.shape[0]
    price = c.residual_price_N * (1.0 + np.rad2deg(weight_rad))
    cost = np.concatenate([np.full(n, 0.05), [1.0], price, price])
    torque = np.hstack([-G.T, np.zeros((5, 1)), -np.eye(5), np.eye(5)])  # d − r⁺ + r⁻ (+ g on the right)
    A_eq, b_eq = torque[moving], (g + goal)[moving]
    held = ~moving
    A_ub = [np.hstack([np.eye(n), -np.ones((n, 1)), np.zeros((n, 10))])]
    b_ub = [np.zeros(n)]
    if held.any():
        A_ub += [torque[held], -torque[held]]
        b_ub += [(g + hi)[held], -(g + lo)[held]]
    cap = max(min(budget_N, c.tension_max_N), c.tension_min_N + 1.0)
    bounds = [(c.tension_min_N, cap)] * n + [(0.0, None)] * 11
    res = linprog(
        cost,
        A_ub=np.vstack(A_ub),
        b_ub=np.concatenate(b_ub),
        A_eq=A_eq if moving.any() else None,
        b_eq=b_eq if moving.any() else None,
        bounds=bounds,
        method="highs",
    )
    if res.status != 0:
        return np.full(n, c.tension_nominal_N)
    return res.x[:n]
