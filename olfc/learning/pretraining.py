"""Initial training of the transition networks from the geometric model (paper Sec. III-B).

Samples: θ uniform in the start box widened by `margin_deg`; θ' = θ + Δθ with Δθ ~ N(0, 0.5 rad)
per joint, resampled until θ' lies inside the joint limits; Δl = h_geo(θ') − h_geo(θ). The
tension input of context variants is drawn uniform in `tension_range_N` (the geometric model knows
no tension, so the pretrained network learns to ignore it). Units: rad, m, N.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from olfc.design import Design
from olfc.geometric import GeometricModel
from olfc.networks.checkpoint import load_cached
from olfc.networks.mlp import fit
from olfc.networks.transition import (
    TransitionBatch,
    TransitionNetwork,
    TypeANetwork,
    TypeBNetwork,
    load_transition_network,
)
from olfc.validation import check_int, check_number, check_range_pair, check_sizes

__all__ = ["PretrainConfig", "geometric_transitions", "make_network", "pretrained_network"]


@dataclass(frozen=True)
class PretrainConfig:
    """Geometric pretraining of the transition networks.

    Attributes:
        samples: dataset size; epochs, lr, batch_size: Adam with cosine decay.
        sigma_rad: std of Δθ per joint [rad] (paper: 0.5).
        margin_deg: widening of the start box for θ [deg].
        tension_range_N: range of the (ignored) tension inputs [N].
        hidden: hidden widths (paper: 40, 20, 20).
        online_lr: Adam learning rate of the online updates afterwards.
    """

    samples: int = 60000
    epochs: int = 150
    lr: float = 1e-2
    batch_size: int = 512
    sigma_rad: float = 0.5
    margin_deg: float = 15.0
    tension_range_N: tuple[float, float] = (0.0, 300.0)
    hidden: tuple[int, ...] = (40, 20, 20)
    online_lr: float = 3e-3

    def __post_init__(self) -> None:
        check_int("PretrainConfig", "samples", self.samples, 1)
        check_int("PretrainConfig", "epochs", self.epochs, 1)
        check_int("PretrainConfig", "batch_size", self.batch_size, 1)
        for name in ("lr", "online_lr", "sigma_rad"):
            check_number("PretrainConfig", name, getattr(self, name), 0.0, 10.0, open_lo=True)
        check_number("PretrainConfig", "margin_deg", self.margin_deg, 0.0, 90.0)
        check_range_pair("PretrainConfig", "tension_range_N", self.tension_range_N, 0.0)
        check_sizes("PretrainConfig", "hidden", self.hidden)


def geometric_transitions(geo: GeometricModel, n: int, config: PretrainConfig, seed: int) -> TransitionBatch:
    """`n` geometric transitions (see the module docstring)."""
    rng = np.random.default_rng(seed)
    design = geo.design
    box = np.deg2rad(design.start_range_deg + np.array([-config.margin_deg, config.margin_deg]))
    lim = np.deg2rad(design.joint_limits_deg)
    box = np.stack([np.maximum(box[:, 0], lim[:, 0]), np.minimum(box[:, 1], lim[:, 1])], axis=1)
    theta = rng.uniform(box[:, 0], box[:, 1], size=(n, design.n_joints))
    theta_next = theta + rng.normal(0.0, config.sigma_rad, size=(n, design.n_joints))
    for _ in range(100):
        bad = (theta_next < lim[:, 0]) | (theta_next > lim[:, 1])
        if not bad.any():
            break
        theta_next[bad] = theta[bad] + rng.normal(0.0, config.sigma_rad, size=int(bad.sum()))
    theta_next = np.clip(theta_next, lim[:, 0], lim[:, 1])
    delta = geo.lengths(theta_next) - geo.lengths(theta)
    tension = rng.uniform(*config.tension_range_N, size=(n, design.n_muscles))
    return TransitionBatch(theta, theta_next, delta, tension)


def make_network(variant: str, config: PretrainConfig, design: Design | str | None = None) -> TransitionNetwork:
    """An untrained network of `design` (None: the default) for a variant name: 'A', 'B', 'B_tension', 'B_slack',
    'B_delta'."""
    if variant == "A":
        return TypeANetwork.create(config.hidden, config.online_lr, design=design)
    context = {"B_tension": "tension", "B_slack": "slack"}.get(variant, "none")
    return TypeBNetwork.create(config.hidden, config.online_lr, context, residual=variant == "B_delta", design=design)


def pretrained_network(
    variant: str,
    geo: GeometricModel,
    config: PretrainConfig = PretrainConfig(),
    seed: int = 0,
    cache_dir: Path | None = None,
    progress: bool = False,
) -> TransitionNetwork:
    """Pretrain (or load from `cache_dir`) the network of `variant` on geometric transitions.

    The geometric model's lengths differences do not depend on its zero offset, so one cached
    network serves every body of the same design. The cache key includes torch's intra-op thread count:
    fits with different counts differ in the last bits, and the stamp task (which runs on one thread for
    repeatability) must not load a network fitted with another count.
    """
    torch.manual_seed(seed)  # the initial weights too: otherwise they depend on what ran before in the process
    net = make_network(variant, config, geo.design)
    cache = None
    if cache_dir is not None:
        design = hashlib.sha256(geo.design.mjcf.read_bytes()).hexdigest()
        tag = repr((variant, asdict(config), seed, design, torch.get_num_threads(), "seeded-init"))
        cache = Path(cache_dir) / f"pretrained_{variant}_{hashlib.sha256(tag.encode()).hexdigest()[:12]}.pt"
        cached = load_cached(cache, lambda p: load_transition_network(p, net.kind, config.online_lr, geo.design))
        if cached is not None:
            return cached
    data = geometric_transitions(geo, config.samples, config, seed)
    x, y = net.inputs_targets(data)
    net.mlp.set_scaling(x, y)
    torch.manual_seed(seed)
    fit(net.mlp, x, y, config.epochs, config.lr, config.batch_size, seed, progress, f"pretraining {variant}")
    net.optimizer = torch.optim.Adam(net.mlp.parameters(), lr=config.online_lr)
    if cache is not None:
        net.save(cache, {"variant": variant})
    return net
