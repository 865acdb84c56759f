"""Muscle wire law: a pull-only wire in series with a nonlinear elastic element.

With elongation x = l_path − l_motor [m] (path length along the body minus the motor-side length),
the tension is f = k1·x + k2·x² [N] for x > 0 and 0 otherwise (the wire goes slack). The default
constants give 100 N at 5.6 mm and 300 N at 10.2 mm (docs/body.md). MuJoCo evaluates the same law
natively as a tendon spring with a dead band [0, l_motor] and stiffness polynomial (k1, k2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from olfc.errors import ConfigError

__all__ = ["WireLaw"]


@dataclass(frozen=True)
class WireLaw:
    """Pull-only quadratic wire law f(x) = k1·x + k2·x² for x > 0.

    Attributes:
        k1: linear stiffness [N/m].
        k2: quadratic stiffness [N/m²].
    """

    k1: float = 4000.0
    k2: float = 2.5e6

    def __post_init__(self) -> None:
        for name in ("k1", "k2"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) or not np.isfinite(value):
                raise ConfigError(f"WireLaw.{name} must be a finite number, got {value!r}")
        if not (0 <= self.k1 <= 1e9 and 0 < self.k2 <= 1e12):
            raise ConfigError(
                f"WireLaw needs 0 <= k1 <= 1e9 N/m and 0 < k2 <= 1e12 N/m², got k1={self.k1}, k2={self.k2}"
            )

    def tension(self, elongation: np.ndarray) -> np.ndarray:
        """Tension [N] from elongation [m] (any shape); zero where the wire is slack (x ≤ 0)."""
        x = np.maximum(np.asarray(elongation, dtype=float), 0.0)
        return self.k1 * x + self.k2 * x * x

    def elongation(self, tension: np.ndarray) -> np.ndarray:
        """Elongation [m] that carries `tension` [N] (inverse of `tension` for f ≥ 0)."""
        f = np.maximum(np.asarray(tension, dtype=float), 0.0)
        return (-self.k1 + np.sqrt(self.k1 * self.k1 + 4.0 * self.k2 * f)) / (2.0 * self.k2)
