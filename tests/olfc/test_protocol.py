import dataclasses

import numpy as np
import pytest

from olfc.body import MusculoskeletalBody
from olfc.control.base import FeedbackController
from olfc.errors import ConfigError
from olfc.protocol import (
    ProtocolConfig,
    draw_starts,
    parse_target_deg,
    run_episode,
    run_graph,
    validate_target,
)

from .fakes import LinearFakeBody

THETA_REF = np.deg2rad([30, -30, 30, -60, 30])


class ExactBFC(FeedbackController):
    def __init__(self, body):
        self.body = body

    def delta_length(self, state, theta_ref):
        return self.body.lengths(theta_ref) - self.body.lengths(state.theta)


class Recorder:
    def __init__(self):
        self.seen = []

    def observe(self, theta, theta_next, delta_length, tension):
        self.seen.append((theta, theta_next, delta_length, tension))


def test_fake_body_implements_protocol():
    assert isinstance(LinearFakeBody(), MusculoskeletalBody)


def test_episode_counts_trials_and_commands():
    """One start move + one feed-forward move + N_trial feedback commands; N_trial + 1 errors."""
    body = LinearFakeBody()
    learner = Recorder()
    cfg = ProtocolConfig(n_trial_max=4)
    ff = lambda q: body.lengths(q) + 0.002  # noqa: E731 - a model 2 mm off everywhere
    ep = run_episode(body, ExactBFC(body), THETA_REF, np.zeros(5), ff, cfg, learner)
    assert body.commands == 1 + 1 + 4
    assert ep.error_deg.shape == (5,) and ep.theta.shape == (5, 5)
    assert len(learner.seen) == 4
    assert ep.error_deg[0] > 0.1  # the offset model misses at N_trial = 0
    assert ep.error_deg[1] < 1e-6  # exact BFC on a linear body converges in one step


def test_graph_runs_every_start_with_the_same_starts():
    """Graph_raw has one row per start; the same seed draws the same starts."""
    body = LinearFakeBody()
    starts = draw_starts(np.random.default_rng(3), 3)
    np.testing.assert_array_equal(starts, draw_starts(np.random.default_rng(3), 3))
    g = run_graph(body, ExactBFC(body), THETA_REF, starts, body.lengths, ProtocolConfig(n_trial_max=2))
    assert g.raw_deg.shape == (3, 3)
    assert g.mean_deg.shape == (3,) and g.var_deg2.shape == (3,)
    np.testing.assert_allclose(g.episodes[1].start_theta, starts[1], atol=1e-12)


def test_target_outside_limits_is_a_clear_error():
    """A target beyond a joint limit names the joint and the limits."""
    limits = LinearFakeBody().joint_limits
    with pytest.raises(ConfigError, match="E-p"):
        validate_target(np.deg2rad([30, -30, 30, 20, 30]), limits)


@pytest.mark.parametrize("text", ["1,2,3", "a,b,c,d,e", "1,2,3,4,nan"])
def test_parse_target_rejects_bad_text(text):
    with pytest.raises(ConfigError):
        parse_target_deg(text)


class _DeadMuscleBody(LinearFakeBody):
    """Muscle 3 carries no tension whatever is commanded; joints do not move (nothing pulls them)."""

    def state(self):
        s = super().state()
        s.tension[3] = 0.0
        return s

    def command(self, length_ref, duration=3.0, settle=True):
        self.commands += 1
        self.length_ref = np.asarray(length_ref, float).copy()
        return self.state()


class _WindMuscle3(FeedbackController):
    def delta_length(self, state, theta_ref):
        return -0.03 * (np.arange(10) == 3)  # wind muscle 3 by 30 mm per step


def test_a_muscle_that_does_not_respond_stops_the_episode():
    body = _DeadMuscleBody()
    ep = run_episode(
        body,
        _WindMuscle3(),
        THETA_REF,
        np.zeros(5),
        None,
        ProtocolConfig(n_trial_max=8),
        start_feedforward=body.lengths,
    )
    assert ep.stopped_at_trial == 3  # 90 mm wound after three steps (threshold 80 mm)
    assert ep.stopped_muscle == "latissimus"
    assert "muscle 'latissimus' does not respond: wound 90 mm" in ep.stop_reason
    assert body.commands == 1 + 3  # the start move, then nothing after the stop


class _StuckJointBody(LinearFakeBody):
    """E-p is seized: it stays where it is whatever is commanded; wires wound against it tighten."""

    def state(self):
        s = super().state()
        stretch = self.lengths(self.theta) - self.length_ref
        return dataclasses.replace(s, tension=np.maximum(30.0 + 4000.0 * stretch, 0.0))

    def command(self, length_ref, duration=3.0, settle=True):
        held = self.theta[3]
        super().command(length_ref, duration, settle)
        self.theta[3] = held
        return self.state()


