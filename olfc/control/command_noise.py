"""Noise on the executed command: the second reading of the paper's noise experiment (finding 4).

The paper adds Random(0, 5 mm) to Δl of the online data. Read literally that is noise on the stored
label (`OnlineConfig.noise_m`); read as actuator noise, every executed command is off by the noise
and the learner stores what was executed. `NoisyCommandBody` is the second reading: it wraps any
body and adds U[0, noise_m) per muscle to each commanded change of l_ref; the state it returns
reports the executed l_ref, so the guard's executed Δl (and hence the stored sample) is the noisy
one. Units: m.
"""

from __future__ import annotations

import numpy as np

from olfc.body import BodyState, BodyWrapper, MusculoskeletalBody
from olfc.errors import ConfigError

__all__ = ["NoisyCommandBody"]


class NoisyCommandBody(BodyWrapper):
    """`MusculoskeletalBody` whose commands land U[0, noise_m) per muscle longer than asked.

    Args:
        body: the body that executes the commands.
        noise_m: upper bound of the uniform noise [m] (paper: 0.005).
        rng: seed or generator of the noise.
    """

    def __init__(self, body: MusculoskeletalBody, noise_m: float, rng: np.random.Generator | int | None = None):
        if not (np.isfinite(noise_m) and noise_m >= 0):
            raise ConfigError(f"noise_m must be a finite length >= 0 [m], got {noise_m}")
        self.body, self.noise_m = body, float(noise_m)
        self.rng = np.random.default_rng(rng)

    def __repr__(self) -> str:
        return f"NoisyCommandBody({self.body!r}, noise_mm={self.noise_m * 1e3:.1f})"

    def command(self, length_ref: np.ndarray, duration: float = 3.0, settle: bool = True) -> BodyState:
        """Execute `length_ref` + U[0, noise_m) per muscle [m] (clipped to the motor travel)."""
        lo, hi = self.body.length_range.T
        noisy = np.clip(np.asarray(length_ref, float) + self.rng.uniform(0.0, self.noise_m, len(lo)), lo, hi)
        return self.body.command(noisy, duration, settle)
