"""Online learning phase between the before- and after-learning stamp runs (paper Fig. 10).

`n_episodes` episodes of `n_trials` feedback steps each: the stamp is moved (feed-forward, through the
guard) to a random start 40–60 mm from x_ref, then Type B steps toward a random near-stamp target
(x_ref + `target_offset` ± `target_box` [m], stamp axis vertical) with the learner on. The default box is centred
25 mm below x_ref, so the goals lie 5–45 mm above the paper: the network learns the body where the descent works,
not only around x_ref (docs/design_decisions.md). θ_cur comes from the same source as
the routine (vision θ_est or joint sensors); a step without a valid estimate issues no command and
is not learned. Units m, rad.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from olfc.control.safety import SafetyGuard
from olfc.errors import OlfcError
from stamp_task.metering import MeteredBody
from stamp_task.targets import StampIK

__all__ = ["LearningConfig", "LearningSummary", "learning_goal", "run_learning_phase"]


@dataclass(frozen=True)
class LearningConfig:
    """Episodes, trials per episode, target box half-widths (x, y, z) [m] around x_ref + `target_offset` [m] (body
    frame), start distance range [m]; a fraction `waypoint_fraction` of the episodes starts instead at the routine's
    last waypoint posture (`start_posture`) and aims at x_ref itself, so the first, large approach step of the task
    is among the learned transitions.
    relief_tension / slack_tension / slack_step: co-contraction relief and slack take-up, as in the routine."""

    n_episodes: int = 10
    n_trials: int = 5
    target_box: tuple[float, float, float] = (0.03, 0.03, 0.02)
    start_distance: tuple[float, float] = (0.04, 0.06)
    relief_tension: float = 300.0
    slack_tension: float | None = None
    slack_step: float = 0.002
    waypoint_fraction: float = 0.5
    target_offset: tuple[float, float, float] = (0.0, 0.0, -0.025)

    def __post_init__(self) -> None:
        if self.n_episodes < 0 or self.n_trials < 1:
            raise OlfcError(f"learning needs n_episodes >= 0 and n_trials >= 1, got {self.n_episodes}, {self.n_trials}")
        if len(self.target_offset) != 3 or not np.all(np.isfinite(self.target_offset)):
            raise OlfcError(f"target_offset must be 3 finite coordinates [m], got {self.target_offset}")
        if len(self.target_box) != 3 or not np.all(np.asarray(self.target_box) >= 0):
            raise OlfcError(f"target_box must be 3 half-widths >= 0 m, got {self.target_box}")


def learning_goal(x_ref: np.ndarray, rng: np.random.Generator, config: LearningConfig) -> np.ndarray:
    """A random goal [m] (3,) for one learning episode: uniform in the box `config.target_box` (half-widths) around
    x_ref + `config.target_offset` (body frame)."""
    box = np.asarray(config.target_box, float)
    return np.asarray(x_ref, float) + np.asarray(config.target_offset, float) + rng.uniform(-box, box)


@dataclass(frozen=True)
class LearningSummary:
    """Counts of the phase: episodes run, feedback commands, learned transitions, learner updates, holds,
    guard stops; per-episode final joint error [deg] (NaN if the last frame had no estimate); the body seconds of
    the phase [s] (the body clock: what the robot spends) and every length command the body received in it (the
    moves to the starts and the relief included)."""

    episodes: int
    commands: int
    learned: int
    updates: int
    holds: int
    guard_stops: int
    final_error_deg: list[float]
    body_time_s: float = 0.0
    body_commands: int = 0


def _observe(learner, before, after, theta_before, theta_after, executed) -> None:
    """Feed one executed command to `learner`: the learned statics (`observe_states`, rest states with θ from the
    source) or a transition network's online learner (`observe`)."""
    if hasattr(learner, "observe_states"):
        learner.observe_states(
            dataclasses.replace(before, theta=theta_before), dataclasses.replace(after, theta=theta_after), executed
        )
    else:
        learner.observe(theta_before, theta_after, executed, before.tension)


def run_learning_phase(
    arm,
    geo,
    controller,
    learner,
    source,
    ik: StampIK,
    x_ref: np.ndarray,
    theta_hint: np.ndarray,
    rng: np.random.Generator,
    config: LearningConfig | None = None,
    progress: Callable | None = None,
    start_posture: np.ndarray | None = None,
) -> LearningSummary:
    """Run the phase on `arm` (above the desk) with `learner` observing every executed feedback command."""
    cfg = config or LearningConfig()
    guard = SafetyGuard(slack_tension_N=cfg.slack_tension, slack_step_m=cfg.slack_step)
    learner.frozen = False
    updates0 = getattr(learner, "updates", 0)
    commands = learned = holds = stops = 0
    finals: list[float] = []
    arm = arm if isinstance(arm, MeteredBody) else MeteredBody(arm)
    start = arm.mark()
    state = arm.state()

    for ep in range(cfg.n_episodes):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        d[2] = abs(d[2])  # starts above or level with x_ref (never toward the desk)
        x_start = x_ref + rng.uniform(*cfg.start_distance) * d
        x_goal = learning_goal(x_ref, rng, cfg)
        from_waypoint = start_posture is not None and rng.uniform() < cfg.waypoint_fraction
        if from_waypoint:
            x_goal = np.asarray(x_ref, float)
        r_start = ik.solve(x_start, theta_hint, check=False)
        r_goal = ik.solve(x_goal, theta_hint, check=False)
        if (not from_waypoint and r_start.position_error > 0.002) or r_goal.position_error > 0.002:
            continue
        theta_start = np.asarray(start_posture, float) if from_waypoint else r_start.theta
        out = guard.execute(arm, state, geo.motor_lengths(theta_start) - state.length_ref)
        stops += int(out.stopped)
        state = guard.relieve(arm, out.state, cfg.relief_tension)
        controller.reset()
        m = source.measure(state)
        for _ in range(cfg.n_trials):
            if m.theta is None:
                holds += 1
                m = source.measure(state)
                continue
            before, theta_before, l_before = state, m.theta, state.length_ref
            out = guard.execute(
                arm, state, controller.delta_length(dataclasses.replace(state, theta=m.theta), r_goal.theta)
            )
            commands += 1
            stops += int(out.stopped)
            state = guard.relieve(arm, out.state, cfg.relief_tension)
            m = source.measure(state)
            if not out.stopped and m.theta is not None:
                # the executed change includes the co-contraction relief
                _observe(learner, before, state, theta_before, m.theta, state.length_ref - l_before)
                learned += 1
        finals.append(float(np.rad2deg(np.linalg.norm(m.theta - r_goal.theta))) if m.theta is not None else np.nan)
        if progress is not None:
            progress("learning", ep)
    learner.frozen = True
    use = arm.since(start)
    updates = getattr(learner, "updates", learned) - updates0
    return LearningSummary(
        cfg.n_episodes, commands, learned, updates, holds, stops, finals, use.body_time_s, use.commands
    )
