"""Band-edge feedback: aim every joint at the edge of its friction band, at θ_ref.

A joint held by Coulomb friction moves only while the driving torque d = −Gᵀf − g exceeds its band,
and stops where d reaches the band's edge on the side it moves toward (`olfc.statics`). So instead
of a length change that would be right without friction, each step plans the rest state it wants:

1. the tensions f* at θ_ref for which d(θ_ref, f*) equals, per joint, the band edge on the side it
   has to travel; a joint within `hold_rad` of its target keeps d inside its band (it stays put).
   f* minimises the largest tension (a linear programme) under a tension budget; joints that the
   budget cannot serve are left short, the farthest from their target served first;
2. the motor lengths that give f* at θ_ref: l* = p(θ_ref) − x(f*), where the path p(θ_ref) is the
   path measured now (l_motor + x(f) of the taut muscles) moved by the model's change of length
   from θ to θ_ref (design plus learned correction);
3. Δl = l* − l_motor.

The band edges come from the learned statics (the body's own moves during learning) and, within an
episode, from what the last steps showed: a joint that moved rests on its edge, so its present
driving torque is that edge; a joint aimed at an edge that did not move needs more (`boost_Nm` per
stuck step); a step that did not reduce the error raises the tension budget by `budget_growth`
(up to `tension_max_N`), the way BFC's integration winds the muscles up, but only where needed.
A plan that is not finite or longer than `max_step_m` falls back to the basic-feedback step.
Units: m, rad, N, N·m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from olfc.body import BodyState
from olfc.control.base import FeedbackController
from olfc.errors import ConfigError
from olfc.statics import LearnedStatics, predict_rest

__all__ = ["BandEdgeConfig", "BandEdgeController"]


@dataclass(frozen=True)
class BandEdgeConfig:
    """Settings of the band-edge step.

    Attributes:
        tension_nominal_N: tension of every muscle when the tension plan has no solution [N].
        tension_min_N: least planned tension [N] (every muscle taut, so none hides slack).
        tension_max_N: the budget never rises above this [N].
        hold_rad: a joint closer than this to its target [rad] is held where it rests.
        edge_fraction: the share of the band edge aimed at (1 = the edge itself).
        max_step_m: largest ‖Δl‖₂ of a band-edge step [m]; a larger plan falls back to the BFC step.
        boost_Nm: extra edge torque per step a joint was aimed at an edge and did not move [N·m].
        hold_margin: share of the band a held joint's driving torque may use (0..1].
        budget_N: tension budget of an episode's first plan [N].
        budget_growth: factor on the budget after a step that cut the error by less than 10 %.
        residual_price_N: price of 1 N·m of torque left unserved, per (1 + error in deg), in N of peak tension.
        stuck_tension_N: no muscle may exceed this [N] if the command moved no joint at all; it rises with the
            budget, up to `stuck_tension_max_N` [N].
    """

    tension_nominal_N: float = 40.0
    tension_min_N: float = 3.0
    tension_max_N: float = 650.0
    hold_rad: float = np.deg2rad(0.2)
    edge_fraction: float = 1.0
    max_step_m: float = 0.03
    boost_Nm: float = 0.3
    hold_margin: float = 0.5
    budget_N: float = 300.0
    budget_growth: float = 1.2
    residual_price_N: float = 200.0
    stuck_tension_N: float = 500.0
    stuck_tension_max_N: float = 650.0
    bfc_gains: tuple[float, ...] = (0.5, 1.0, 2.0)
    budget_factors: tuple[float, ...] = (1.0, 1.3)
    tension_price_rad_per_N: float = np.deg2rad(1.0) / 100.0

    def __post_init__(self) -> None:
        values = {f: getattr(self, f) for f in self.__dataclass_fields__ if f not in ("bfc_gains", "budget_factors")}
        for name in ("bfc_gains", "budget_factors"):
            if not all(np.isfinite(v) and v > 0 for v in getattr(self, name)):
                raise ConfigError(f"BandEdgeConfig.{name} must hold positive numbers, got {getattr(self, name)}")
        bad = [f"{k}={v}" for k, v in values.items() if not np.isfinite(v)]
        if bad:
            raise ConfigError(f"BandEdgeConfig needs finite numbers, got {', '.join(bad)}")
        if not 0 <= self.tension_min_N < self.tension_nominal_N < self.tension_max_N:
            raise ConfigError(
                "BandEdgeConfig needs 0 <= tension_min_N < tension_nominal_N < tension_max_N [N], got "
                f"{self.tension_min_N}, {self.tension_nominal_N}, {self.tension_max_N}"
            )
        for name in ("hold_rad", "edge_fraction", "max_step_m", "budget_N", "residual_price_N", "stuck_tension_N"):
            if not values[name] > 0:
                raise ConfigError(f"BandEdgeConfig.{name} must be > 0, got {values[name]}")
        if not self.stuck_tension_N <= self.stuck_tension_max_N:
            raise ConfigError("BandEdgeConfig needs stuck_tension_N <= stuck_tension_max_N")
        if self.boost_Nm < 0 or self.budget_growth < 1 or not 0 < self.hold_margin <= 1:
            raise ConfigError(
                "BandEdgeConfig needs boost_Nm >= 0, budget_growth >= 1 and 0 < hold_margin <= 1, got "
                f"{self.boost_Nm}, {self.budget_growth}, {self.hold_margin}"
            )


class BandEdgeController(FeedbackController):
    """Feedback on a learned quasi-static model with friction bands (see the module docstring).

    Args:
        statics: the learned statics; they are also the learner the protocol feeds (`observe_states`).
        config: step settings.
    """

    name = "band_edge"

    def __init__(self, statics: LearnedStatics, config: BandEdgeConfig = BandEdgeConfig()) -> None:
        self.statics, self.config = statics, config
        self.design = statics.geo.design
        self._nj, self._nm = statics.geo.n_joints, statics.geo.n_muscles
        self.fallbacks = 0
        self.steps = 0
        self.reset()

    def __repr__(self) -> str:
        return f"BandEdgeController({self.statics!r}, fallbacks={self.fallbacks}/{self.steps})"

    def reset(self) -> None:
        """Forget the episode: the last posture, the edges seen and the escalation of stuck joints."""
        self._last_error = None
        self._prev_theta: np.ndarray | None = None
        self._aimed = np.zeros(self._nj)  # side each joint was last aimed at (−1, 0 = hold, +1)
        self._edge_seen = np.full((self._nj, 2), np.nan)  # band edges met in this episode [N·m]
        self._boost = np.zeros((self._nj, 2))  # extra edge torque after a stuck step [N·m]
        self._budget = self.config.budget_N  # tension budget of the plan [N], raised while stuck
        self._stalled = False  # the last step cut the error by less than 10 %

    def _remember(self, theta: np.ndarray, d_now: np.ndarray) -> None:
        """Update the episode memory from the rest reached by the previous step."""
        if self._prev_theta is None:
            return
        moved = theta - self._prev_theta
        c = self.config
        for j in range(self._nj):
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
        self.observe_step(state, theta_ref)
        self._prev_theta = theta.copy()
        self.steps += 1
        return self.plan_step(state, theta_ref)

    def plan_step(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        """Δl [m], (n_muscles,): the candidate the model predicts lands closest to θ_ref (see `candidates`).

        Score: predicted error [rad] plus `tension_price_rad_per_N` per N of predicted peak tension above the
        budget; a candidate predicted above `tension_max_N` is never chosen.
        """
        c, st = self.config, self.statics
        edges = self.current_edges()
        best, best_score = np.zeros(self._nm), np.inf
        for dl in self.candidates(state, theta_ref):
            theta_pred, f_pred = predict_rest(st, state, np.asarray(state.length, float) + dl, edges)
            peak = float(f_pred.max())
            if peak > c.tension_max_N:
                continue
            score = float(np.linalg.norm(theta_ref - theta_pred)) + c.tension_price_rad_per_N * max(
                0.0, peak - self._budget
            )
            if score < best_score:
                best, best_score = dl, score
        return best

    def candidates(self, state: BodyState, theta_ref: np.ndarray) -> list[np.ndarray]:
        """Length changes [m], (n_muscles,) each, worth predicting: band-edge plans at the budget and above it, the
        basic-feedback step at a few gains, and no change at all."""
        theta = self.current_theta(state)
        length = np.asarray(state.length, float)
        bfc = self._bfc_step(theta, theta_ref)
        out = [gain * bfc for gain in self.config.bfc_gains]
        if not self._stalled:  # after a step that did not help, standing still is no option
            out.insert(0, np.zeros(self._nm))
        for factor in self.config.budget_factors:
            dl = self.plan(state, theta_ref, min(self._budget * factor, self.config.tension_max_N)) - length
            if np.all(np.isfinite(dl)) and np.linalg.norm(dl) <= self.config.max_step_m:
                out.append(dl)
            else:
                self.fallbacks += 1
        return out

    def current_edges(self) -> np.ndarray:
        """Band edges of this episode [N·m], (n_joints, 2): learned, replaced by what this episode showed, boosted."""
        seen = np.isfinite(self._edge_seen)
        edges = np.where(seen, self._edge_seen, self.statics.edge_torque_Nm())
        return edges + np.array([-1.0, 1.0]) * self._boost

    def learn_from_rollout(self, state: BodyState, outcome: BodyState, theta_ref: np.ndarray) -> None:
        """Update the episode memory as if the last plan had taken the body from `state` to `outcome`."""
        error = float(np.linalg.norm(theta_ref - state.theta))
        self._prev_theta, self._last_error = np.asarray(state.theta, float), error
        self.observe_step(outcome, theta_ref)
        self._last_error = error  # the real body is still at `state`

    def _bfc_step(self, theta: np.ndarray, theta_ref: np.ndarray) -> np.ndarray:
        both = self.statics.geo.lengths(np.stack([theta_ref, theta]))
        return both[0] - both[1]

    def observe_step(self, state: BodyState, theta_ref: np.ndarray) -> None:
        """Learn from the rest `state` the previous step reached (episode memory and tension budget)."""
        st, c = self.statics, self.config
        theta = np.asarray(state.theta, float)
        error = float(np.linalg.norm(theta_ref - theta))
        self._stalled = self._last_error is not None and error > 0.9 * self._last_error
        if self._stalled:
            self._budget = min(self._budget * c.budget_growth, c.tension_max_N)
        self._last_error = error
        self._remember(theta, st.driving_torque_Nm(theta, state.tension, st.corrected_jacobian(theta)))

    def planned_tension(
        self, state: BodyState, theta_ref: np.ndarray, upper_N: np.ndarray | None = None, budget_N: float | None = None
    ) -> np.ndarray:
        """f* [N], (n_muscles,): tensions at θ_ref whose driving torque sits on the wanted band edges.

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
        edges = self.current_edges()  # (n_joints, 2)
        moving = np.abs(error) > c.hold_rad
        self._aimed = np.where(moving, np.sign(error), 0.0)
        goal = c.edge_fraction * np.where(error > 0, edges[:, 1], edges[:, 0])
        lo = np.minimum(edges[:, 0] * c.hold_margin, d_now)
        hi = np.maximum(edges[:, 1] * c.hold_margin, d_now)
        G = st.corrected_jacobian(theta_ref)  # (n_muscles, n_joints)
        g = st.gravity_Nm(theta_ref)
        budget = self._budget if budget_N is None else budget_N
        cap = np.full(self._nm, budget) if upper_N is None else np.minimum(upper_N, budget)
        return _allocate(G, g, self._aimed, goal, lo, hi, np.abs(error), c, np.minimum(cap, c.tension_max_N))

    def plan(self, state: BodyState, theta_ref: np.ndarray, budget_N: float | None = None) -> np.ndarray:
        """l* [m], (M,): the motor lengths that hold f* at θ_ref (tension budget: the episode's, or `budget_N`)."""
        st = self.statics
        theta = np.asarray(state.theta, float)
        path_now = st.path_now(state)
        path_ref = path_now + st.predicted_path(theta_ref) - st.predicted_path(theta)
        # If no joint moved, muscle i would stretch by (path_now − path_ref) + x(f*_i): keep that below
        # `stuck_tension_N`, so the command is safe whatever the friction does.
        c = self.config
        budget = self._budget if budget_N is None else budget_N
        stuck = min(c.stuck_tension_N * budget / c.budget_N, c.stuck_tension_max_N)
        room = st.wire.elongation(stuck) - (path_now - path_ref)
        upper = st.wire.tension(room)
        return path_ref - st.wire.elongation(self.planned_tension(state, theta_ref, upper, budget))


