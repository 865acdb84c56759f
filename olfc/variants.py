"""The registry of named learned controllers (the paper's Type A and Type B, their variants, band-edge).

One door for every user of a learned controller: the experiments and the stamp task ask
`make_learned(name, ...)` for a fresh controller with its learner, and read the names from `VARIANTS`.
Units: SI (m, rad, N); `noise_m` [m].
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from pathlib import Path

from olfc.control import TypeAController, TypeBController
from olfc.control.band_edge import BandEdgeController
from olfc.control.base import FeedbackController
from olfc.errors import ConfigError
from olfc.geometric import GeometricModel
from olfc.learning.online import OnlineConfig, OnlineLearner
from olfc.learning.pretraining import PretrainConfig, geometric_transitions, pretrained_network
from olfc.networks.transition import TransitionNetwork, TypeANetwork, TypeBNetwork
from olfc.protocol import ProtocolConfig
from olfc.statics import LearnedStatics

__all__ = [
    "DEFAULT_LEARNED",
    "PAPER_VARIANTS",
    "TYPE_B_VARIANTS",
    "VARIANTS",
    "VARIANT_DESCRIPTIONS",
    "LearnedController",
    "make_learned",
]

#: The two learned structures of the paper.
PAPER_VARIANTS = ("A", "B")
#: The learned controller this package recommends (shown as the "best learned" row).
DEFAULT_LEARNED = "band_edge"
VARIANTS = (
    "band_edge",
    "A",
    "B",
    "B_tension",
    "B_slack",
    "B_delta",
    "B_fallback",
    "B_replay",
    "B_first",
    "B_local",
    "B_trust",
    "B_anchor",
)
#: The variants built on a Type B network (what the stamp task can run).
TYPE_B_VARIANTS = tuple(v for v in VARIANTS if v not in ("A", "band_edge"))
VARIANT_DESCRIPTIONS = {
    "band_edge": "band-edge feedback: quasi-static design model (muscle Jacobian, wire law, gravity) with learned "
    "friction-band edges and length corrections; aims each joint at its band edge at θ_ref",
    "A": "paper Type A: Δl = h_A(θ_cur, θ_ref)",
    "B": "paper Type B: θ_ref = h_B(θ_cur, Δl), input optimisation with L0",
    "B_tension": "Type B with the tensions f_cur as extra input (friction state shows in f)",
    "B_slack": "Type B with the taut/slack mask (f_cur < 1 N) as extra input",
    "B_delta": "Type B predicting the change θ' − θ instead of θ'",
    "B_fallback": "Type B that takes the BFC step when the measured error stalled (> 0.8 × previous)",
    "B_replay": "Type B with 10× the paper's epochs per online update (30 instead of 3)",
    "B_first": "Type B for the first feedback trial of an episode, then the BFC step",
    "B_local": "Type B pretrained on local steps, Δθ ~ N(0, 0.15 rad) instead of 0.5 (5x more precise for small Δl)",
    "B_trust": "B_local whose Δl stays within 3 mm (‖·‖₂) of the BFC step: learning corrects BFC, never replaces it",
    "B_anchor": "Type B solved for the predicted change h_B(θ, Δl) − h_B(θ, 0) = θ_ref − θ (zero command, zero motion)",
}
#: Variants that share the pretrained network of another one.
_BASE_NETWORK = {"B_fallback": "B", "B_replay": "B", "B_first": "B", "B_local": "B", "B_trust": "B", "B_anchor": "B"}


@dataclass
class LearnedController:
    """A learned controller, its network (None for band-edge) and its online learner."""

    variant: str
    controller: FeedbackController
    network: TransitionNetwork | None
    learner: OnlineLearner | LearnedStatics

    def learn(self, body, theta_ref, starts, feedforward, proto: ProtocolConfig, progress=False, desc="learning"):
        """Graph_raw with online learning on (one episode per start), then freeze the learner; returns the graph."""
        from olfc.protocol import run_graph

        graph = run_graph(
            body, self.controller, theta_ref, starts, feedforward, proto, self.learner, progress=progress, desc=desc
        )
        self.learner.frozen = True
        return graph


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
    """A fresh (pretrained, not yet online-trained) controller of `variant` with its learner.

    Networks are pretrained on geometric transitions (cached in `cache_dir`); `noise_m` [m] is the online
    learner's label noise; `store_path` persists the learned samples (None: in memory only).
    """
    if variant not in VARIANTS:
        raise ConfigError(f"unknown variant {variant!r}; choose from {VARIANTS}")
    if variant == "band_edge":
        statics = LearnedStatics(geo)
        controller = BandEdgeController(statics)
        controller.name = variant
        return LearnedController(variant, controller, None, statics)
    base = _BASE_NETWORK.get(variant, variant)
    if variant in ("B_local", "B_trust"):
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
            trust_radius=0.003 if variant == "B_trust" else None,
            anchor_zero=variant == "B_anchor",
        )
    controller.name = variant
    return LearnedController(variant, controller, network, learner)
