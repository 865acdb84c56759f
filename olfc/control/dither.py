"""Dithered settling: a body wrapper that erases the joint-friction history after every command.

Joint (Coulomb) friction makes the rest posture reached by a length command depend on the path: the same
l_ref ends anywhere inside a friction dead band (on the simulated arm, ±20 mm at the stamp). After the ramp
to l_ref, `DitheredBody` oscillates the targets around it, joint by joint, with a decaying amplitude
(l_ref ± a_k · J_geo(θ) e_j, a_k = a_0 · decay^k), then holds l_ref and settles. The last, small cycles
leave every joint at the same place whatever came before, so a length command has one repeatable outcome:
the joint-muscle relationship a controller (or an online-learned network) sees is a function again.

It wraps any `MusculoskeletalBody` and is one itself, so controllers, the safety guard and the learner
are unchanged; a real robot's motor drivers can execute the same target sequence. Units: m, rad, s.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np

from olfc.body import BodyState, BodyWrapper, MusculoskeletalBody
from olfc.errors import OlfcError, TensionLimitError
from olfc.geometric import GeometricModel

__all__ = ["DitherConfig", "DitheredBody"]


@dataclass(frozen=True)
class DitherConfig:
    """Dither pattern: first amplitude per joint [rad] (in design-model joint motion), number of cycles (one
    joint per cycle, round robin), amplitude decay per cycle, duration of each half-cycle ramp [s]."""

    amplitude: float = np.deg2rad(10.0)
    cycles: int = 30
    decay: float = 0.9
    half_cycle_s: float = 0.5

    def __post_init__(self) -> None:
        if not self.amplitude >= 0 or self.cycles < 0 or not 0 < self.decay <= 1 or not self.half_cycle_s > 0:
            raise OlfcError(
                "dither needs amplitude >= 0, cycles >= 0, 0 < decay <= 1 and half_cycle_s > 0, got "
                f"{np.rad2deg(self.amplitude):.1f} deg, {self.cycles}, {self.decay}, {self.half_cycle_s} s"
            )


class DitheredBody(BodyWrapper):
    """`body` whose settled commands end with a decaying dither around the target lengths.

    Args:
        body: the wrapped body (attributes it has and this class lacks are forwarded, e.g. `model`).
        geo: geometric model; its length Jacobian at `theta_hint` turns joint directions into length patterns.
        config: the dither pattern.
        theta_hint: posture [rad] (n_joints,) for the Jacobian (the moment arms change slowly; the task's working
            posture is close enough), default θ = 0.

    `enabled` switches the dither off (e.g. in contact, where it would slide the stamp); `scale` multiplies
    the amplitude; `directions` (k, n_joints) are the joint directions cycled through (default: each joint).
    `bias_direction` (n_joints,) [rad per unit] with `bias` (k,) ≥ 0 shifts both half-cycles of direction k by
    a · bias[k] · bias_direction (a: that cycle's amplitude [rad]): a one-sided dither, e.g. one that moves the
    stamp only upward from its target near a surface (the shift decays with a, so it still ends at the target).
    A tension-limit stop during a dither half-cycle ends the dither; the target is then commanded plainly.
    """

    def __init__(
        self,
        body: MusculoskeletalBody,
        geo: GeometricModel,
        config: DitherConfig | None = None,
        theta_hint: np.ndarray | None = None,
    ) -> None:
        self.body, self.geo = body, geo
        self.config = config or DitherConfig()
        self.theta_hint = np.zeros(len(body.joint_names)) if theta_hint is None else np.asarray(theta_hint, float)
        self.reset()
        self.dithers = 0  #: settled commands that were dithered
        self.dither_stops = 0  #: dithers ended early by the tension limit

    def __repr__(self) -> str:
        c = self.config
        return (
            f"DitheredBody({self.body!r}, amplitude_deg={np.rad2deg(c.amplitude):.1f}, cycles={c.cycles}, "
            f"decay={c.decay}, enabled={self.enabled}, scale={self.scale})"
        )

    def reset(self, theta_hint: np.ndarray | None = None) -> None:
        """Back to the full pattern: enabled, scale 1, every joint direction; optionally a new `theta_hint` [rad]."""
        self.enabled, self.scale, self.directions = True, 1.0, np.eye(len(self.body.joint_names))
        self.bias: np.ndarray | None = None
        self.bias_direction: np.ndarray | None = None
        if theta_hint is not None:
            self.theta_hint = np.asarray(theta_hint, float)

    @contextlib.contextmanager
    def plain_commands(self):
        """Within the block every command is plain (no dither), e.g. in contact, where a dither slides the stamp."""
        enabled, self.enabled = self.enabled, False
        try:
            yield self
        finally:
            self.enabled = enabled

    @property
    def active(self) -> bool:
        """True when a settled command would be dithered (enabled, with cycles and a positive amplitude)."""
        return self.enabled and self.config.cycles > 0 and self.config.amplitude * self.scale > 0

    # -------------------------------------------------------------------- body interface
    def command(self, length_ref: np.ndarray, duration: float = 3.0, settle: bool = True) -> BodyState:
        """Ramp to `length_ref` [m]; with `settle` (and the dither enabled) dither around it, then settle."""
        c = self.config
        amplitude = c.amplitude * self.scale
        if not settle or not self.active:
            return self.body.command(length_ref, duration, settle)
        target = np.asarray(length_ref, float)
        self.body.command(target, duration, settle=False)
        G = self.geo.jacobian(self.theta_hint)
        patterns = G @ self.directions.T  # (n_muscles, k): lengths per unit direction
        shifts = np.zeros_like(patterns)  # (n_muscles, k): the one-sided shift per unit amplitude
        if self.bias is not None and self.bias_direction is not None:
            shifts = np.outer(G @ self.bias_direction, np.asarray(self.bias, float))
        lo, hi = self.body.length_range.T
        self.dithers += 1
        try:
            for k in range(c.cycles):
                a = amplitude * c.decay**k
                p, shift = patterns[:, k % patterns.shape[1]] * a, shifts[:, k % patterns.shape[1]] * a
                for sign in (1.0, -1.0):
                    self.body.command(np.clip(target + shift + sign * p, lo, hi), c.half_cycle_s, settle=False)
        except TensionLimitError:
            self.dither_stops += 1
        return self.body.command(target, c.half_cycle_s, settle=True)
