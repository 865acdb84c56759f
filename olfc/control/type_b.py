"""OLFC with a Type B network: find Δl whose predicted transition h_B(θ_cur, Δl) reaches θ_ref.

Start from Δl_geo = h_geo(θ_ref) − h_geo(θ_cur); repeat N_update times: θ_pred = h_B(θ_cur, Δl),
g = ∂L/∂Δl by backpropagation, try N_batch step sizes γ evenly over [0, γ_max] in one batched
forward pass and keep the candidate with the lowest loss (γ = 0 is a candidate, so the loss never
rises). Step direction: `step="normalized"` uses Δl − γ·g/‖g‖ (γ is a length, dimensionally
sound; the default); `step="paper"` uses Δl[mm] − γ·∂L/∂Δl[mm] literally.

Variant `fallback_on_stall` (beyond the paper): when the measured error did not fall by at least
`stall_ratio` since the previous trial of the episode, take the basic-feedback step Δl_geo instead
(the learned model is then known to be wrong here, and BFC keeps converging where it stalls).
Variant `learned_trials = k`: the learned solve for the first k trials of an episode (where it gains
most), the basic-feedback step afterwards. Variant `trust_radius = r` [m]: the learned Δl may differ
from the basic-feedback step Δl_geo by at most ‖·‖₂ = r (learning corrects BFC instead of replacing it).
"""

from __future__ import annotations

import numpy as np
import torch

from olfc.body import BodyState
from olfc.control.base import FeedbackController
from olfc.control.losses import ALPHA_PAPER_PER_MM, LOSSES, loss_value
from olfc.errors import ConfigError
from olfc.geometric import GeometricModel
from olfc.networks.mlp import PrefixedMLP
from olfc.networks.transition import TypeBNetwork

__all__ = ["TypeBController"]


