"""Losses of the Type B input optimisation (paper eq. 4–6), on torch tensors.

θ_pred, θ_ref in rad, Δl in m. The paper's α = 0.0003 is in its units (rad per mm of Δl), i.e.
α = 0.3 rad/m here: L1 = L0 + 0.3·‖Δl[m]‖₂ equals the paper's L0 + 0.0003·‖Δl[mm]‖₂.
"""

from __future__ import annotations

import torch

from olfc.errors import ConfigError

__all__ = ["ALPHA_PAPER_PER_MM", "LOSSES", "loss_value"]

#: The paper's α [rad/mm].
ALPHA_PAPER_PER_MM = 0.0003
LOSSES = ("L0", "L1", "L2")


def loss_value(
    name: str,
    theta_pred: torch.Tensor,
    theta_ref: torch.Tensor,
    delta: torch.Tensor,
    alpha_per_mm: float = ALPHA_PAPER_PER_MM,
) -> torch.Tensor:
    """Loss per row: θ_pred (K, J), θ_ref (J,), Δl (K, M) [m] → (K,).

    L0 = ‖θ_pred − θ_ref‖₂; L1 = L0 + α‖Δl‖₂ (least length change); L2 = L0 + α‖min(Δl, 0)‖₂ (only
    contracting muscles are penalised).
    """
    l0 = torch.linalg.vector_norm(theta_pred - theta_ref, dim=-1)
    alpha = alpha_per_mm * 1e3  # rad/m
    if name == "L0":
        return l0
    if name == "L1":
        return l0 + alpha * torch.linalg.vector_norm(delta, dim=-1)
    if name == "L2":
        return l0 + alpha * torch.linalg.vector_norm(torch.clamp(delta, max=0.0), dim=-1)
    raise ConfigError(f"unknown loss {name!r}; choose one of {LOSSES}")
