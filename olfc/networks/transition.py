"""Transition networks of OLFC: Type A Δl = h_A(θ_cur, θ_ref) and Type B θ_ref = h_B(θ_cur, Δl).

Both learn the same thing from the same samples, a transition (θ, θ', Δl, f): the body at rest at
θ under tensions f, commanded l_ref ← l_ref + Δl, came to rest at θ'. Type A maps the transition's
two postures to the length change; Type B maps a posture and a length change to where the body
goes. Type B variants (beyond the paper) add a context input — the tensions f (the friction state
shows in them) or the taut/slack mask from f — or predict the change θ' − θ instead of θ'.

Networks are `ScaledMLP`s (paper: 5 layers in, 40, 20, 20, out, Sigmoid) in SI units: θ [rad],
Δl [m], f [N]. Their sizes come from the design they belong to (J joints, M muscles): Type A maps
2J → M, Type B J + M (+ M context) → J; a checkpoint stores the design and loads on it only.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from olfc.design import Design, get_design
from olfc.errors import OlfcError
from olfc.networks.checkpoint import CheckpointError, load_network, save_network
from olfc.networks.mlp import ScaledMLP

__all__ = ["CONTEXTS", "TransitionBatch", "TransitionNetwork", "TypeANetwork", "TypeBNetwork", "network_from_kind"]

#: Context inputs a Type B network can take besides θ and Δl.
CONTEXTS = ("none", "tension", "slack")
_SLACK_N = 1.0  # a muscle below this tension counts as slack [N]


@dataclass(frozen=True)
class TransitionBatch:
    """Transitions as arrays: θ (N, J) [rad], θ' (N, J) [rad], Δl (N, M) [m], f (N, M) [N]."""

    theta: np.ndarray
    theta_next: np.ndarray
    delta_length: np.ndarray
    tension: np.ndarray

    def __len__(self) -> int:
        return len(self.theta)

    def take(self, idx: np.ndarray) -> TransitionBatch:
        return TransitionBatch(self.theta[idx], self.theta_next[idx], self.delta_length[idx], self.tension[idx])

    @staticmethod
    def concat(batches: list[TransitionBatch]) -> TransitionBatch:
        return TransitionBatch(
            *(
                np.concatenate([getattr(b, k) for b in batches])
                for k in ("theta", "theta_next", "delta_length", "tension")
            )
        )


class TransitionNetwork(ABC):
    """A network learning transitions for one design; subclasses define inputs and targets."""

    kind: str

    def __init__(self, mlp: ScaledMLP, lr: float = 3e-3, design: Design | str | None = None) -> None:
        self.design = get_design(design)
        self.n_joints, self.n_muscles = self.design.n_joints, self.design.n_muscles
        self.mlp = mlp
        self.lr = lr
        self.optimizer = torch.optim.Adam(self.mlp.parameters(), lr=lr)
        self._numpy = None  # cached NumPy copy of the weights, dropped by every training step

    def numpy_params(self):
        """A cached float64 NumPy copy of the weights (`ScaledMLP.numpy_params`); `train_steps` refreshes it."""
        if self._numpy is None:
            self._numpy = self.mlp.numpy_params()
        return self._numpy

    def __repr__(self) -> str:
        return f"{type(self).__name__}(kind={self.kind!r}, {self.mlp!r})"

    @abstractmethod
    def inputs_targets(self, batch: TransitionBatch) -> tuple[np.ndarray, np.ndarray]:
        """Network inputs (N, n_in) and targets (N, n_out) of a batch, physical units."""

    @abstractmethod
    def target_from_output(self, batch: TransitionBatch, output: np.ndarray) -> TransitionBatch:
        """The batch with its target field replaced by the network's output (for N_const samples)."""

    def predict_batch(self, batch: TransitionBatch) -> np.ndarray:
        x, _ = self.inputs_targets(batch)
        with torch.no_grad():
            out = self.mlp(torch.as_tensor(x, dtype=torch.float32)).double().numpy()
        if not np.all(np.isfinite(out)):
            raise OlfcError(f"the {self.kind} network produced NaN/inf; its weights or inputs are broken")
        return out

    def train_steps(self, batch: TransitionBatch, epochs: int) -> float:
        """`epochs` Adam steps on the whole batch (MSE on scaled targets); returns the last loss."""
        x, y = self.inputs_targets(batch)
        xt = torch.as_tensor(x, dtype=torch.float32)
        yt = self.mlp.scale_target(torch.as_tensor(y, dtype=torch.float32))
        loss_value = float("nan")
        self._numpy = None
        for _ in range(epochs):
            loss = torch.mean((self.mlp.forward_scaled(xt) - yt) ** 2)
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            loss_value = float(loss.detach())
        return loss_value

    def save(self, path: Path, extra: dict | None = None) -> Path:
        return save_network(self.mlp, path, self.kind, {**self.describe(), **(extra or {})}, self.design)

    def describe(self) -> dict:
        return {}


