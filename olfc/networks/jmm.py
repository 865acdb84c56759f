"""Joint-muscle mapping (JMM) h(θ, f) → l: the motor lengths that realise θ under tensions f.

First trained from the geometric model (`from_geometric`), then from the body's own sensor data
collected at rest (`fit_sensor_data`, the paper's "self-body image"). Units: θ [rad], f [N], l [m].

Geometric training data: θ uniform in the joint limits shrunk by `margin_deg`, f uniform in
`tension_range_N` per muscle, and l = h_geo(θ) + offset + x(f_zero) − x(f), where x is the nominal
wire law's elongation and f_zero the zero-posture calibration tension (so h(θ, f_zero) equals the
geometric model's motor lengths and a larger tension asks for a shorter motor length).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from olfc.design import Design, get_design
from olfc.errors import InvalidInputError, OlfcError
from olfc.geometric import GeometricModel
from olfc.networks.checkpoint import load_cached, load_network, save_network
from olfc.networks.mlp import ScaledMLP, fit
from olfc.sim.muscle import WireLaw
from olfc.validation import check_int, check_number, check_range_pair, check_sizes

__all__ = ["JMMConfig", "JointMuscleMap"]

_KIND = "jmm"


@dataclass(frozen=True)
class JMMConfig:
    """Training settings of the JMM.

    Attributes:
        hidden: hidden layer widths.
        tension_range_N: range of the sampled tensions of the geometric data [N].
        zero_tension_N: tension of the zero-posture calibration [N].
        margin_deg: the geometric data stays this far inside the joint limits [deg].
        geometric_samples, geometric_epochs: size and epochs of the geometric pretraining.
        sensor_epochs: epochs of the training on the body's sensor data.
        lr: Adam learning rate (cosine decay); batch_size: minibatch size.
    """

    hidden: tuple[int, ...] = (128, 128)
    tension_range_N: tuple[float, float] = (0.0, 200.0)
    zero_tension_N: float = 20.0
    margin_deg: float = 5.0
    geometric_samples: int = 20000
    geometric_epochs: int = 100
    sensor_epochs: int = 300
    lr: float = 1e-2
    batch_size: int = 1024

    def __post_init__(self) -> None:
        check_sizes("JMMConfig", "hidden", self.hidden)
        check_range_pair("JMMConfig", "tension_range_N", self.tension_range_N, 0.0)
        check_number("JMMConfig", "zero_tension_N", self.zero_tension_N, 0.0)
        check_number("JMMConfig", "margin_deg", self.margin_deg, 0.0, 45.0)
        check_number("JMMConfig", "lr", self.lr, 0.0, 10.0, open_lo=True)
        for name in ("geometric_samples", "geometric_epochs", "batch_size"):
            check_int("JMMConfig", name, getattr(self, name), 1)
        check_int("JMMConfig", "sensor_epochs", self.sensor_epochs, 0)


class JointMuscleMap:
    """h(θ, f) → l as a `ScaledMLP` (J + M → hidden → M; 15 → 10 for the default design)."""

    def __init__(self, model: ScaledMLP, design: Design | str | None = None) -> None:
        self.design = get_design(design)
        self.n_joints, self.n_muscles = self.design.n_joints, self.design.n_muscles
        n_in, n_out = self.n_joints + self.n_muscles, self.n_muscles
        if (model.n_in, model.n_out) != (n_in, n_out):
            raise OlfcError(
                f"a JMM network of design {self.design.sizes()} maps {n_in} -> {n_out}, "
                f"got {model.n_in} -> {model.n_out}"
            )
        self.model = model

    def __repr__(self) -> str:
        return f"JointMuscleMap({self.model!r})"

    def lengths(self, theta: np.ndarray, tension: np.ndarray | float) -> np.ndarray:
        """h(θ, f) [m]: θ (…, J) [rad], f (…, M) or scalar [N] → (…, M)."""
        nj, nm = self.n_joints, self.n_muscles
        try:
            theta = np.asarray(theta, dtype=float)
            if theta.ndim == 0 or theta.shape[-1] != nj:
                raise ValueError(f"θ must have shape (…, {nj}), got {theta.shape}")
            f = np.broadcast_to(np.asarray(tension, dtype=float), (*theta.shape[:-1], nm))
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"JMM input: θ (…, {nj}) [rad] and f (…, {nm}) or scalar [N] expected: {exc}"
            ) from exc
        if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(f))):
            raise InvalidInputError("JMM input θ or f holds NaN/inf")
        x = torch.as_tensor(np.concatenate([theta, f], axis=-1), dtype=torch.float32)
        with torch.no_grad():
            out = self.model(x).double().numpy()
        if not np.all(np.isfinite(out)):
            raise OlfcError("the JMM produced NaN/inf lengths; the network or its input is broken")
        return out

    @classmethod
    def from_geometric(
        cls,
        geo: GeometricModel,
        config: JMMConfig = JMMConfig(),
        wire: WireLaw = WireLaw(),
        seed: int = 0,
        progress: bool = False,
        cache_dir: Path | None = None,
    ) -> JointMuscleMap:
        """Pretrain on geometric data (see the module docstring).

        The network is trained on the design lengths without the zero-posture offset and the
        offset is added to its output bias afterwards (exact), so one pretrained network serves
        every body; with `cache_dir` it is stored there and reused (keyed by the config, the design and
        torch's intra-op thread count, as in `olfc.learning.pretraining.pretrained_network`).
        """
        cache = None
        if cache_dir is not None:
            tag = f"{config.hidden}-{config.tension_range_N}-{config.zero_tension_N}-{config.margin_deg}-"
            tag += f"{config.geometric_samples}-{config.geometric_epochs}-{config.lr}-{config.batch_size}-{seed}-"
            tag += _stable_hash(geo.design.mjcf.read_text())  # a changed design invalidates the cache
            tag += f"-threads{torch.get_num_threads()}"  # fits with other thread counts differ in the last bits
            cache = Path(cache_dir) / f"jmm_geometric_{_stable_hash(tag)}.pt"
            jmm = load_cached(cache, lambda p: cls.load(p, geo.design))
            if jmm is not None:
                jmm._add_offset(geo.offset)
                return jmm
        theta, f, length = geometric_dataset(geo, config, wire, config.geometric_samples, seed)
        length = length - geo.offset
        x = np.concatenate([theta, f], axis=1)
        n_in, n_out = geo.n_joints + geo.n_muscles, geo.n_muscles
        model = ScaledMLP(n_in, n_out, config.hidden)
        model.set_scaling(x, length)
        torch.manual_seed(seed)
        model = ScaledMLP(
            n_in,
            n_out,
            config.hidden,
            model.in_mean.numpy(),
            model.in_std.numpy(),
            model.out_mean.numpy(),
            model.out_std.numpy(),
        )
        fit(
            model,
            x,
            length,
            config.geometric_epochs,
            config.lr,
            config.batch_size,
            seed,
            progress,
            "JMM geometric pretraining",
        )
        jmm = cls(model, geo.design)
        if cache is not None:
            jmm.save(cache, {"note": "design lengths, no zero-posture offset", "tag": tag})
        jmm._add_offset(geo.offset)
        return jmm

    def _add_offset(self, offset: np.ndarray) -> None:
        with torch.no_grad():
            self.model.out_mean += torch.as_tensor(offset, dtype=torch.float32)

    def fit_sensor_data(
        self,
        theta: np.ndarray,
        tension: np.ndarray,
        length: np.ndarray,
        config: JMMConfig = JMMConfig(),
        seed: int = 0,
        progress: bool = False,
    ) -> float:
        """Train on samples measured at rest: θ (N, J), f (N, M), motor lengths (N, M)."""
        x = np.concatenate([theta, tension], axis=1)
        return fit(
            self.model,
            x,
            length,
            config.sensor_epochs,
            config.lr / 3,
            32,
            seed,
            progress,
            "JMM sensor-data training",
        )

    def save(self, path: Path, extra: dict | None = None) -> Path:
        return save_network(self.model, path, _KIND, extra, self.design)

    @classmethod
    def load(cls, path: Path, design: Design | str | None = None) -> JointMuscleMap:
        """A saved JMM of `design` (None: the default); `CheckpointError` if it belongs to another design."""
        model, _ = load_network(path, _KIND, design)
        return cls(model, design)


def geometric_dataset(
    geo: GeometricModel, config: JMMConfig, wire: WireLaw, n: int, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(θ (n, J) [rad], f (n, M) [N], l (n, M) [m]) from the geometric model."""
    rng = np.random.default_rng(seed)
    lim = np.deg2rad(geo.design.joint_limits_deg + np.array([config.margin_deg, -config.margin_deg]))
    theta = rng.uniform(lim[:, 0], lim[:, 1], size=(n, geo.n_joints))
    f = rng.uniform(*config.tension_range_N, size=(n, geo.n_muscles))
    length = geo.motor_lengths(theta) + wire.elongation(config.zero_tension_N) - wire.elongation(f)
    return theta, f, length


def _stable_hash(text: str) -> str:
    import hashlib

    return hashlib.sha256(text.encode()).hexdigest()[:12]
