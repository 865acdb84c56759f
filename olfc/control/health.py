"""Body-health check: stop an episode when a muscle does not respond or a joint does not follow.

Watched through the body interface only (the states before and after each guarded command):

- a muscle does not respond: since its tension last rose, it has been wound (its motor length
  shortened) by at least `wind_m` in net, or by at least `end_wind_m` onto the short end of its motor
  travel, and its tension has not risen by `rise_N`. A healthy wire wound that far either tightens
  (tens of N per mm) or stops at the tension limit, and the short end of the travel is where the
  wire carries the tension limit in every posture; only a muscle with no stiffness, a broken wire or
  a dead load cell stays put. A slack wire is wound through its slack first, so `wind_m` is larger
  than the slack any posture leaves (the motor travel allows 50 mm beyond the longest path).
- a joint does not follow: for `stuck_commands` commands in a row of at least `command_m` each, a
  joint at least `error_rad` away from θ_ref moved less than `move_rad` in all. Friction holds a
  joint against small commands near its target, not against many large ones far from it.

Units: m, rad, N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from olfc.body import BodyState
from olfc.design import get_design
from olfc.errors import ConfigError

__all__ = ["BodyHealthMonitor", "HealthConfig"]


@dataclass(frozen=True)
class HealthConfig:
    """Thresholds of the body-health check (see the module docstring).

    Attributes:
        wind_m: net winding of a muscle without a tension rise that counts as no response [m].
        end_wind_m: the same, for a muscle wound onto the short end of its motor travel [m].
        rise_N: tension rise that counts as a response [N].
        stuck_commands: consecutive large commands a far joint may stay still for.
        command_m: ‖Δl‖₂ of a command that counts as large [m].
        error_rad: joint error from θ_ref above which a still joint counts as not following [rad].
        move_rad: total motion below which a joint counts as still [rad].
    """

    wind_m: float = 0.08
    end_wind_m: float = 0.005
    rise_N: float = 2.0
    stuck_commands: int = 4
    command_m: float = 0.005
    error_rad: float = float(np.deg2rad(20.0))
    move_rad: float = float(np.deg2rad(0.5))

    def __post_init__(self) -> None:
        for name in ("wind_m", "end_wind_m", "rise_N", "command_m", "error_rad", "move_rad"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                raise ConfigError(f"HealthConfig.{name} must be a finite number > 0, got {value!r}")
        if isinstance(self.stuck_commands, bool) or not isinstance(self.stuck_commands, int) or self.stuck_commands < 1:
            raise ConfigError(f"HealthConfig.stuck_commands must be an integer >= 1, got {self.stuck_commands!r}")


class BodyHealthMonitor:
    """Watches the commands of one episode; `observe` returns the reason to stop ("" while healthy).

    Args:
        config: thresholds; call `reset` (or make a new monitor) at the start of every episode.
        length_range: the body's motor travel [m], (n_muscles, 2) (`MusculoskeletalBody.length_range`); None: the
            short-end rule is off.
        joint_names, muscle_names: the body's names, for the stop reasons (None: the default design's).
    """

    _END_TOLERANCE_M = 0.001

    def __init__(
        self,
        config: HealthConfig = HealthConfig(),
        length_range: np.ndarray | None = None,
        joint_names: tuple[str, ...] | None = None,
        muscle_names: tuple[str, ...] | None = None,
    ) -> None:
        self.config = config
        default = get_design()
        self.joint_names = tuple(joint_names or default.joint_names)
        self.muscle_names = tuple(muscle_names or default.muscle_names)
        self.length_lo = None if length_range is None else np.asarray(length_range, dtype=float)[:, 0]
        self.reset()

    def __repr__(self) -> str:
        return f"BodyHealthMonitor(wind_mm={self.config.wind_m * 1e3:.0f}, stuck_commands={self.config.stuck_commands})"

    def reset(self) -> None:
        self._anchor_length: np.ndarray | None = None  # l_ref where each muscle last responded [m]
        self._anchor_tension: np.ndarray | None = None  # its tension then [N]
        self._still = np.zeros(len(self.joint_names), dtype=int)  # large commands in a row each joint stayed still
        self._moved = np.zeros(len(self.joint_names))  # motion over those commands [rad]
        self.muscle: str | None = None  #: the muscle that did not respond (after a stop)
        self.joint: str | None = None  #: the joint that did not follow (after a stop)

    def observe(self, before: BodyState, after: BodyState, executed_delta: np.ndarray, theta_ref: np.ndarray) -> str:
        """Account for one executed command (states before/after, Δl sent [m]); the stop reason or ""."""
        return self._muscles(before, after) or self._joints(before, after, executed_delta, theta_ref)

    def _muscles(self, before: BodyState, after: BodyState) -> str:
        c = self.config
        if self._anchor_length is None:
            self._anchor_length, self._anchor_tension = before.length_ref.copy(), before.tension.copy()
        responded = after.tension >= self._anchor_tension + c.rise_N
        unwound = after.length_ref > self._anchor_length  # re-anchor above: only net winding counts
        reset = responded | unwound
        self._anchor_length = np.where(reset, after.length_ref, self._anchor_length)
        self._anchor_tension = np.where(reset, after.tension, np.minimum(self._anchor_tension, after.tension))
        wound = self._anchor_length - after.length_ref
        too_far = wound >= c.wind_m
        if self.length_lo is not None:
            too_far |= (after.length_ref <= self.length_lo + self._END_TOLERANCE_M) & (wound >= c.end_wind_m)
        dead = np.flatnonzero(too_far)
        if dead.size == 0:
            return ""
        i = int(dead[np.argmax(wound[dead])])
        self.muscle = self.muscle_names[i]
        return (
            f"body health: muscle {self.muscle!r} does not respond: wound {wound[i] * 1e3:.0f} mm and its tension "
            f"stayed at {after.tension[i]:.1f} N (no rise of {c.rise_N:.0f} N)"
        )

    def _joints(self, before: BodyState, after: BodyState, executed_delta, theta_ref) -> str:
        c = self.config
        if before.theta is None or after.theta is None:
            return ""
        if float(np.linalg.norm(executed_delta)) < c.command_m:
            self._still[:], self._moved[:] = 0, 0.0
            return ""
        self._moved += np.abs(after.theta - before.theta)
        far = np.abs(np.asarray(theta_ref) - after.theta) >= c.error_rad
        still = far & (self._moved < c.move_rad)
        self._still = np.where(still, self._still + 1, 0)
        self._moved = np.where(still, self._moved, 0.0)
        stuck = np.flatnonzero(self._still >= c.stuck_commands)
        if stuck.size == 0:
            return ""
        j = int(stuck[0])
        self.joint = self.joint_names[j]
        return (
            f"body health: joint {self.joint} does not follow: {self._still[j]} commands of >= "
            f"{c.command_m * 1e3:.0f} mm moved it {np.rad2deg(self._moved[j]):.2f} deg, still "
            f"{np.rad2deg(abs(theta_ref[j] - after.theta[j])):.0f} deg from its target"
        )
