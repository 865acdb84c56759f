"""Fully connected network with scaled inputs and outputs (the paper's building block).

Inputs are standardised with fixed means/stds and outputs de-standardised, both stored as buffers
so a checkpoint carries them; the network itself sees O(1) numbers while callers use SI units.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

__all__ = ["NumpyMLP", "PrefixedMLP", "ScaledMLP", "fit"]


class ScaledMLP(nn.Module):
    """y = out_std · f((x − in_mean) / in_std) + out_mean, f = Linear/Sigmoid stack.

    Args:
        n_in, n_out: input and output sizes.
        hidden: hidden layer widths (paper: (40, 20, 20) → 5 layers in all).
        in_mean, in_std, out_mean, out_std: scaling, shape (n_in,) / (n_out,); std must be > 0.
    """

    def __init__(
        self,
        n_in: int,
        n_out: int,
        hidden: Sequence[int] = (40, 20, 20),
        in_mean: np.ndarray | None = None,
        in_std: np.ndarray | None = None,
        out_mean: np.ndarray | None = None,
        out_std: np.ndarray | None = None,
    ) -> None:
        super().__init__()
        self.n_in, self.n_out, self.hidden = n_in, n_out, tuple(int(h) for h in hidden)
        layers: list[nn.Module] = []
        width = n_in
        for h in self.hidden:
            layers += [nn.Linear(width, h), nn.Sigmoid()]
            width = h
        layers.append(nn.Linear(width, n_out))
        self.net = nn.Sequential(*layers)

        def buf(v, n, fill):
            return torch.as_tensor(np.full(n, fill) if v is None else np.asarray(v), dtype=torch.float32)

        self.register_buffer("in_mean", buf(in_mean, n_in, 0.0))
        self.register_buffer("in_std", buf(in_std, n_in, 1.0))
        self.register_buffer("out_mean", buf(out_mean, n_out, 0.0))
        self.register_buffer("out_std", buf(out_std, n_out, 1.0))

    def __repr__(self) -> str:
        return f"ScaledMLP({self.n_in} -> {self.hidden} -> {self.n_out}, Sigmoid)"

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x in physical units (…, n_in) → y in physical units (…, n_out)."""
        return self.net((x - self.in_mean) / self.in_std) * self.out_std + self.out_mean

    def forward_scaled(self, x: torch.Tensor) -> torch.Tensor:
        """Network output before de-standardisation (used by the training loss)."""
        return self.net((x - self.in_mean) / self.in_std)

    def scale_target(self, y: torch.Tensor) -> torch.Tensor:
        """Standardise targets the same way the outputs are."""
        return (y - self.out_mean) / self.out_std

    def numpy_params(self) -> NumpyMLP:
        """A float64 NumPy copy of the weights for fast small-batch evaluation (see `NumpyMLP`)."""
        linears = [m for m in self.net if isinstance(m, nn.Linear)]
        return NumpyMLP(
            [m.weight.detach().double().numpy() for m in linears],
            [m.bias.detach().double().numpy() for m in linears],
            *(getattr(self, k).double().numpy() for k in ("in_mean", "in_std", "out_mean", "out_std")),
        )

    def set_scaling(self, x: np.ndarray, y: np.ndarray) -> None:
        """Fit input/output scaling to data x (N, n_in), y (N, n_out)."""
        for name, v in (("in", x), ("out", y)):
            mean = torch.as_tensor(np.mean(v, axis=0), dtype=torch.float32)
            std = torch.as_tensor(np.maximum(np.std(v, axis=0), 1e-6), dtype=torch.float32)
            getattr(self, f"{name}_mean").copy_(mean)
            getattr(self, f"{name}_std").copy_(std)


