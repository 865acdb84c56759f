"""Pieces shared by experiments: the design option, building the body, the models and the self-body JMM."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.design import DEFAULT_DESIGN, Design, designs, get_design
from olfc.errors import ConfigError, OlfcError
from olfc.geometric import GeometricModel
from olfc.learning.self_body import SelfBodyData, collect_self_body_data
from olfc.networks.jmm import JMMConfig, JointMuscleMap, geometric_dataset
from olfc.protocol import draw_starts
from olfc.sim import SimArmConfig, SimulatedArm
from olfc.sim.muscle import WireLaw

__all__ = [
    "PAPER_TARGET_DEG",
    "SelfBodyJMM",
    "build_self_body_jmm",
    "check_design",
    "design_field",
    "make_arm",
    "resolve_target_deg",
]

#: The paper's θ_0 as the `--target-deg` default text [deg] (the default design's reference posture).
PAPER_TARGET_DEG = "30,-30,30,-60,30"


def design_field():
    """The `--design` option every experiment shares."""
    return field(
        default=DEFAULT_DESIGN,
        metadata={"help": f"the arm's design: one of {','.join(designs())} or a path to a NAME.json design file"},
    )


def check_design(name: str, default_only: str = "") -> Design:
    """The design `name`; `ConfigError` (exit 2) if it is unknown, or, with `default_only` (the reason), if it is
    not the default design."""
    try:
        design = get_design(name)
    except OlfcError as exc:
        raise ConfigError(f"--design: {exc}") from exc
    if default_only and design.name != DEFAULT_DESIGN:
        raise ConfigError(f"--design {name!r}: {default_only}; only --design {DEFAULT_DESIGN} is supported")
    return design


def resolve_target_deg(text: str, design: str) -> str:
    """`--target-deg` text for `design`: the paper's default θ_0 (or an empty text) on another design means that
    design's reference posture."""
    d = check_design(design)
    if not text.strip() or (text == PAPER_TARGET_DEG and d.name != DEFAULT_DESIGN):
        return ",".join(f"{v:g}" for v in d.reference_posture_deg)
    return text


#: Self-body data postures: the start box widened by this much on every side [deg].
SELF_BODY_MARGIN_DEG = 10.0


def make_arm(
    body_seed: int, seed: int, design: str = DEFAULT_DESIGN, **overrides
) -> tuple[SimulatedArm, GeometricModel]:
    """A simulated arm of `design` and the geometric model of that design calibrated to its zero posture."""
    arm = SimulatedArm(SimArmConfig(body_seed=body_seed, design=design, **overrides), seed=seed)
    return arm, GeometricModel(arm.design).with_zero_offset(arm.zero_posture_lengths())


@dataclass
class SelfBodyJMM:
    """The JMM before (geometric only) and after training on the body's sensor data."""

    before: JointMuscleMap
    after: JointMuscleMap
    data: SelfBodyData
    geometric_fit_mm_rms: float
    sensor_fit_mm_rms: float  # on held-out sensor samples, after training
    sensor_fit_before_mm_rms: float  # the same samples, geometric JMM


def build_self_body_jmm(
    arm: SimulatedArm,
    geo: GeometricModel,
    n_samples: int,
    noise_mm: float,
    seed: int,
    cache_dir: Path | None,
    config: JMMConfig = JMMConfig(),
    progress: bool = False,
) -> SelfBodyJMM:
    """Pretrain (or load) the geometric JMM, collect `n_samples` at rest, train a copy on 80 % of them."""
    before = JointMuscleMap.from_geometric(geo, config, seed=0, progress=progress, cache_dir=cache_dir)
    after = JointMuscleMap.from_geometric(geo, config, seed=0, progress=progress, cache_dir=cache_dir)
    th, f, length = geometric_dataset(geo, config, WireLaw(), 2000, seed + 1)
    geo_fit = float(np.sqrt(np.mean((before.lengths(th, f) - length) ** 2)) * 1e3)

    rng = np.random.default_rng(seed + 7)
    box = geo.design.start_range_deg + np.array([-SELF_BODY_MARGIN_DEG, SELF_BODY_MARGIN_DEG])
    postures = draw_starts(rng, n_samples, box)
    data = collect_self_body_data(arm, lambda q: before.lengths(q, 30.0), postures, noise_mm * 1e-3, rng, progress)
    n_train = int(0.8 * len(data.theta))
    after.fit_sensor_data(data.theta[:n_train], data.tension[:n_train], data.length[:n_train], config, seed, progress)
    test = slice(n_train, None)

    def rms(jmm: JointMuscleMap) -> float:
        pred = jmm.lengths(data.theta[test], data.tension[test])
        return float(np.sqrt(np.mean((pred - data.length[test]) ** 2)) * 1e3)

    return SelfBodyJMM(before, after, data, geo_fit, rms(after), rms(before))