class TypeBController(FeedbackController):
    """Type B input optimisation. γ_max in m (paper 10 mm)."""

    name = "TypeB"

    def __init__(
        self,
        network: TypeBNetwork,
        geo: GeometricModel,
        loss: str = "L0",
        n_update: int = 10,
        n_batch: int = 10,
        gamma_max: float = 0.01,
        alpha_per_mm: float = ALPHA_PAPER_PER_MM,
        step: str = "normalized",
        fallback_on_stall: bool = False,
        stall_ratio: float = 0.8,
        learned_trials: int | None = None,
        trust_radius: float | None = None,
        anchor_zero: bool = False,
    ) -> None:
        if loss not in LOSSES:
            raise ConfigError(f"unknown loss {loss!r}; choose one of {LOSSES}")
        if step not in ("normalized", "paper"):
            raise ConfigError(f"step must be 'normalized' or 'paper', got {step!r}")
        self.network, self.geo, self.loss = network, geo, loss
        self.design = geo.design
        self.n_update, self.n_batch, self.gamma_max = n_update, n_batch, gamma_max
        self.alpha_per_mm, self.step = alpha_per_mm, step
        self.fallback_on_stall, self.stall_ratio = fallback_on_stall, stall_ratio
        self._gammas = torch.linspace(0.0, gamma_max, n_batch, dtype=torch.float32)
        self.learned_trials = learned_trials
        self.trust_radius = trust_radius
        self.anchor_zero = anchor_zero
        self._last_error: float | None = None
        self._trial = 0
        self.fallbacks = 0

    def __repr__(self) -> str:
        return (
            f"TypeBController(loss={self.loss}, n_update={self.n_update}, n_batch={self.n_batch}, "
            f"gamma_max_mm={self.gamma_max * 1e3:.0f}, step={self.step}, fallback={self.fallback_on_stall})"
        )

    def reset(self) -> None:
        self._last_error = None
        self._trial = 0

    def delta_length(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        theta = self.current_theta(state)
        theta_ref = np.asarray(theta_ref, float)
        both = self.geo.lengths(np.stack([theta_ref, theta]))
        dl_geo = both[0] - both[1]
        error = float(np.linalg.norm(theta_ref - theta))
        stalled = self._last_error is not None and error > self.stall_ratio * self._last_error
        self._last_error = error
        self._trial += 1
        late = self.learned_trials is not None and self._trial > self.learned_trials
        if (self.fallback_on_stall and stalled) or late:
            self.fallbacks += 1
            return dl_geo
        goal = theta_ref
        if self.anchor_zero:  # solve for the predicted change: h_B(θ, Δl) − h_B(θ, 0) = θ_ref − θ
            goal = theta_ref + self.predict(theta, state.tension, np.zeros_like(dl_geo)) - theta
        dl = self.solve(theta, state.tension, goal, dl_geo)[0]
        if self.trust_radius is not None:  # stay within a ball around the basic-feedback step
            dev = dl - dl_geo
            n = float(np.linalg.norm(dev))
            if n > self.trust_radius:
                dl = dl_geo + dev * (self.trust_radius / n)
        return dl

    def _network_at(self, theta: np.ndarray, tension: np.ndarray) -> PrefixedMLP:
        """h_B with the fixed inputs (θ, context of the tensions) folded in: a function of Δl only."""
        net = self.network
        prefix = np.concatenate([theta, net.context_features(np.asarray(tension, float))])
        return PrefixedMLP(net.numpy_params(), prefix)

    def predict(self, theta: np.ndarray, tension: np.ndarray, dl: np.ndarray) -> np.ndarray:
        """The network's θ' [rad] (J,) after Δl [m] (M,) from θ [rad] (NumPy fast path)."""
        y, _ = self._network_at(theta, tension).forward(np.asarray(dl, float)[None])
        return theta + y[0] if self.network.residual else y[0]

    def solve(self, theta: np.ndarray, tension: np.ndarray, theta_ref: np.ndarray, dl_init: np.ndarray):
        """Optimised Δl [m] (M,) and its loss, from `dl_init` (NumPy float64 fast path).

        Each round needs one backward pass at the current Δl and one batched forward pass over the N_batch
        candidates; the chosen candidate's activations are reused for the next round's gradient.
        """
        net = self.network
        f = self._network_at(theta, tension)
        gammas = self._gammas.double().numpy()
        dl = np.asarray(dl_init, float)[None]
        y, acts = f.forward(dl)
        pred = theta + y if net.residual else y
        best = float(self._loss_np(pred, theta_ref, dl)[0])
        for _ in range(self.n_update):
            diff = pred[0] - theta_ref
            grad_y = (diff / max(float(np.linalg.norm(diff)), 1e-12))[None]
            g = f.input_gradient(acts, grad_y)[0] + self._penalty_gradient(dl[0])
            if self.step == "normalized":
                direction = g / (np.linalg.norm(g) + 1e-12)
            else:  # paper: Δl[mm] ← Δl[mm] − γ[mm]·∂L/∂Δl[mm]  ⇔  Δl[m] ← Δl[m] − γ[m]·g[m]/1000
                direction = g * 1e-3
            cands = dl - gammas[:, None] * direction
            yc, actsc = f.forward(cands)
            predc = theta + yc if net.residual else yc
            losses = self._loss_np(predc, theta_ref, cands)
            k = int(np.argmin(losses))
            dl, best = cands[k : k + 1], float(losses[k])
            pred, acts = predc[k : k + 1], [a[k : k + 1] for a in actsc]
        out = dl[0]
        if not np.all(np.isfinite(out)):
            from olfc.errors import OlfcError

            raise OlfcError("Type B optimisation produced NaN/inf Δl (network output is broken)")
        return out, best

    def _loss_np(self, pred: np.ndarray, theta_ref: np.ndarray, dl: np.ndarray) -> np.ndarray:
        l0 = np.linalg.norm(pred - theta_ref, axis=-1)
        alpha = self.alpha_per_mm * 1e3
        if self.loss == "L1":
            return l0 + alpha * np.linalg.norm(dl, axis=-1)
        if self.loss == "L2":
            return l0 + alpha * np.linalg.norm(np.minimum(dl, 0.0), axis=-1)
        return l0

    def _penalty_gradient(self, dl: np.ndarray) -> np.ndarray:
        alpha = self.alpha_per_mm * 1e3
        if self.loss == "L1":
            return alpha * dl / max(float(np.linalg.norm(dl)), 1e-12)
        if self.loss == "L2":
            neg = np.minimum(dl, 0.0)
            return alpha * neg / max(float(np.linalg.norm(neg)), 1e-12)
        return np.zeros_like(dl)

    def loss_and_gradient_torch(self, theta, tension, theta_ref, dl):
        """Reference: loss and ∂L/∂Δl [1/m] by torch autograd at one Δl (M,)."""
        net = self.network
        th = torch.as_tensor(theta, dtype=torch.float64)
        ref = torch.as_tensor(theta_ref, dtype=torch.float64)
        ctx = torch.as_tensor(net.context_features(np.asarray(tension, float)), dtype=torch.float64)
        d = torch.as_tensor(np.asarray(dl, float)[None], dtype=torch.float64).requires_grad_(True)
        net.mlp.double()
        try:
            loss = loss_value(self.loss, net.predict_theta(th, ctx, d), ref, d, self.alpha_per_mm)[0]
            (g,) = torch.autograd.grad(loss, d)
        finally:
            net.mlp.float()
        return float(loss.detach()), g.numpy()[0]

    def solve_torch(self, theta: np.ndarray, tension: np.ndarray, theta_ref: np.ndarray, dl_init: np.ndarray):
        """The same optimisation with torch autograd (slower; kept as the reference implementation)."""
        net = self.network
        th = torch.as_tensor(theta, dtype=torch.float32)
        ref = torch.as_tensor(theta_ref, dtype=torch.float32)
        ctx = torch.as_tensor(net.context_features(np.asarray(tension, float)), dtype=torch.float32)
        dl = torch.as_tensor(dl_init, dtype=torch.float32)[None]
        best = float("nan")
        for _ in range(self.n_update):
            dl = dl.detach().requires_grad_(True)
            loss = loss_value(self.loss, net.predict_theta(th, ctx, dl), ref, dl, self.alpha_per_mm)[0]
            (g,) = torch.autograd.grad(loss, dl)
            with torch.no_grad():
                if self.step == "normalized":
                    direction = g / (torch.linalg.vector_norm(g) + 1e-12)
                else:  # paper: Δl[mm] ← Δl[mm] − γ[mm]·∂L/∂Δl[mm]  ⇔  Δl[m] ← Δl[m] − γ[m]·g[m]/1000
                    direction = g * 1e-3
                cands = dl - self._gammas[:, None] * direction
                losses = loss_value(self.loss, net.predict_theta(th, ctx, cands), ref, cands, self.alpha_per_mm)
                k = int(torch.argmin(losses))
                dl, best = cands[k : k + 1], float(losses[k])
        out = dl.detach().double().numpy()[0]
        if not np.all(np.isfinite(out)):
            from olfc.errors import OlfcError

            raise OlfcError("Type B optimisation produced NaN/inf Δl (network output is broken)")
        return out, best
