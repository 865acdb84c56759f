"""Shared pieces of the OLFC experiments: variants, learned controllers, baselines, curve stats.

Every OLFC experiment uses the same conventions: N_trial = 0 is the geometric feed-forward move
l_ref = h_geo(θ_ref) + offset for every controller (so all start equal and differ by feedback);
the BFC baseline is the geometric BFC (Type B before learning equals it by construction); the
networks are pretrained on geometric transitions (cached in `cache_dir`).
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from olfc.control import GeometricFeedback, TypeAController, TypeBController
from olfc.control.base import FeedbackController
from olfc.errors import ConfigError
from olfc.geometric import GeometricModel
from olfc.learning.online import OnlineConfig, OnlineLearner
from olfc.learning.pretraining import PretrainConfig, geometric_transitions, pretrained_network
from olfc.networks.transition import TransitionNetwork, TypeANetwork, TypeBNetwork

__all__ = [
    "PAPER_VARIANTS",
    "VARIANTS",
    "VARIANT_DESCRIPTIONS",
    "LearnedController",
    "bfc_controller",
    "first_below",
    "make_learned",
]

PAPER_VARIANTS = ("A", "B")
VARIANTS = ("A", "B", "B_tension", "B_slack", "B_delta", "B_fallback", "B_replay", "B_first", "B_local")
VARIANT_DESCRIPTIONS = {
    "A": "paper Type A: Δl = h_A(θ_cur, θ_ref)",
    "B": "paper Type B: θ_ref = h_B(θ_cur, Δl), input optimisation with L0",
    "B_tension": "Type B with the tensions f_cur as extra input (friction state shows in f)",
    "B_slack": "Type B with the taut/slack mask (f_cur < 1 N) as extra input",
    "B_delta": "Type B predicting the change θ' − θ instead of θ'",
    "B_fallback": "Type B that takes the BFC step when the measured error stalled (> 0.8 × previous)",
    "B_replay": "Type B with 10× the paper's epochs per online update (30 instead of 3)",
    "B_first": "Type B for the first feedback trial of an episode, then the BFC step",
    "B_local": "Type B pretrained on local steps, Δθ ~ N(0, 0.15 rad) instead of 0.5 (5x more precise for small Δl)",
}


@dataclass
class LearnedController:
    """A learned controller, its network and its online learner."""

    variant: str
    controller: FeedbackController
    network: TransitionNetwork
    learner: OnlineLearner


def make_learned(
    variant: str,
    geo: GeometricModel,
    cache_dir: Path | None,
    seed: int = 0,
    loss: str = "L0",
    noise_m: float = 0.0,
    pretrain: PretrainConfig = PretrainConfig(),
    progress: bool = False,
    store_path: Path | None = None,
) -> LearnedController:
    """A fresh (pretrained, not yet online-trained) controller of `variant` with its learner."""
    if variant not in VARIANTS:
        raise ConfigError(f"unknown variant {variant!r}; choose from {VARIANTS}")
    base = {"B_fallback": "B", "B_replay": "B", "B_first": "B", "B_local": "B"}.get(variant, variant)
    if variant == "B_local":
        pretrain = dataclasses.replace(pretrain, sigma_rad=0.15)
    network = copy.deepcopy(pretrained_network(base, geo, pretrain, seed=0, cache_dir=cache_dir, progress=progress))
    network.optimizer = type(network.optimizer)(network.mlp.parameters(), lr=pretrain.online_lr)
    online = OnlineConfig(noise_m=noise_m, epochs_scale=10 if variant == "B_replay" else 1)
    pool = geometric_transitions(geo, 2000, pretrain, seed + 101)
    learner = OnlineLearner(network, pool, online, rng=seed + 202, store_path=store_path)
    if isinstance(network, TypeANetwork):
        controller: FeedbackController = TypeAController(network)
    else:
        assert isinstance(network, TypeBNetwork)
        controller = TypeBController(
            network,
            geo,
            loss=loss,
            fallback_on_stall=variant == "B_fallback",
            learned_trials=1 if variant == "B_first" else None,
        )
    controller.name = variant
    return LearnedController(variant, controller, network, learner)


def bfc_controller(geo: GeometricModel) -> FeedbackController:
    """The BFC baseline of the OLFC experiments (geometric BFC)."""
    return GeometricFeedback(geo)


def first_below(curve, threshold: float) -> int | None:
    """First index where `curve` ≤ threshold, or None."""
    hit = np.flatnonzero(np.asarray(curve) <= threshold)
    return int(hit[0]) if hit.size else None