def test_a_joint_that_does_not_follow_stops_the_episode():
    body = _StuckJointBody()
    target = np.deg2rad([30, -30, 30, -90, 30])
    ep = run_episode(
        body, ExactBFC(body), target, np.zeros(5), None, ProtocolConfig(n_trial_max=10), start_feedforward=body.lengths
    )
    assert ep.stopped_at_trial == 4 and ep.stopped_muscle is None
    assert "joint E-p does not follow: 4 commands" in ep.stop_reason and "90 deg from its target" in ep.stop_reason


def test_health_check_off_runs_every_trial():
    body = _StuckJointBody()
    target = np.deg2rad([30, -30, 30, -90, 30])
    cfg = ProtocolConfig(n_trial_max=6, health=None)
    ep = run_episode(body, ExactBFC(body), target, np.zeros(5), None, cfg, start_feedforward=body.lengths)
    assert ep.stopped_at_trial is None


def test_a_healthy_simulated_arm_is_not_flagged(arm, geo):
    """Geometric BFC on the simulated arm from a far start: every trial runs, no health stop."""
    from olfc.control import GeometricFeedback

    arm.reset()
    start = np.deg2rad([0, -60, 0, -100, 0])
    cfg = ProtocolConfig(n_trial_max=3, command_duration_s=1.0)
    ep = run_episode(arm, GeometricFeedback(geo), THETA_REF, start, geo.motor_lengths, cfg)
    assert ep.stopped_at_trial is None, ep.stop_reason


def test_a_muscle_without_stiffness_stops_an_episode_on_the_simulated_arm(geo):
    """The biceps loses its stiffness (a fault in the physics): its load cell reads 0 N while the controller
    winds it, and the episode stops naming it instead of running on 60° from the target."""
    from olfc.control import GeometricFeedback
    from olfc.sim import SimArmConfig, SimulatedArm

    arm = SimulatedArm(SimArmConfig(), seed=0)
    tendon = arm.model.tendon("biceps").id
    arm.model.tendon_stiffness[tendon], arm.model.tendon_stiffnesspoly[tendon] = 1e-3, 0.0
    arm.reset()
    start = np.deg2rad([10, -10, 10, -30, 10])
    ep = run_episode(arm, GeometricFeedback(geo), THETA_REF, start, geo.motor_lengths, ProtocolConfig(n_trial_max=6))
    assert ep.stopped_at_trial is not None and ep.stopped_at_trial <= 3
    assert ep.stopped_muscle == "biceps" and "muscle 'biceps' does not respond" in ep.stop_reason
    assert ep.error_deg[-1] > 50.0  # the fault is real: the arm is far from its target when it stops


class StopAfter(LinearFakeBody):
    """A linear body whose command number `n` hits the tension limit of muscle 0 (it relaxes and reports)."""

    def __init__(self, n: int) -> None:
        super().__init__()
        self.stop_at = n

    def command(self, length_ref, duration=3.0, settle=True):
        state = super().command(length_ref, duration, settle)
        if self.commands == self.stop_at:
            from olfc.errors import TensionLimitError

            raise TensionLimitError(self.muscle_names[0], 850.0, 800.0, state)
        return state


def test_the_feedback_step_learns_from_executed_commands_only():
    """One feedback step: controller → guard → body → learner. The learner sees (θ, θ', executed Δl, f) of a step
    that went through; a step the guard stopped is reported with its muscle and not learned."""
    from olfc.control.safety import SafetyGuard
    from olfc.protocol import feedback_step

    body, learner = LinearFakeBody(), Recorder()
    state = body.command(body.lengths(np.zeros(5)))
    step = feedback_step(body, ExactBFC(body), SafetyGuard(), state, THETA_REF, 3.0, learner)
    assert step.learned and not step.stopped and len(learner.seen) == 1
    theta, theta_next, delta, _ = learner.seen[0]
    assert np.allclose(theta, 0.0) and np.allclose(theta_next, THETA_REF, atol=1e-9)
    assert np.allclose(delta, step.state.length_ref - state.length_ref)

    body, learner = StopAfter(2), Recorder()
    state = body.command(body.lengths(np.zeros(5)))
    step = feedback_step(body, ExactBFC(body), SafetyGuard(), state, THETA_REF, 3.0, learner)
    assert step.stopped and not step.learned and learner.seen == []
    assert step.stopped_muscle == body.muscle_names[0] and step.stop_reason