def _allocate(G, g, direction, goal, lo, hi, weight_rad, c: BandEdgeConfig, cap_N: np.ndarray) -> np.ndarray:
    """The tension LP of `BandEdgeController.planned_tension` (HiGHS). Variables: f (M), t, r⁺ (J), r⁻ (J)."""
    n, nj = G.shape
    moving = direction != 0
    price = c.residual_price_N * (1.0 + np.rad2deg(weight_rad))
    cost = np.concatenate([np.full(n, 0.05), [1.0], price, price])
    torque = np.hstack([-G.T, np.zeros((nj, 1)), -np.eye(nj), np.eye(nj)])  # d − r⁺ + r⁻ (+ g on the right)
    A_eq, b_eq = torque[moving], (g + goal)[moving]
    held = ~moving
    A_ub = [np.hstack([np.eye(n), -np.ones((n, 1)), np.zeros((n, 2 * nj))])]
    b_ub = [np.zeros(n)]
    if held.any():
        A_ub += [torque[held], -torque[held]]
        b_ub += [(g + hi)[held], -(g + lo)[held]]
    # a moving joint's driving torque never leaves its hold range on the far side (no push away from θ_ref)
    pure = np.hstack([-G.T, np.zeros((nj, 1 + 2 * nj))])
    down, up = moving & (direction < 0), moving & (direction > 0)
    if down.any():
        A_ub.append(pure[down])
        b_ub.append((g + hi)[down])
    if up.any():
        A_ub.append(-pure[up])
        b_ub.append(-(g + lo)[up])
    cap = np.broadcast_to(np.asarray(cap_N, float), (n,))
    bounds = [(min(c.tension_min_N, hi), max(hi, 0.0)) for hi in cap] + [(0.0, None)] * (1 + 2 * nj)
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
