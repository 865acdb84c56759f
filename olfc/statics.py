"""A quasi-static model of the body at rest, from the design plus what the body's own moves teach.

At rest every joint is held by Coulomb friction: the driving torque of muscles and gravity,

    d(θ, f) = −G(θ)ᵀ f − g(θ)          [N·m], (n_joints,)

(G = ∂l/∂θ the muscle Jacobian [m/rad], f the tensions [N], g the generalised gravity torque
[N·m]) lies inside each joint's friction band. A joint that moved in direction s = ±1 stops where
d reaches the band's edge on that side. `BodyStatics` evaluates d with the design's geometric
model (Jacobian, link masses through Pinocchio) and the nominal wire law; `LearnedStatics` adds
what the design cannot know and the body's executed moves show:

- the band edges per joint and side (`edge_torque_Nm`, in the model's own frame, so a constant
  model torque error is absorbed with the friction), measured after every move that broke away;
- a per-muscle path-length correction e(θ) = l_path − (h_geo(θ) + offset), measured at rest from
  every taut muscle as l_motor + x(f) − h_geo(θ) − offset (x: the wire's elongation at tension f),
  fitted as a locally weighted affine function of θ (its slope corrects the design's moment arms).

Units: m, rad, N, N·m. No simulator access: only `BodyState`s and the design.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from olfc.body import BodyState
from olfc.errors import ConfigError
from olfc.geometric import GeometricModel
from olfc.sim.muscle import WireLaw

__all__ = ["BodyStatics", "LearnedStatics", "StaticsConfig"]


@dataclass(frozen=True)
class StaticsConfig:
    """What counts as data for the learned statics.

    Attributes:
        taut_N: a muscle carrying more than this [N] measures its own path length.
        moved_rad: a joint that moved more than this [rad] in one command rests at a band edge.
        kernel_rad: width of the locality weight of the length-correction fit [rad].
        slope_ridge: ridge weight pulling the learned slope of e(θ) toward zero (the design's moment arms).
        max_samples: rest samples kept (oldest dropped first).
    """

    taut_N: float = 2.0
    moved_rad: float = np.deg2rad(0.3)
    kernel_rad: float = np.deg2rad(15.0)
    slope_ridge: float = 0.2
    max_samples: int = 2000

    def __post_init__(self) -> None:
        for name in ("taut_N", "moved_rad", "kernel_rad", "slope_ridge"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ConfigError(f"StaticsConfig.{name} must be a positive number, got {getattr(self, name)}")
        if self.max_samples < 1:
            raise ConfigError(f"StaticsConfig.max_samples must be >= 1, got {self.max_samples}")


class BodyStatics:
    """Driving torque, muscle Jacobian and gravity of the design at rest.

    Args:
        geo: the geometric model (with the zero-posture offset).
        wire: the nominal wire law of the design.
    """

    def __init__(self, geo: GeometricModel, wire: WireLaw = WireLaw()) -> None:
        self.geo, self.wire = geo, wire
        self._pin_data = geo.model.createData()

    def gravity_Nm(self, theta: np.ndarray) -> np.ndarray:
        """Generalised gravity torque g(θ) [N·m], (n_joints,), of the design's link masses."""
        return pin.computeGeneralizedGravity(self.geo.model, self._pin_data, np.asarray(theta, float)).copy()

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Design muscle Jacobian ∂h_geo/∂θ [m/rad], (n_muscles, n_joints)."""
        return self.geo.jacobian(np.asarray(theta, float))

    def driving_torque_Nm(self, theta: np.ndarray, tension: np.ndarray, jacobian: np.ndarray | None = None):
        """d = −Gᵀf − g [N·m], (n_joints,): what friction must hold at rest."""
        G = self.jacobian(theta) if jacobian is None else jacobian
        return -G.T @ np.asarray(tension, float) - self.gravity_Nm(theta)


class LearnedStatics(BodyStatics):
    """`BodyStatics` with band edges and path-length corrections learned from rest states.

    Args:
        geo, wire: the design (see `BodyStatics`).
        config: what counts as data (`StaticsConfig`).
        edge_prior_Nm: band-edge magnitude assumed before any data [N·m], (n_joints,) or scalar.
    """

    def __init__(
        self,
        geo: GeometricModel,
        wire: WireLaw = WireLaw(),
        config: StaticsConfig = StaticsConfig(),
        edge_prior_Nm: float | np.ndarray = 0.0,
    ) -> None:
        super().__init__(geo, wire)
        self.config = config
        nj = geo.n_joints
        prior = np.broadcast_to(np.asarray(edge_prior_Nm, float), (nj,)).copy()
        if not np.all(np.isfinite(prior)) or np.any(prior < 0):
            raise ConfigError(f"edge_prior_Nm must be finite and >= 0, got {edge_prior_Nm}")
        self._edge_prior = np.stack([-prior, prior], axis=1)  # (n_joints, 2): side −, side +
        self._edge_samples: list[list[list[float]]] = [[[], []] for _ in range(nj)]
        self._theta: list[np.ndarray] = []  # rest postures [rad]
        self._corr: list[np.ndarray] = []  # length correction per muscle [m], NaN where slack
        self._samples_added = 0  # with len(self._theta), identifies the data a cached fit was made from
        self._fits: dict = {}  # correction fits by (posture, data) key
        self.frozen = False

    def __repr__(self) -> str:
        n_edge = sum(len(s) for j in self._edge_samples for s in j)
        return f"LearnedStatics(rest_samples={len(self._theta)}, edge_samples={n_edge}, frozen={self.frozen})"

    # ------------------------------------------------------------------ learning from rest states
    def observe_rest(self, state: BodyState) -> None:
        """Learn the path-length correction of every taut muscle from one rest state."""
        if self.frozen or state.theta is None:
            return
        theta = np.asarray(state.theta, float)
        if not np.all(np.isfinite(theta)):
            return
        self._theta.append(theta.copy())
        self._corr.append(self.measured_path(state) - self.geo.motor_lengths(theta))
        self._samples_added += 1
        if len(self._theta) > self.config.max_samples:
            self._theta.pop(0)
            self._corr.pop(0)

    def observe_move(self, before: BodyState, after: BodyState) -> None:
        """Learn the band edges of the joints that broke away between two rest states (and the lengths)."""
        if self.frozen or before.theta is None or after.theta is None:
            return
        self.observe_rest(after)
        moved = np.asarray(after.theta) - np.asarray(before.theta)
        d = self.driving_torque_Nm(after.theta, after.tension, self.corrected_jacobian(after.theta))
        for j in np.flatnonzero(np.abs(moved) > self.config.moved_rad):
            side = int(moved[j] > 0)
            if np.sign(d[j]) == (1 if side else -1):  # a joint resting on its approach edge
                self._edge_samples[j][side].append(float(d[j]))

    def observe_states(self, before: BodyState, after: BodyState, executed_delta: np.ndarray) -> None:
        """The learner hook of the trial protocol: one executed command from rest to rest."""
        self.observe_move(before, after)

    def edge_torque_Nm(self) -> np.ndarray:
        """Band edges [N·m], (n_joints, 2): column 0 the edge after moving −, column 1 after moving +.

        The median of the last 25 samples of a side; a side never seen mirrors the other (a band
        centred on the model's zero), and a joint never seen moving keeps the prior.
        """
        out = self._edge_prior.copy()
        seen = np.zeros(out.shape, bool)
        for j in range(len(out)):
            for side in (0, 1):
                s = self._edge_samples[j][side]
                if s:
                    out[j, side] = float(np.median(s[-25:]))
                    seen[j, side] = True
        one = seen.sum(axis=1) == 1
        out[one & ~seen[:, 0], 0] = -out[one & ~seen[:, 0], 1]
        out[one & ~seen[:, 1], 1] = -out[one & ~seen[:, 1], 0]
        return out

    # ------------------------------------------------------------------ path lengths
    def measured_path(self, state: BodyState) -> np.ndarray:
        """Path lengths [m], (n_muscles,), measured as l_motor + x(f) for taut muscles; NaN where slack."""
        taut = np.asarray(state.tension) > self.config.taut_N
        path = np.asarray(state.length, float) + self.wire.elongation(state.tension)
        return np.where(taut, path, np.nan)

    def path_now(self, state: BodyState) -> np.ndarray:
        """Path lengths [m], (n_muscles,) at the rest `state`: measured where taut, else the model's (never longer
        than the motor length, since a slack wire's path is shorter than its motor side)."""
        measured = self.measured_path(state)
        modelled = self.predicted_path(np.asarray(state.theta, float))
        return np.where(np.isfinite(measured), measured, np.minimum(modelled, state.length))

    def correction(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Length correction e(θ) [m], (M,), and its slope ∂e/∂θ [m/rad], (M, J), near θ.

        Locally weighted ridge fit e ≈ a + B(θ' − θ) over the stored rest samples (slack entries
        skipped); zero without data.
        """
        theta = np.asarray(theta, float)
        key = (theta.tobytes(), len(self._theta), self._samples_added)
        if key in self._fits:  # one step asks for the same posture many times
            a, B = self._fits[key]
            return a.copy(), B.copy()
        a, B = self._fit(theta)
        if len(self._fits) > 8:
            self._fits.clear()
        self._fits[key] = (a, B)
        return a.copy(), B.copy()

    def _fit(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nm, nj = self.geo.n_muscles, self.geo.n_joints
        a, B = np.zeros(nm), np.zeros((nm, nj))
        if not self._theta:
            return a, B
        X = np.asarray(self._theta) - theta  # (N, J)
        E = np.asarray(self._corr)  # (N, M)
        w = np.exp(-0.5 * np.sum(X * X, axis=1) / self.config.kernel_rad**2)
        A = np.hstack([np.ones((len(X), 1)), X])  # (N, 1 + J)
        reg = np.diag([1e-6] + [self.config.slope_ridge * 1e-3] * nj)
        for i in range(nm):
            ok = np.isfinite(E[:, i]) & (w > 1e-4)
            if ok.sum() < 1:
                continue
            Aw = A[ok] * w[ok, None]
            coef = np.linalg.solve(A[ok].T @ Aw + reg * max(w[ok].sum(), 1e-3), Aw.T @ E[ok, i])
            a[i], B[i] = coef[0], coef[1:]
        return a, B

    def corrected_jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Design Jacobian plus the learned slope of the length correction [m/rad], (n_muscles, n_joints)."""
        return self.jacobian(theta) + self.correction(theta)[1]

    def predicted_path(self, theta: np.ndarray) -> np.ndarray:
        """Path lengths [m], (n_muscles,), the model predicts at θ (design + learned correction)."""
        return self.geo.motor_lengths(theta) + self.correction(theta)[0]


def predict_rest(
    statics: LearnedStatics,
    state: BodyState,
    length_new: np.ndarray,
    edges_Nm: np.ndarray,
    iterations: int = 30,
) -> tuple[np.ndarray, np.ndarray]:
    """Where the model says a command lands: θ' [rad] (J,) and f' [N] (M,) at rest after `length_new` [m].

    Quasi-static and linearised at the present rest: paths p(θ) = p_now + G (θ − θ_now), tensions from
    the wire law, gravity torque linearised; a joint moves only while its driving torque is outside its
    band `edges_Nm` (n_joints, 2) and stops where it meets the edge on the side it moves (an active-set Newton
    iteration on the moving joints). Inside the band the model predicts no motion at all.
    """
    theta0 = np.asarray(state.theta, float)
    G = statics.corrected_jacobian(theta0)  # (n_muscles, n_joints)
    nj = G.shape[1]
    p0 = statics.path_now(state)
    g0 = statics.gravity_Nm(theta0)
    h = 1e-4
    Kg = np.stack([(statics.gravity_Nm(theta0 + h * e) - g0) / h for e in np.eye(nj)], axis=1)  # ∂g/∂θ (J, J)
    length_new = np.asarray(length_new, float)
    delta = np.zeros(nj)
    side = np.zeros(nj)  # direction each joint moves in (0: stuck)
    wire = statics.wire
    for _ in range(iterations):
        e = p0 + G @ delta - length_new
        f = wire.tension(e)
        d = -G.T @ f - g0 - Kg @ delta
        start = (side == 0) & ((d > edges_Nm[:, 1] + 1e-6) | (d < edges_Nm[:, 0] - 1e-6))
        side[start] = np.sign(d[start])
        moving = side != 0
        if not moving.any():
            break
        target = np.where(side > 0, edges_Nm[:, 1], edges_Nm[:, 0])
        residual = (target - d)[moving]
        if np.max(np.abs(residual)) < 1e-4 and not start.any():
            break
        k = np.where(e > 0, wire.k1 + 2.0 * wire.k2 * np.maximum(e, 0.0), 0.0)
        J = -(G.T * k) @ G - Kg  # ∂d/∂θ (J, J)
        Jm = J[np.ix_(moving, moving)] - 1e-3 * np.eye(int(moving.sum()))
        step = np.linalg.solve(Jm, residual)
        delta[moving] += np.clip(step, -0.2, 0.2)
        back = moving & (np.sign(delta) != side) & (delta != 0)  # a joint never crosses back over its start
        delta[back], side[back] = 0.0, 0.0
    e = p0 + G @ delta - length_new
    return theta0 + delta, wire.tension(e)
