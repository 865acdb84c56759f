"""Shared pieces of the OLFC experiments: variants, learned controllers, baselines, curve stats.

Every OLFC experiment uses the same conventions: N_trial = 0 is the geometric feed-forward move
l_ref = h_geo(θ_ref) + offset for every controller (so all start equal and differ by feedback);
the BFC baseline is the geometric BFC (Type B before learning equals it by construction); the
networks are pretrained on geometric transitions (cached in `cache_dir`).
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.body import JOINT_LIMITS_DEG
from olfc.control import GeometricFeedback, TypeAController, TypeBController
from olfc.control.band_edge import BandEdgeController
from olfc.control.base import FeedbackController
from olfc.errors import ConfigError
from olfc.geometric import GeometricModel
from olfc.learning.online import OnlineConfig, OnlineLearner
from olfc.learning.pretraining import PretrainConfig, geometric_transitions, pretrained_network
from olfc.networks.transition import TransitionNetwork, TypeANetwork, TypeBNetwork
from olfc.protocol import ProtocolConfig, draw_starts, parse_target_deg, validate_target
from olfc.sim import SimulatedArm
from olfc.statics import LearnedStatics

__all__ = [
    "DEFAULT_LEARNED",
    "PAPER_VARIANTS",
    "VARIANTS",
    "VARIANT_DESCRIPTIONS",
    "ExperimentBase",
    "LearnedController",
    "Setup",
    "TargetExperiment",
    "bfc_controller",
    "first_below",
    "make_learned",
]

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


@dataclass
class LearnedController:
    """A learned controller, its network and its online learner."""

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
    """A fresh (pretrained, not yet online-trained) controller of `variant` with its learner."""
    if variant not in VARIANTS:
        raise ConfigError(f"unknown variant {variant!r}; choose from {VARIANTS}")
    if variant == "band_edge":
        statics = LearnedStatics(geo)
        controller = BandEdgeController(statics)
        controller.name = variant
        return LearnedController(variant, controller, None, statics)
    base = {"B_fallback": "B", "B_replay": "B", "B_first": "B", "B_local": "B", "B_trust": "B", "B_anchor": "B"}.get(
        variant, variant
    )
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


def bfc_controller(geo: GeometricModel) -> FeedbackController:
    """The BFC baseline of the OLFC experiments (geometric BFC)."""
    return GeometricFeedback(geo)


def first_below(curve, threshold: float) -> int | None:
    """First index where `curve` ≤ threshold, or None."""
    hit = np.flatnonzero(np.asarray(curve) <= threshold)
    return int(hit[0]) if hit.size else None


@dataclass(frozen=True)
class ExperimentBase:
    """Fields every OLFC experiment shares (CLI options are generated from them)."""

    seed: int = field(default=0, metadata={"help": "seed of starts, learning batches and noise"})
    body_seed: int = field(default=0, metadata={"help": "seed of the simulated body's manufacturing errors"})
    cache_dir: str = field(default="runs/cache", metadata={"help": "where pretrained networks are cached"})
    pretrain_samples: int = field(default=60000, metadata={"help": "geometric pretraining samples"})
    pretrain_epochs: int = field(default=150, metadata={"help": "geometric pretraining epochs"})

    def pretrain(self) -> PretrainConfig:
        return PretrainConfig(samples=self.pretrain_samples, epochs=self.pretrain_epochs)


@dataclass(frozen=True)
class TargetExperiment(ExperimentBase):
    """An experiment toward one θ_ref: learning on `n_learn` starts, evaluation on `n_eval` others."""

    target_deg: str = field(default="30,-30,30,-60,30", metadata={"help": "θ_ref 'S-r,S-p,S-y,E-p,E-y' [deg]"})
    n_learn: int = field(default=10, metadata={"help": "learning episodes (random starts), paper: 10"})
    n_eval: int = field(default=5, metadata={"help": "evaluation starts, paper: 5"})
    n_trial_eval: int = field(default=5, metadata={"help": "feedback steps per evaluation episode"})
    dither_deg: float = field(
        default=0.0,
        metadata={"help": "dithered settling after every command, first amplitude [deg] (0 = off, the paper's)"},
    )

    def __post_init__(self) -> None:
        parse_target_deg(self.target_deg)
        if not 0.0 <= self.dither_deg <= 30.0:
            raise ConfigError(f"--dither-deg must be within [0, 30] deg, got {self.dither_deg}")


@dataclass
class Setup:
    """A fresh arm, its geometric model, θ_ref [rad], the starts [rad] and the protocols."""

    arm: SimulatedArm  # or a DitheredBody around one
    geo: GeometricModel
    theta_ref: np.ndarray
    eval_starts: np.ndarray
    learn_starts: np.ndarray
    eval_proto: ProtocolConfig
    learn_proto: ProtocolConfig


def make_body(config: TargetExperiment, theta_ref: np.ndarray, **overrides) -> tuple[SimulatedArm, GeometricModel]:
    """A fresh simulated arm (`SimArmConfig` overrides allowed) and its geometric model; with `config.dither_deg`
    the arm is wrapped in a `DitheredBody` (Jacobian at θ_ref [rad])."""
    from olfc.control.dither import DitherConfig, DitheredBody
    from olfc.experiments.common import make_arm

    arm, geo = make_arm(config.body_seed, config.seed, **overrides)
    if config.dither_deg > 0:
        arm = DitheredBody(arm, geo, DitherConfig(amplitude=np.deg2rad(config.dither_deg)), theta_hint=theta_ref)
    return arm, geo


def setup(config: TargetExperiment, n_trial_learn: int = 5) -> Setup:
    """Arm, validated θ_ref and the seeded evaluation and learning starts (evaluation drawn first)."""
    theta_ref = validate_target(parse_target_deg(config.target_deg), np.deg2rad(JOINT_LIMITS_DEG))
    arm, geo = make_body(config, theta_ref)
    rng = np.random.default_rng(config.seed)
    eval_starts, learn_starts = draw_starts(rng, config.n_eval), draw_starts(rng, config.n_learn)
    return Setup(
        arm,
        geo,
        theta_ref,
        eval_starts,
        learn_starts,
        ProtocolConfig(n_trial_max=config.n_trial_eval, n_rand_max=config.n_eval),
        ProtocolConfig(n_trial_max=n_trial_learn, n_rand_max=config.n_learn),
    )