def fit(
    model: ScaledMLP,
    x: np.ndarray,
    y: np.ndarray,
    epochs: int,
    lr: float = 3e-3,
    batch_size: int = 256,
    seed: int = 0,
    progress: bool = False,
    desc: str = "training",
) -> float:
    """Adam + MSE on scaled targets with cosine learning-rate decay; returns the final train MSE."""
    from tqdm import tqdm

    gen = torch.Generator().manual_seed(seed)
    xt = torch.as_tensor(x, dtype=torch.float32)
    yt = model.scale_target(torch.as_tensor(y, dtype=torch.float32))
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, epochs))
    loss_value = float("nan")
    for _ in tqdm(range(epochs), desc=desc, disable=not progress, leave=False):
        perm = torch.randperm(len(xt), generator=gen)
        for i in range(0, len(xt), batch_size):
            idx = perm[i : i + batch_size]
            loss = torch.mean((model.forward_scaled(xt[idx]) - yt[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            loss_value = float(loss.detach())
        sched.step()
    return loss_value


class NumpyMLP:
    """The same function as a `ScaledMLP` in NumPy float64, with a hand-written input gradient.

    For tiny batches (the Type B line search evaluates 1 + 10 inputs per round) NumPy is several
    times faster than torch's autograd; tests check both against finite differences.
    """

    def __init__(self, weights, biases, in_mean, in_std, out_mean, out_std) -> None:
        self.weights, self.biases = weights, biases
        self.in_mean, self.in_std, self.out_mean, self.out_std = in_mean, in_std, out_mean, out_std

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """y (K, n_out) for x (K, n_in) in physical units, and the hidden activations."""
        h = (x - self.in_mean) / self.in_std
        acts = []
        for W, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = 1.0 / (1.0 + np.exp(-(h @ W.T + b)))
            acts.append(h)
        out = h @ self.weights[-1].T + self.biases[-1]
        return out * self.out_std + self.out_mean, acts

    def input_gradient(self, acts: list[np.ndarray], grad_y: np.ndarray) -> np.ndarray:
        """∂(Σ grad_y · y)/∂x (K, n_in) given the activations of `forward` and ∂L/∂y (K, n_out)."""
        g = (grad_y * self.out_std) @ self.weights[-1]
        for W, h in zip(reversed(self.weights[:-1]), reversed(acts), strict=True):
            g = (g * h * (1.0 - h)) @ W
        return g / self.in_std


class PrefixedMLP:
    """A `NumpyMLP` with the first inputs fixed (e.g. θ_cur and context): only the last ones (Δl) vary.

    The fixed part of the first layer is folded into its bias once, so each evaluation multiplies only
    the varying inputs. `forward(z)` and `input_gradient` work on the varying inputs z (K, n_var).
    """

    def __init__(self, mlp: NumpyMLP, prefix: np.ndarray) -> None:
        n = len(prefix)
        W1, b1 = mlp.weights[0], mlp.biases[0]
        scaled_prefix = (np.asarray(prefix, float) - mlp.in_mean[:n]) / mlp.in_std[:n]
        self.W = W1[:, n:] / mlp.in_std[n:]  # acts on raw varying inputs
        self.c = b1 + W1[:, :n] @ scaled_prefix - self.W @ mlp.in_mean[n:]
        self.mlp = mlp

    def forward(self, z: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """y (K, n_out) in physical units and the hidden activations, for varying inputs z (K, n_var)."""
        m = self.mlp
        h = 1.0 / (1.0 + np.exp(-(z @ self.W.T + self.c)))
        acts = [h]
        for W, b in zip(m.weights[1:-1], m.biases[1:-1], strict=True):
            h = 1.0 / (1.0 + np.exp(-(h @ W.T + b)))
            acts.append(h)
        return (h @ m.weights[-1].T + m.biases[-1]) * m.out_std + m.out_mean, acts

    def input_gradient(self, acts: list[np.ndarray], grad_y: np.ndarray) -> np.ndarray:
        """∂(Σ grad_y · y)/∂z (K, n_var)."""
        m = self.mlp
        g = (grad_y * m.out_std) @ m.weights[-1]
        for W, h in zip(reversed(m.weights[1:-1]), reversed(acts[1:]), strict=True):
            g = (g * h * (1.0 - h)) @ W
        return (g * acts[0] * (1.0 - acts[0])) @ self.W
