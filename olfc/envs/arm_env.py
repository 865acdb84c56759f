"""`olfc/MusculoskeletalArm-v0`: one episode of the trial protocol (`olfc.protocol`) as a Gymnasium environment.

`reset` reaches the start posture by a feed-forward command l_ref = h_geo(θ_start) (never teleported: hysteresis
depends on the path) and makes the N_trial = 0 feed-forward move l_ref = h_geo(θ_ref), both clipped to the motor
travel, exactly as `olfc.protocol.run_episode` does. Each `step(Δl)` is one `olfc.protocol.feedback_step` with the
action as the controller's Δl [m]: the safety guard scales it down to ‖Δl‖₂ ≤ C_length (which also brings it into
the action space), keeps l_ref in the motor travel, executes a command of the protocol's duration and stops at a
tension limit; the body-health check (`ProtocolConfig.health`) may stop the episode too; an optional learner
observes the executed step.

Reward: −‖θ_ref − θ‖₂ [rad] after the step. `terminated`: the error is at most `tolerance_deg`, or the episode
stopped (tension limit, body health; `info["stop_reason"]` says which). `truncated`: after `n_trial` steps.

Bodies: a seeded `reset` builds a fresh simulated arm (body seed from the options or the constructor, sensor-noise
seed = the reset's seed), so a seeded reset is reproducible; an unseeded `reset` keeps the body where the last
episode left it, as the protocol's consecutive episodes on one body do. Options of `reset`: `body_seed` (int),
`target_deg` (θ_ref [deg], n_joints; kept for later episodes), `start_deg` (θ_start [deg], n_joints; default drawn
uniformly from the protocol's start box with the environment's generator), `n_trial` (steps before `truncated`, this
episode only; e.g. the protocol's 5-trial learning episodes on the body of 10-trial evaluation episodes).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from olfc.body import BodyState
from olfc.control.base import FeedbackController, check_theta_ref
from olfc.control.health import BodyHealthMonitor
from olfc.control.safety import SafetyGuard
from olfc.envs.observation import observation, observation_space
from olfc.envs.render import FreeCameraRenderer
from olfc.errors import ConfigError, TensionLimitError
from olfc.geometric import GeometricModel
from olfc.protocol import ProtocolConfig, TransitionObserver, feedback_step
from olfc.sim import SimArmConfig, SimulatedArm

__all__ = ["MusculoskeletalArmEnv"]

#: Default target tolerance of `terminated` [deg] on ‖θ_ref − θ‖₂.
TOLERANCE_DEG = 1.0


class _GivenAction(FeedbackController):
    """The 'controller' of an environment step: it answers with the agent's action."""

    name = "action"

    def __init__(self, action: np.ndarray, joint_limits: np.ndarray) -> None:
        self.action, self.joint_limits = action, joint_limits

    def delta_length(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        return self.action


class MusculoskeletalArmEnv(gym.Env):
    """The simulated arm driven by length changes Δl [m] toward a target posture θ_ref [rad] (module docstring).

    Args:
        body_seed: seed of the simulated body's manufacturing errors (a reset option can change it).
        target_deg: θ_ref [deg], one angle per joint (None: the design's reference posture, the paper's θ_0 on
            the default design).
        n_trial: feedback steps before `truncated` (default: the protocol's N_trial^max).
        tolerance_deg: `terminated` once ‖θ_ref − θ‖₂ ≤ this [deg]; None: never (every trial runs, as in the
            protocol).
        protocol: C_length, command duration, f_const, start box, soft tension limit, body-health check (None: the
            protocol's defaults with the design's start box).
        body_config: `olfc.sim.SimArmConfig` overrides (e.g. `payload_kg`, `design`), passed to the body factory.
        learner: an online learner (`olfc.protocol.TransitionObserver`) that observes every executed step, or None.
        render_mode: None or "rgb_array" (a free camera beside the body; `width` × `height` [px]).
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 1.0 / ProtocolConfig().command_duration_s}
    #: the options `reset` accepts
    reset_options: ClassVar[tuple[str, ...]] = ("body_seed", "target_deg", "start_deg", "n_trial")

    def __init__(
        self,
        body_seed: int = 0,
        target_deg: Sequence[float] | None = None,
        n_trial: int | None = None,
        tolerance_deg: float | None = TOLERANCE_DEG,
        protocol: ProtocolConfig | None = None,
        body_config: dict | None = None,
        learner: TransitionObserver | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ) -> None:
        self.body_config = dict(body_config or {})
        design = SimArmConfig(**self.body_config).get_design()
        self.protocol = protocol or ProtocolConfig(start_range_deg=design.start_range_deg.copy())
        if not isinstance(self.protocol, ProtocolConfig):
            raise ConfigError(f"protocol must be an olfc.protocol.ProtocolConfig, got {self.protocol!r}")
        self.n_trial = self.protocol.n_trial_max if n_trial is None else _count("n_trial", n_trial, 1)
        if tolerance_deg is not None and not (np.isfinite(tolerance_deg) and tolerance_deg >= 0):
            raise ConfigError(f"tolerance_deg must be a finite angle >= 0 deg or None, got {tolerance_deg!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = self.metadata["render_modes"]
            raise ConfigError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
        self.tolerance_deg, self.render_mode, self.width, self.height = tolerance_deg, render_mode, width, height
        self.body_seed = _count("body_seed", body_seed, 0)
        self.learner = learner
        self._renderer: FreeCameraRenderer | None = None
        self._sensor_seed = 0
        self._build_body()
        self.theta_ref = self._initial_target(target_deg)
        self.observation_space = observation_space(self.body)
        c = self.protocol.c_length_m
        self.action_space = spaces.Box(-c, c, shape=(len(self.body.muscle_names),), dtype=np.float64)
        self._state: BodyState | None = None
        self._trial = 0
        self._stop: tuple[int, str, str | None] | None = None

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(body_seed={self.body_seed}, theta_ref_deg={np.round(np.rad2deg(self.theta_ref), 1)}"
            f", n_trial={self.n_trial}, tolerance_deg={self.tolerance_deg})"
        )

    # ------------------------------------------------------------------ the body and the episode start (hooks)
    def _make_body(self) -> SimulatedArm:
        """A fresh simulated arm (subclasses add a scene)."""
        return SimulatedArm(SimArmConfig(body_seed=self.body_seed, **self.body_config), seed=self._sensor_seed)

    def _build_body(self) -> None:
        """A fresh body and the geometric model calibrated to its zero posture."""
        self.close_renderer()
        self.body = self._make_body()
        self.geo = GeometricModel(self.body.design).with_zero_offset(self.body.zero_posture_lengths())

    def _initial_target(self, target_deg: Sequence[float] | None) -> np.ndarray:
        """θ_ref [rad] of the constructor's `target_deg`."""
        default = self.body.design.reference_posture_deg
        return self._target_rad(default if target_deg is None else target_deg, "target_deg")

    def _start_episode(self, options: dict) -> BodyState:
        """Reach the start posture, then the N_trial = 0 feed-forward move (sets `_stop` on a tension stop)."""
        if "start_deg" in options:
            start = self._target_rad(options["start_deg"], "start_deg")
        else:
            box = np.deg2rad(np.asarray(self.protocol.start_range_deg, float))  # (n_joints, 2)
            start = check_theta_ref(self.np_random.uniform(box[:, 0], box[:, 1]), self.body.joint_limits, "start")
        self._command(self.geo.motor_lengths(start), None)
        return self._command(self.geo.motor_lengths(self.theta_ref), 0)

    def _command(self, length_ref: np.ndarray, trial: int | None) -> BodyState:
        """A feed-forward command clipped to the motor travel; a tension stop at `trial` (not None) ends the episode."""
        lo, hi = self.body.length_range.T
        try:
            return self.body.command(np.clip(length_ref, lo, hi), duration=self.protocol.command_duration_s)
        except TensionLimitError as exc:
            if trial is not None:
                self._stop = (trial, str(exc), exc.muscle)
            return exc.state

    # --------------------------------------------------------------------------------------- gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(self.reset_options))
        if unknown:
            raise ConfigError(f"unknown reset options {unknown}; choose from {list(self.reset_options)}")
        rebuild = seed is not None
        if "body_seed" in options:
            body_seed = _count("body_seed", options["body_seed"], 0)
            rebuild = rebuild or body_seed != self.body_seed
            self.body_seed = body_seed
        if seed is not None:
            self._sensor_seed = int(seed) % 2**32
        if rebuild:
            self._build_body()
        if "target_deg" in options:
            self.theta_ref = self._target_rad(options["target_deg"], "target_deg")
        self._guard = SafetyGuard(self.protocol.c_length_m, self.protocol.soft_tension_N)
        h = self.protocol.health
        names = tuple(self.body.joint_names), tuple(self.body.muscle_names)
        self._health = None if h is None else BodyHealthMonitor(h, self.body.length_range, *names)
        self._trial, self._stop = 0, None
        self._episode_trials = _count("n_trial", options["n_trial"], 1) if "n_trial" in options else self.n_trial
        self._state = self._start_episode(options)
        return self._observation(), self._info(np.zeros(len(self.body.muscle_names)))

    def step(self, action):
        if self._state is None:
            raise ConfigError("call reset() before step()")
        n_muscles = len(self.body.muscle_names)
        self._trial += 1
        if self._stop is not None:  # stopped by the N_trial = 0 move: nothing more is sent
            executed = np.zeros(n_muscles)
        else:
            action = np.asarray(action, dtype=float).reshape(-1)
            given = _GivenAction(action, self.body.joint_limits)
            step = feedback_step(
                self.body,
                given,
                self._guard,
                self._state,
                self.theta_ref,
                self.protocol.command_duration_s,
                self.learner,
                self._health,
            )
            self._state, executed = step.state, step.executed_delta
            if step.stopped:
                self._stop = (self._trial, step.stop_reason, step.stopped_muscle)
        error = self._error_rad()
        reached = self.tolerance_deg is not None and np.rad2deg(error) <= self.tolerance_deg
        terminated = bool(reached or self._stop is not None)
        truncated = bool(not terminated and self._trial >= self._episode_trials)
        return self._observation(), -float(error), terminated, truncated, self._info(executed)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = FreeCameraRenderer(self.body.model, self.width, self.height)
        return self._renderer.render(self.body.data)

    def close(self) -> None:
        self.close_renderer()

    def close_renderer(self) -> None:
        """Free the renderer's GL context (a new one is made on the next `render`)."""
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------------------------------- helpers
    def measured_theta(self, state: BodyState) -> np.ndarray:
        """θ [rad] the observation reports for `state`: the joint sensors."""
        if state.theta is None:
            raise ConfigError("this environment needs joint sensors (body_config joint_sensors=True)")
        return state.theta

    def _error_rad(self) -> float:
        return float(np.linalg.norm(self.theta_ref - self.measured_theta(self._state)))

    def _observation(self) -> dict[str, np.ndarray]:
        return observation(self._state, self.measured_theta(self._state), self.theta_ref)

    def _info(self, executed: np.ndarray) -> dict:
        """Per-step facts: the trial number, ‖θ_ref − θ‖₂ [deg], the executed Δl [m], the body clock [s], stops."""
        stop = self._stop
        return {
            "trial": self._trial,
            "error_deg": float(np.rad2deg(self._error_rad())),
            "executed_delta_m": np.array(executed, dtype=float),
            "time_s": float(self._state.time),
            "stopped_at_trial": None if stop is None else stop[0],
            "stop_reason": "" if stop is None else stop[1],
            "stopped_muscle": None if stop is None else stop[2],
        }

    def _target_rad(self, values, name: str) -> np.ndarray:
        """Angles [deg] (one per joint) → [rad], checked against the body's joint limits (the error names the joint)."""
        try:
            deg = np.asarray(values, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{name} must be {len(self.body.joint_names)} angles [deg], got {values!r}") from exc
        return check_theta_ref(np.deg2rad(deg), self.body.joint_limits, name)


def _count(name: str, value, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise ConfigError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)