class TypeANetwork(TransitionNetwork):
    """Type A: Δl = h_A(θ_cur, θ_ref), 2J → M (10 → 10 for the default design)."""

    kind = "A"

    def __init__(self, mlp: ScaledMLP, lr: float = 3e-3, design: Design | str | None = None) -> None:
        super().__init__(mlp, lr, design)
        n_in, n_out = 2 * self.n_joints, self.n_muscles
        if (mlp.n_in, mlp.n_out) != (n_in, n_out):
            raise OlfcError(
                f"a Type A network of design {self.design.sizes()} needs {n_in} inputs and {n_out} outputs, "
                f"the MLP has {mlp.n_in} and {mlp.n_out}"
            )

    @classmethod
    def create(cls, hidden=(40, 20, 20), lr: float = 3e-3, design: Design | str | None = None) -> TypeANetwork:
        d = get_design(design)
        return cls(ScaledMLP(2 * d.n_joints, d.n_muscles, hidden), lr, d)

    def inputs_targets(self, batch):
        return np.concatenate([batch.theta, batch.theta_next], axis=1), batch.delta_length

    def target_from_output(self, batch, output):
        return TransitionBatch(batch.theta, batch.theta_next, output, batch.tension)

    def delta_length(self, theta_cur: np.ndarray, theta_ref: np.ndarray) -> np.ndarray:
        """Δl [m], (M,)."""
        zero = np.zeros((1, self.n_muscles))
        b = TransitionBatch(theta_cur[None], theta_ref[None], zero, zero)
        return self.predict_batch(b)[0]


class TypeBNetwork(TransitionNetwork):
    """Type B: θ' = h_B(θ_cur, [context,] Δl), (J + M | J + 2M) → J ((15 | 25) → 5 for the default design).

    Args:
        context: "none" (the paper), "tension" (f as input) or "slack" (taut/slack mask from f).
        residual: predict θ' − θ and add θ (a variant) instead of θ' itself.
    """

    kind = "B"

    def __init__(
        self,
        mlp: ScaledMLP,
        lr: float = 3e-3,
        context: str = "none",
        residual: bool = False,
        design: Design | str | None = None,
    ) -> None:
        if context not in CONTEXTS:
            raise OlfcError(f"Type B context must be one of {CONTEXTS}, got {context!r}")
        super().__init__(mlp, lr, design)
        n_in = self.type_b_inputs(self.design, context)
        if (mlp.n_in, mlp.n_out) != (n_in, self.n_joints):
            raise OlfcError(
                f"a Type B network of design {self.design.sizes()} with context {context!r} needs {n_in} inputs "
                f"and {self.n_joints} outputs, the MLP has {mlp.n_in} and {mlp.n_out}"
            )
        self.context = context
        self.residual = residual

    @staticmethod
    def type_b_inputs(design: Design, context: str) -> int:
        """Input width: θ (J), Δl (M) and the context (M, or none)."""
        return design.n_joints + design.n_muscles * (1 if context == "none" else 2)

    @classmethod
    def create(
        cls,
        hidden=(40, 20, 20),
        lr: float = 3e-3,
        context: str = "none",
        residual: bool = False,
        design: Design | str | None = None,
    ):
        d = get_design(design)
        return cls(ScaledMLP(cls.type_b_inputs(d, context), d.n_joints, hidden), lr, context, residual, d)

    def describe(self) -> dict:
        return {"context": self.context, "residual": self.residual}

    def context_features(self, tension: np.ndarray) -> np.ndarray:
        if self.context == "tension":
            return tension
        if self.context == "slack":
            return (tension < _SLACK_N).astype(float)
        return tension[..., :0]

    def inputs_targets(self, batch):
        x = np.concatenate([batch.theta, self.context_features(batch.tension), batch.delta_length], axis=1)
        y = batch.theta_next - batch.theta if self.residual else batch.theta_next
        return x, y

    def target_from_output(self, batch, output):
        theta_next = batch.theta + output if self.residual else output
        return TransitionBatch(batch.theta, theta_next, batch.delta_length, batch.tension)

    def predict_theta(self, theta_cur: torch.Tensor, context: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
        """Differentiable θ' for a batch of Δl (K, M) [m] at one θ_cur (J,), context (c,)."""
        k = delta.shape[0]
        x = torch.cat([theta_cur.expand(k, self.n_joints), context.expand(k, context.shape[-1]), delta], dim=1)
        out = self.mlp(x)
        return theta_cur + out if self.residual else out


def network_from_kind(
    kind: str, meta_extra: dict, mlp: ScaledMLP, lr: float, design: Design | str | None = None
) -> TransitionNetwork:
    """Rebuild a network of `kind` ("A" | "B") of `design` from a loaded MLP and its checkpoint extras."""
    if not isinstance(meta_extra, dict):
        raise OlfcError(f"network extras must be a dict, got {meta_extra!r}")
    if kind == "A":
        return TypeANetwork(mlp, lr, design)
    if kind == "B":
        residual = meta_extra.get("residual", False)
        if not isinstance(residual, bool):
            raise OlfcError(f"Type B 'residual' must be true or false, got {residual!r}")
        return TypeBNetwork(mlp, lr, meta_extra.get("context", "none"), residual, design)
    raise OlfcError(f"unknown transition network kind {kind!r}; choose 'A' or 'B'")


def load_transition_network(
    path: Path, kind: str, lr: float = 3e-3, design: Design | str | None = None
) -> TransitionNetwork:
    """Load a checkpoint saved by `TransitionNetwork.save` for `design` (validated, see `load_network`)."""
    mlp, meta = load_network(path, kind, design)
    try:
        return network_from_kind(kind, meta["extra"], mlp, lr, design)
    except CheckpointError:
        raise
    except OlfcError as exc:
        raise CheckpointError(f"checkpoint {Path(path).with_suffix('.json')}: {exc}") from exc
