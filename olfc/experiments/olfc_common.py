"""Shared pieces of the OLFC experiments: configs, setups, the BFC baseline, curve stats.

The named learned controllers live in `olfc.variants`.

Every OLFC experiment uses the same conventions: N_trial = 0 is the geometric feed-forward move
l_ref = h_geo(θ_ref) + offset for every controller (so all start equal and differ by feedback);
the BFC baseline is the geometric BFC (Type B before learning equals it by construction); the
networks are pretrained on geometric transitions (cached in `cache_dir`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from olfc.control import GeometricFeedback
from olfc.control.base import FeedbackController
from olfc.errors import ConfigError
from olfc.experiments.common import PAPER_TARGET_DEG, check_design, design_field, resolve_target_deg
from olfc.geometric import GeometricModel
from olfc.learning.pretraining import PretrainConfig
from olfc.protocol import ProtocolConfig, draw_starts, parse_target_deg, validate_target
from olfc.sim import SimulatedArm

__all__ = [
    "ExperimentBase",
    "Setup",
    "TargetExperiment",
    "bfc_controller",
    "first_below",
    "make_body",
    "setup",
]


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
    design: str = design_field()

    def __post_init__(self) -> None:
        check_design(self.design)

    def pretrain(self) -> PretrainConfig:
        return PretrainConfig(samples=self.pretrain_samples, epochs=self.pretrain_epochs)


@dataclass(frozen=True)
class TargetExperiment(ExperimentBase):
    """An experiment toward one θ_ref: learning on `n_learn` starts, evaluation on `n_eval` others."""

    target_deg: str = field(
        default=PAPER_TARGET_DEG,
        metadata={"help": "θ_ref, one angle per joint [deg] (default: the paper's θ_0; another design's θ_0 there)"},
    )
    n_learn: int = field(default=10, metadata={"help": "learning episodes (random starts), paper: 10"})
    n_eval: int = field(default=5, metadata={"help": "evaluation starts, paper: 5"})
    n_trial_eval: int = field(default=5, metadata={"help": "feedback steps per evaluation episode"})
    dither_deg: float = field(
        default=0.0,
        metadata={"help": "dithered settling after every command, first amplitude [deg] (0 = off, the paper's)"},
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "target_deg", resolve_target_deg(self.target_deg, self.design))
        parse_target_deg(self.target_deg, self.design)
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

    arm, geo = make_arm(config.body_seed, config.seed, config.design, **overrides)
    if config.dither_deg > 0:
        arm = DitheredBody(arm, geo, DitherConfig(amplitude=np.deg2rad(config.dither_deg)), theta_hint=theta_ref)
    return arm, geo


def setup(config: TargetExperiment, n_trial_learn: int = 5) -> Setup:
    """Arm, validated θ_ref and the seeded evaluation and learning starts (evaluation drawn first)."""
    design = check_design(config.design)
    theta_ref = validate_target(parse_target_deg(config.target_deg, design), design.joint_limits, design.joint_names)
    arm, geo = make_body(config, theta_ref)
    rng = np.random.default_rng(config.seed)
    box = design.start_range_deg
    eval_starts, learn_starts = draw_starts(rng, config.n_eval, box), draw_starts(rng, config.n_learn, box)
    return Setup(
        arm,
        geo,
        theta_ref,
        eval_starts,
        learn_starts,
        ProtocolConfig(n_trial_max=config.n_trial_eval, n_rand_max=config.n_eval),
        ProtocolConfig(n_trial_max=n_trial_learn, n_rand_max=config.n_learn),
    )
