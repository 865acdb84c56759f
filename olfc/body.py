"""The body interface: the only door through which controllers reach a musculoskeletal body.

A body is commanded by target motor-side muscle lengths and reports joint angles (if it has joint
sensors), muscle lengths and tensions. Everything is SI: lengths in m, angles in rad, tensions in N,
time in s. A real robot implements `MusculoskeletalBody` exactly as `olfc.sim.SimulatedArm` does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = [
    "JOINT_LIMITS_DEG",
    "JOINT_NAMES",
    "MUSCLE_NAMES",
    "BodyState",
    "MusculoskeletalBody",
]

#: Joint order of every θ vector: shoulder roll, pitch, yaw; elbow pitch, yaw.
JOINT_NAMES: tuple[str, ...] = ("S-r", "S-p", "S-y", "E-p", "E-y")

#: Muscle order of every l, f vector (paper: #1 .. #10).
MUSCLE_NAMES: tuple[str, ...] = (
    "deltoid_anterior",
    "deltoid_posterior",
    "deltoid_lateral",
    "latissimus",
    "pectoralis",
    "infraspinatus",
    "biceps",
    "triceps",
    "pronator",
    "supinator",
)

#: Joint limits of the design [deg], (5, 2) lower/upper, in JOINT_NAMES order. The MJCF holds the
#: same values; `olfc.sim.SimulatedArm.joint_limits` reports them in rad.
JOINT_LIMITS_DEG: np.ndarray = np.array([[-20.0, 90.0], [-110.0, 40.0], [-70.0, 70.0], [-135.0, 5.0], [-80.0, 80.0]])


@dataclass(frozen=True)
class BodyState:
    """A snapshot of the body's sensors.

    Attributes:
        theta: joint angles [rad], shape (5,), or None for a body without joint sensors.
        length: motor-side muscle lengths (encoders) [m], shape (10,).
        tension: muscle tensions (load cells) [N], shape (10,), never negative.
        length_ref: the last commanded target lengths [m], shape (10,).
        time: body clock [s].
        slack: True where a muscle carries (almost) no tension, shape (10,).
    """

    theta: np.ndarray | None
    length: np.ndarray
    tension: np.ndarray
    length_ref: np.ndarray
    time: float
    slack: np.ndarray

    def __repr__(self) -> str:
        th = "None" if self.theta is None else np.array2string(np.rad2deg(self.theta), precision=1)
        return (
            f"BodyState(t={self.time:.2f} s, theta_deg={th}, "
            f"tension_N={np.array2string(self.tension, precision=0)}, slack={int(self.slack.sum())})"
        )


@runtime_checkable
class MusculoskeletalBody(Protocol):
    """What every body (simulated or real) offers to controllers and experiments."""

    joint_names: tuple[str, ...]
    muscle_names: tuple[str, ...]

    @property
    def joint_limits(self) -> np.ndarray:
        """Joint limits [rad], shape (5, 2): lower, upper."""
        ...

    @property
    def length_range(self) -> np.ndarray:
        """Reachable motor-side lengths [m], shape (10, 2): a command outside is rejected."""
        ...

    @property
    def tension_limit(self) -> np.ndarray:
        """Hard tension limit per muscle [N], shape (10,)."""
        ...

    def state(self) -> BodyState:
        """Current sensor readings."""
        ...

    def command(self, length_ref: np.ndarray, duration: float = 3.0, settle: bool = True) -> BodyState:
        """Ramp the motor-side target lengths to `length_ref` [m] over `duration` [s].

        With `settle` the call returns once the body is at rest (quasi-static command, the paper's
        3 s move); without it, right after the ramp (a point of a continuous trajectory).
        Raises `InvalidCommandError` (nothing moved) or `TensionLimitError` (stopped, relaxed).
        """
        ...

    def zero_posture_lengths(self) -> np.ndarray:
        """Motor lengths [m] that hold every muscle at a small tension with the joints at θ = 0.

        The zero-posture calibration of a real robot (joints held in a jig, each muscle wound to a
        small tension); the geometric model's offset comes from it.
        """
        ...
