"""The safety guard between controllers and the body.

It rejects non-finite Δl, clips ‖Δl‖₂ to C_length (paper: 100 mm), keeps l_ref inside the motor
travel, executes the command and turns a tension-limit stop into a clean, recorded outcome. It also
records which muscles are slack after each command and, optionally, winds slack muscles (slack take-up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from olfc.body import BodyState, MusculoskeletalBody
from olfc.control.base import check_theta_ref
from olfc.errors import OlfcError, TensionLimitError

__all__ = ["GuardedOutcome", "SafetyGuard", "UnsafeCommandError"]


class UnsafeCommandError(OlfcError):
    """A controller produced a command that must not reach the body (NaN/inf)."""


@dataclass(frozen=True)
class GuardedOutcome:
    """Result of one guarded command.

    Attributes:
        state: body state after the command (after relaxing if it was stopped).
        executed_delta: the Δl the body executed [m], (n_muscles,): its new l_ref minus the old (after clipping;
            a body with actuator noise reports the noisy one); zero if stopped.
        clipped: True if ‖Δl‖ was clipped to C_length or l_ref to the motor travel.
        stopped: True if the tension limit stopped the command.
        stop_reason: human-readable reason ("" if not stopped).
        stopped_muscle: muscle over its limit (None if not stopped).
        slack_muscles: names of muscles slack after the command.
    """

    state: BodyState
    executed_delta: np.ndarray
    clipped: bool
    stopped: bool
    stop_reason: str
    stopped_muscle: str | None
    slack_muscles: tuple[str, ...]


class SafetyGuard:
    """Guard with C_length [m] (paper: 0.1 m = 100 mm), an optional soft tension limit [N] and an optional
    slack take-up.

    Above `soft_tension_N` a muscle may not be wound further (its Δl is clipped to ≥ 0), so a
    controller cannot drive a muscle that is already tight toward the hard limit by itself; the
    body's hard limit still stops anything that gets there through the antagonists.

    Below `slack_tension_N` (measured before the command) a muscle is wound `slack_step_m` [m] more than
    commanded: a slack wire holds nothing, so the small length changes of a feedback step near the target
    would only take up slack and move no joint. Repeated over the steps this keeps every wire taut; the
    extra winding of a wire that was just slack adds at most the tension of `slack_step_m` of stretch.
    """

    def __init__(
        self,
        c_length: float = 0.1,
        soft_tension_N: float | None = None,
        slack_tension_N: float | None = None,
        slack_step_m: float = 0.002,
    ) -> None:
        if not (isinstance(c_length, int | float) and np.isfinite(c_length) and c_length > 0):
            raise OlfcError(f"C_length must be a finite length > 0 m, got {c_length!r}")
        if soft_tension_N is not None and not soft_tension_N > 0:
            raise OlfcError(f"soft_tension_N must be > 0 N or None, got {soft_tension_N}")
        if slack_tension_N is not None and not (slack_tension_N > 0 and 0 < slack_step_m <= 0.01):
            raise OlfcError(
                f"slack take-up needs slack_tension_N > 0 N and 0 < slack_step_m <= 0.01 m, got "
                f"{slack_tension_N}, {slack_step_m}"
            )
        self.c_length = c_length
        self.soft_tension_N = soft_tension_N
        self.slack_tension_N, self.slack_step_m = slack_tension_N, slack_step_m
        self.softened = 0  #: muscle-commands whose winding was blocked by the soft limit
        self.taken_up = 0  #: muscle-commands wound by the slack take-up

    def __repr__(self) -> str:
        return (
            f"SafetyGuard(c_length_mm={self.c_length * 1e3:.0f}, soft_tension_N={self.soft_tension_N}, "
            f"slack_tension_N={self.slack_tension_N}, slack_step_mm={self.slack_step_m * 1e3:.1f})"
        )

    def take_up(self, delta: np.ndarray, tension: np.ndarray) -> tuple[np.ndarray, bool]:
        """Wind muscles below `slack_tension_N` [N] by `slack_step_m` [m] more. Returns (Δl, changed)."""
        if self.slack_tension_N is None:
            return delta, False
        slack = np.asarray(tension) < self.slack_tension_N
        if not slack.any():
            return delta, False
        self.taken_up += int(slack.sum())
        return delta - self.slack_step_m * slack, True

    def soften(self, delta: np.ndarray, tension: np.ndarray) -> tuple[np.ndarray, bool]:
        """Clip Δl to ≥ 0 for muscles above the soft tension limit. Returns (Δl, changed)."""
        if self.soft_tension_N is None:
            return delta, False
        block = (np.asarray(tension) > self.soft_tension_N) & (delta < 0)
        if not block.any():
            return delta, False
        self.softened += int(block.sum())
        return np.where(block, 0.0, delta), True

    def clip(self, delta: np.ndarray, n_muscles: int | None = None) -> tuple[np.ndarray, bool]:
        """Reject NaN/inf and a shape other than (n_muscles,) (None: any 1-D shape); scale Δl down to
        ‖Δl‖₂ ≤ C_length. Returns (Δl, clipped)."""
        try:
            delta = np.asarray(delta, dtype=float)
        except (TypeError, ValueError) as exc:
            raise UnsafeCommandError(f"Δl must be {n_muscles or 'one per muscle'} numbers [m], got {delta!r}") from exc
        if delta.ndim != 1 or (n_muscles is not None and delta.shape != (n_muscles,)):
            want = f"({n_muscles},)" if n_muscles is not None else "(n_muscles,)"
            raise UnsafeCommandError(f"Δl must have shape {want}, got {delta.shape}")
        if not np.all(np.isfinite(delta)):
            raise UnsafeCommandError(f"controller returned NaN/inf Δl: {delta}")
        norm = float(np.linalg.norm(delta))
        if norm > self.c_length:
            return delta * (self.c_length / norm), True
        return delta, False

    def execute(
        self,
        body: MusculoskeletalBody,
        state: BodyState,
        delta: np.ndarray,
        duration: float = 3.0,
        slack_take_up: bool = True,
        theta_ref: np.ndarray | None = None,
    ) -> GuardedOutcome:
        """Send l_ref = state.length_ref + clip(Δl) to `body` (with the slack take-up unless `slack_take_up` is
        False, e.g. for fixed press offsets); never raises on over-tension.

        With `theta_ref` [rad], (n_joints,), the target the Δl aims at is checked against `body.joint_limits`
        first (`InvalidTargetError`, nothing sent)."""
        if theta_ref is not None:
            check_theta_ref(theta_ref, body.joint_limits, joint_names=tuple(body.joint_names))
        delta, clipped = self.clip(delta, len(state.length_ref))
        if slack_take_up:
            delta, _ = self.take_up(delta, state.tension)
        delta, softened = self.soften(delta, state.tension)
        clipped = clipped or softened
        lo, hi = body.length_range.T
        target = np.clip(state.length_ref + delta, lo, hi)
        if not np.allclose(target, state.length_ref + delta):
            clipped = True
        try:
            new = body.command(target, duration=duration)
        except TensionLimitError as exc:
            after = exc.state
            return GuardedOutcome(
                after, np.zeros_like(delta), clipped, True, str(exc), exc.muscle, _slack_names(body, after)
            )
        executed = np.asarray(new.length_ref, float) - state.length_ref  # what the body reports it executed
        return GuardedOutcome(new, executed, clipped, False, "", None, _slack_names(body, new))

    def relieve(
        self,
        body: MusculoskeletalBody,
        state: BodyState,
        threshold_N: float,
        step_m: float = 0.003,
        max_rounds: int = 20,
        duration: float = 1.0,
    ) -> BodyState:
        """Co-contraction relief: lengthen every muscle above `threshold_N` [N] by `step_m` [m] per round
        (guarded commands of `duration` [s], without slack take-up: relief only lengthens) until none is above
        it or `max_rounds` is reached."""
        for _ in range(max_rounds):
            over = state.tension > threshold_N
            if not over.any():
                break
            state = self.execute(body, state, step_m * over.astype(float), duration, slack_take_up=False).state
        return state


def _slack_names(body: MusculoskeletalBody, state: BodyState) -> tuple[str, ...]:
    return tuple(n for n, s in zip(body.muscle_names, state.slack, strict=True) if s)
