"""The trial protocol of the paper: episodes, and Graph_ave / Graph_raw as data (no plotting).

An episode: the start posture is reached by a feed-forward command (never teleported; hysteresis
depends on the path), then N_trial = 0 is the feed-forward move l_ref = h(θ_ref, f_const), then
N_trial^max feedback steps l_ref ← l_ref + guard(Δl), each one `feedback_step` (controller → guard → body
→ learner). The error is ‖θ_ref − θ_cur‖₂ over the body's joints. An optional learner observes each
executed feedback command as (θ, θ', Δl, f).

Random start postures are drawn uniformly from a design's start box (`Design.start_range_deg`); for the
default design, `START_RANGE_DEG`, a box around the paper's θ_0 well inside the joint limits (30° from
θ_0 per joint; E-p −100…−20°). Every size comes from the body (its joint and muscle names) or the design.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from tqdm import tqdm

from olfc.body import BodyState, MusculoskeletalBody
from olfc.control.base import FeedbackController, check_theta_ref
from olfc.control.health import BodyHealthMonitor, HealthConfig
from olfc.control.safety import SafetyGuard
from olfc.design import Design, get_design
from olfc.errors import ConfigError, OlfcError, TensionLimitError
from olfc.validation import check_int, check_number

__all__ = [
    "START_RANGE_DEG",
    "THETA_0_DEG",
    "EpisodeResult",
    "FeedbackStep",
    "GraphResult",
    "ProtocolConfig",
    "TransitionObserver",
    "command_posture",
    "draw_starts",
    "feedback_step",
    "parse_target_deg",
    "run_episode",
    "run_graph",
    "validate_target",
]

#: The paper's target posture θ_0 [deg]: the default design's reference posture.
THETA_0_DEG: tuple[float, ...] = get_design().reference_posture_deg

#: Box of random start postures of the default design [deg], (n_joints, 2) lower/upper per joint.
START_RANGE_DEG: np.ndarray = get_design().start_range_deg.copy()


class TransitionObserver(Protocol):
    """Anything that learns from executed commands (the online learner)."""

    def observe(
        self, theta: np.ndarray, theta_next: np.ndarray, delta_length: np.ndarray, tension: np.ndarray
    ) -> object: ...


@dataclass(frozen=True)
class ProtocolConfig:
    """Trial protocol settings (paper defaults).

    Attributes:
        n_trial_max: feedback steps per episode (N_trial^max).
        n_rand_max: random starts per graph (N_rand^max).
        f_const_N: tension of the feed-forward move h(θ_ref, f_const) [N].
        command_duration_s: duration of each command [s] (quasi-static, paper: 3 s).
        c_length_m: clip of ‖Δl‖₂ [m] (paper C_length = 100 mm).
        soft_tension_N: no further winding of a muscle above this tension [N] (None: off, the paper).
        start_range_deg: box of random starts [deg], (n_joints, 2) (default: the default design's).
        health: body-health check that stops an episode when a muscle does not respond or a joint does
            not follow (`olfc.control.health`); None: off.
    """

    n_trial_max: int = 10
    n_rand_max: int = 5
    f_const_N: float = 30.0
    command_duration_s: float = 3.0
    c_length_m: float = 0.1
    soft_tension_N: float | None = None
    start_range_deg: np.ndarray = field(default_factory=lambda: START_RANGE_DEG.copy())
    health: HealthConfig | None = field(default_factory=HealthConfig)

    def __post_init__(self) -> None:
        check_int("ProtocolConfig", "n_trial_max", self.n_trial_max, 0)
        check_int("ProtocolConfig", "n_rand_max", self.n_rand_max, 1)
        check_number("ProtocolConfig", "f_const_N", self.f_const_N, 0.0)
        check_number("ProtocolConfig", "command_duration_s", self.command_duration_s, 0.0, 600.0, open_lo=True)
        check_number("ProtocolConfig", "c_length_m", self.c_length_m, 0.0, 1.0, open_lo=True)
        if self.soft_tension_N is not None:
            check_number("ProtocolConfig", "soft_tension_N", self.soft_tension_N, 0.0, open_lo=True)


@dataclass(frozen=True)
class EpisodeResult:
    """One episode. Angles [rad] unless the name says deg; per-trial arrays have n_trial_max + 1 rows.

    A stopped episode (tension limit) repeats its last measured values for the remaining trials.
    """

    theta_ref: np.ndarray
    start_theta: np.ndarray
    error_deg: np.ndarray
    tension_norm_N: np.ndarray
    peak_tension_N: float
    slack_count: np.ndarray
    theta: np.ndarray  # (n_trial_max + 1, n_joints) θ_cur after each trial
    stopped_at_trial: int | None = None
    stop_reason: str = ""
    stopped_muscle: str | None = None


@dataclass(frozen=True)
class GraphResult:
    """Graph_raw (per start) and Graph_ave (mean, variance over starts) of one controller."""

    episodes: list[EpisodeResult]

    @property
    def raw_deg(self) -> np.ndarray:
        """(n_rand, n_trial + 1) errors [deg]."""
        return np.array([e.error_deg for e in self.episodes])

    @property
    def mean_deg(self) -> np.ndarray:
        return self.raw_deg.mean(axis=0)

    @property
    def var_deg2(self) -> np.ndarray:
        return self.raw_deg.var(axis=0)

    @property
    def tension_norm_raw_N(self) -> np.ndarray:
        return np.array([e.tension_norm_N for e in self.episodes])

    def summary(self) -> dict:
        """JSON-ready dict: raw/mean/var of errors and tension norms, peaks and stops."""
        return {
            "mean_deg": self.mean_deg,
            "var_deg2": self.var_deg2,
            "raw_deg": self.raw_deg,
            "tension_norm_N": self.tension_norm_raw_N.mean(axis=0),
            "tension_norm_var_N2": self.tension_norm_raw_N.var(axis=0),
            "peak_tension_N": max(e.peak_tension_N for e in self.episodes),
            "slack_count_mean": np.mean([e.slack_count for e in self.episodes], axis=0),
            "stops": [
                {
                    "episode": i,
                    "trial": e.stopped_at_trial,
                    "muscle": e.stopped_muscle,
                    "reason": e.stop_reason,
                }
                for i, e in enumerate(self.episodes)
                if e.stopped_at_trial is not None
            ],
        }


def parse_target_deg(text: str, design: Design | str | None = None) -> np.ndarray:
    """'a,b,...' [deg], one angle per joint of `design` (None: the default) → θ_ref [rad], (n_joints,); a clear
    error for anything else."""
    d = get_design(design)
    parts = [p for p in str(text).replace(" ", "").split(",") if p]
    try:
        values = np.array([float(p) for p in parts])
    except ValueError as exc:
        raise ConfigError(f"--target-deg must be {d.n_joints} comma-separated numbers in deg, got {text!r}") from exc
    if values.shape != (d.n_joints,) or not np.all(np.isfinite(values)):
        raise ConfigError(
            f"--target-deg must be {d.n_joints} finite numbers ({','.join(d.joint_names)}) in deg "
            f"for design {d.name!r}, got {text!r}"
        )
    return np.deg2rad(values)


def validate_target(
    theta_ref: np.ndarray, joint_limits: np.ndarray, joint_names: tuple[str, ...] | None = None
) -> np.ndarray:
    """Check θ_ref [rad], a finite (n_joints,) vector, against the joint limits [rad], (n_joints, 2); the error
    names the joint."""
    return check_theta_ref(theta_ref, joint_limits, name="target", joint_names=joint_names)


def draw_starts(rng: np.random.Generator, n: int, start_range_deg: np.ndarray | None = None) -> np.ndarray:
    """`n` random start postures [rad], (n, n_joints), uniform in the box [deg], (n_joints, 2) (None: the default
    design's `START_RANGE_DEG`; pass `design.start_range_deg` for another design)."""
    box = np.deg2rad(np.asarray(START_RANGE_DEG if start_range_deg is None else start_range_deg, dtype=float))
    return rng.uniform(box[:, 0], box[:, 1], size=(n, len(box)))


def command_posture(body: MusculoskeletalBody, geo, theta: np.ndarray, slack_m: float = 0.008) -> BodyState:
    """Command `geo.motor_lengths(theta)`; if a muscle hits its tension limit (the design model underestimates
    wrapped paths), retry once with every muscle `slack_m` [m] longer. Returns the body state."""
    try:
        return body.command(geo.motor_lengths(theta))
    except TensionLimitError:
        return body.command(geo.motor_lengths(theta) + slack_m)


@dataclass(frozen=True)
class FeedbackStep:
    """One executed feedback step.

    Attributes:
        state: the body state at rest after the command (after relaxing if the guard stopped it).
        executed_delta: the Δl the body executed [m], (n_muscles,) (zero if the guard stopped the command).
        stopped: True if the episode must stop here: the guard's tension stop or the body-health check.
        stop_reason: why it stopped ("" if it goes on).
        stopped_muscle: the muscle named by the stop (None if none).
        learned: True if the learner observed the step.
    """

    state: BodyState
    executed_delta: np.ndarray
    stopped: bool = False
    stop_reason: str = ""
    stopped_muscle: str | None = None
    learned: bool = False


def feedback_step(
    body: MusculoskeletalBody,
    controller: FeedbackController,
    guard: SafetyGuard,
    state: BodyState,
    theta_ref: np.ndarray,
    duration_s: float = 3.0,
    learner: TransitionObserver | None = None,
    health: BodyHealthMonitor | None = None,
) -> FeedbackStep:
    """The one feedback step: controller → guard → body → learner.

    The controller proposes Δl [m] from `state` toward `theta_ref` [rad]; the guard clips and executes it as a
    command of `duration_s` [s]; the body-health check (if any) looks at the executed command; the learner (if
    any) observes (θ, θ', executed Δl, f) unless the step stopped. `state` must carry θ (sensors or θ_est).
    """
    theta_before, tension_before = _theta(state), state.tension
    delta = controller.delta_length(state, theta_ref)
    outcome = guard.execute(body, state, delta, duration_s, theta_ref=theta_ref)
    after = outcome.state
    if outcome.stopped:
        return FeedbackStep(after, outcome.executed_delta, True, outcome.stop_reason, outcome.stopped_muscle)
    sick = "" if health is None else health.observe(state, after, outcome.executed_delta, theta_ref)
    if sick:
        return FeedbackStep(after, outcome.executed_delta, True, sick, health.muscle)
    if learner is None:
        return FeedbackStep(after, outcome.executed_delta)
    if hasattr(learner, "observe_states"):
        learner.observe_states(state, after, outcome.executed_delta)
    else:
        learner.observe(theta_before, _theta(after), outcome.executed_delta, tension_before)
    return FeedbackStep(after, outcome.executed_delta, learned=True)


def run_episode(
    body: MusculoskeletalBody,
    controller: FeedbackController,
    theta_ref: np.ndarray,
    start: np.ndarray,
    feedforward: Callable[[np.ndarray], np.ndarray] | None,
    config: ProtocolConfig = ProtocolConfig(),
    learner: TransitionObserver | None = None,
    start_feedforward: Callable[[np.ndarray], np.ndarray] | None = None,
) -> EpisodeResult:
    """One episode from `start` [rad] toward `theta_ref` [rad] (see the module docstring).

    `feedforward(θ) -> l_ref` gives the N_trial = 0 move (None: trial 0 is the start itself);
    `start_feedforward` reaches the start posture (default: `feedforward`).
    """
    names = tuple(body.joint_names)
    theta_ref = check_theta_ref(theta_ref, body.joint_limits, joint_names=names)
    start = check_theta_ref(start, body.joint_limits, "start", joint_names=names)
    guard = SafetyGuard(config.c_length_m, config.soft_tension_N)
    health = None
    if config.health is not None:
        health = BodyHealthMonitor(config.health, body.length_range, names, tuple(body.muscle_names))
    controller.reset()
    reach = start_feedforward or feedforward
    if reach is None:
        raise OlfcError("run_episode needs a feed-forward model to reach the start posture")
    lo, hi = body.length_range.T
    try:
        state = body.command(np.clip(reach(start), lo, hi), duration=config.command_duration_s)
    except TensionLimitError as exc:
        state = exc.state
    start_theta = _theta(state)
    stop: tuple[int, str, str | None] | None = None
    if feedforward is not None:
        try:
            state = body.command(np.clip(feedforward(theta_ref), lo, hi), duration=config.command_duration_s)
        except TensionLimitError as exc:
            state, stop = exc.state, (0, str(exc), exc.muscle)
    records = [state]
    peak = float(state.tension.max())
    for trial in range(1, config.n_trial_max + 1):
        if stop is not None:
            records.append(records[-1])
            continue
        step = feedback_step(body, controller, guard, state, theta_ref, config.command_duration_s, learner, health)
        state = step.state
        peak = max(peak, float(state.tension.max()))
        if step.stopped:
            stop = (trial, step.stop_reason, step.stopped_muscle)
        records.append(state)
    thetas = np.array([_theta(s) for s in records])
    return EpisodeResult(
        theta_ref=np.asarray(theta_ref, float),
        start_theta=start_theta,
        error_deg=np.rad2deg(np.linalg.norm(thetas - theta_ref, axis=1)),
        tension_norm_N=np.array([np.linalg.norm(s.tension) for s in records]),
        peak_tension_N=peak,
        slack_count=np.array([int(s.slack.sum()) for s in records]),
        theta=thetas,
        stopped_at_trial=None if stop is None else stop[0],
        stop_reason="" if stop is None else stop[1],
        stopped_muscle=None if stop is None else stop[2],
    )


def run_graph(
    body: MusculoskeletalBody,
    controller: FeedbackController,
    theta_ref: np.ndarray,
    starts: Sequence[np.ndarray],
    feedforward: Callable[[np.ndarray], np.ndarray] | None,
    config: ProtocolConfig = ProtocolConfig(),
    learner: TransitionObserver | None = None,
    start_feedforward: Callable[[np.ndarray], np.ndarray] | None = None,
    progress: bool = False,
    desc: str = "episodes",
) -> GraphResult:
    """Graph_raw / Graph_ave data: one episode per start posture, in order."""
    validate_target(theta_ref, body.joint_limits, tuple(body.joint_names))
    episodes = [
        run_episode(body, controller, theta_ref, s, feedforward, config, learner, start_feedforward)
        for s in tqdm(starts, desc=desc, disable=not progress, leave=False)
    ]
    return GraphResult(episodes)


def _theta(state: BodyState) -> np.ndarray:
    if state.theta is None:
        raise OlfcError("the protocol measures ‖θ_ref − θ_cur‖ and needs θ_cur (joint sensors or θ_est)")
    return state.theta
