"""The body interface: the only door through which controllers reach a musculoskeletal body.

A body is commanded by target motor-side muscle lengths and reports joint angles (if it has joint
sensors), muscle lengths and tensions. Everything is SI: lengths in m, angles in rad, tensions in N,
time in s. A real robot implements `MusculoskeletalBody` exactly as `olfc.sim.SimulatedArm` does.

Sizes are the body's own: J = len(joint_names) joints, M = len(muscle_names) muscles, in the order of
its design (`olfc.design.Design`: the default is the paper's 5-joint, 10-muscle left arm); every θ
vector is (J,), every l, f vector (M,).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["BodyState", "BodyWrapper", "MusculoskeletalBody"]


@dataclass(frozen=True)
class BodyState:
    """A snapshot of the body's sensors.

    Attributes:
        theta: joint angles [rad], shape (J,), or None for a body without joint sensors.
        length: motor-side muscle lengths (encoders) [m], shape (M,).
        tension: muscle tensions (load cells) [N], shape (M,), never negative.
        length_ref: the last commanded target lengths [m], shape (M,).
        time: body clock [s].
        slack: True where a muscle carries (almost) no tension, shape (M,).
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

    joint_names: tuple[str, ...]  # (J,), the order of every θ
    muscle_names: tuple[str, ...]  # (M,), the order of every l, f

    @property
    def joint_limits(self) -> np.ndarray:
        """Joint limits [rad], shape (J, 2): lower, upper."""
        ...

    @property
    def length_range(self) -> np.ndarray:
        """Reachable motor-side lengths [m], shape (M, 2): a command outside is rejected."""
        ...

    @property
    def tension_limit(self) -> np.ndarray:
        """Hard tension limit per muscle [N], shape (M,)."""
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


class BodyWrapper:
    """A `MusculoskeletalBody` around another body (`self.body`) that forwards the whole interface to it;
    subclasses override what they change (typically `command`). Attributes the wrapper lacks are forwarded too
    (e.g. a simulated arm's ground truth or `tick_observers`)."""

    def __init__(self, body: MusculoskeletalBody) -> None:
        self.body = body

    def __getattr__(self, name: str):
        if name == "body":  # not set yet (e.g. during unpickling): no forwarding loop
            raise AttributeError(name)
        return getattr(self.body, name)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.body.joint_names

    @property
    def muscle_names(self) -> tuple[str, ...]:
        return self.body.muscle_names

    @property
    def joint_limits(self) -> np.ndarray:
        return self.body.joint_limits

    @property
    def length_range(self) -> np.ndarray:
        return self.body.length_range

    @property
    def tension_limit(self) -> np.ndarray:
        return self.body.tension_limit

    def state(self) -> BodyState:
        return self.body.state()

    def zero_posture_lengths(self) -> np.ndarray:
        return self.body.zero_posture_lengths()

    def command(self, length_ref: np.ndarray, duration: float = 3.0, settle: bool = True) -> BodyState:
        return self.body.command(length_ref, duration, settle)
