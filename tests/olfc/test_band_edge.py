"""The band-edge controller's model against the simulated body, the oracle's construction, snapshots."""

import numpy as np
import pytest

from olfc.control.band_edge import BandEdgeConfig, BandEdgeController
from olfc.errors import ConfigError
from olfc.experiments.common import make_arm
from olfc.protocol import THETA_0_DEG
from olfc.sim.oracle import OracleController
from olfc.statics import LearnedStatics, StaticsConfig
from tests.olfc.fakes import LinearFakeBody

THETA_0 = np.deg2rad(THETA_0_DEG)


@pytest.fixture(scope="module")
def arm_geo():
    return make_arm(0, 0)


def _rest_near(arm, geo, theta):
    """A rest state of the true body reached by the geometric feed-forward to `theta` [rad]."""
    arm.reset()
    return arm.command(geo.motor_lengths(theta))


def test_rest_torque_lies_in_the_friction_band(arm_geo):
    """At rest, the design's driving torque −Gᵀf − g (measured tensions) lies within the true band
    (the simulator's friction) plus a model error of at most 1.5 N·m per joint."""
    arm, geo = arm_geo
    statics = LearnedStatics(geo)
    mu = np.asarray(arm.config.joint_friction_Nm)
    for offset in (np.zeros(5), np.deg2rad([5, -5, 5, -10, 5])):
        state = _rest_near(arm, geo, THETA_0 + offset)
        d = statics.driving_torque_Nm(state.theta, state.tension)
        assert np.all(np.abs(d) <= mu + 1.5), d


def test_a_held_plan_predicts_and_gets_no_motion(arm_geo):
    """Asked for the posture it rests at, the model plans a rest inside every friction band: the joints do
    not move (< 0.3°), although the command changes the tensions."""
    arm, geo = arm_geo
    state = _rest_near(arm, geo, THETA_0)
    controller = BandEdgeController(LearnedStatics(geo, edge_prior_Nm=np.asarray(arm.config.joint_friction_Nm)))
    dl = controller.delta_length(state, state.theta)
    assert np.linalg.norm(dl) > 1e-4  # the tensions are re-planned, not left alone
    after = arm.command(state.length + dl)
    assert np.max(np.abs(np.rad2deg(after.theta - state.theta))) < 0.3


def test_measured_path_matches_the_true_path_of_taut_muscles(arm_geo):
    """l_motor + x(f) of a taut muscle is its true path length (the wire law is the design's)."""
    arm, geo = arm_geo
    state = _rest_near(arm, geo, THETA_0)
    measured = LearnedStatics(geo).measured_path(state)
    taut = np.isfinite(measured)
    assert taut.sum() >= 5
    true = arm.path_lengths(arm.true_theta())[0]
    assert np.max(np.abs(measured[taut] - true[taut])) < 1e-4


def test_learned_moment_arms_approach_the_true_body(arm_geo):
    """From 20 rests around θ_0 the learned Jacobian is within 30 % of the design's error of the true
    body's moment arms ∂l/∂θ (finite differences of the true paths), for every joint."""
    arm, geo = arm_geo
    statics = LearnedStatics(geo)
    rng = np.random.default_rng(1)
    arm.reset()
    for _ in range(20):
        offset = np.deg2rad(rng.uniform(-8.0, 8.0, 5))
        statics.observe_rest(arm.command(geo.motor_lengths(THETA_0 + offset) - 0.004))
    true = arm.moment_arms(THETA_0)  # (10, 5) [m/rad]
    design_error = np.sqrt(np.mean((statics.jacobian(THETA_0) - true) ** 2, axis=0))
    learned_error = np.sqrt(np.mean((statics.corrected_jacobian(THETA_0) - true) ** 2, axis=0))
    assert np.all(learned_error < 0.3 * design_error), (learned_error, design_error)


def test_edges_are_learned_on_the_side_of_the_motion(arm_geo):
    """After a move that breaks joints away, the design's driving torque of each moved joint has the sign
    of its motion on the true body (it rests on its approach edge), and that torque is the edge learned."""
    arm, geo = arm_geo
    statics = LearnedStatics(geo)
    before = _rest_near(arm, geo, THETA_0)
    after = arm.command(geo.motor_lengths(THETA_0 + np.deg2rad([10, -10, 10, -15, 10])))
    statics.observe_move(before, after)
    moved = np.abs(after.theta - before.theta) > np.deg2rad(0.3)
    assert moved.any()
    edges = statics.edge_torque_Nm()
    d = statics.driving_torque_Nm(after.theta, after.tension, statics.corrected_jacobian(after.theta))
    for j in np.flatnonzero(moved):
        side = int(after.theta[j] > before.theta[j])
        assert np.sign(d[j]) == (1.0 if side else -1.0), (j, d[j])
        assert edges[j, side] == pytest.approx(d[j])


def test_frozen_statics_learn_nothing(arm_geo):
    arm, geo = arm_geo
    statics = LearnedStatics(geo)
    statics.frozen = True
    before = _rest_near(arm, geo, THETA_0)
    after = arm.command(geo.motor_lengths(THETA_0 + np.deg2rad([10, -10, 10, -15, 10])))
    statics.observe_move(before, after)
    assert repr(statics).startswith("LearnedStatics(rest_samples=0, edge_samples=0")


def test_snapshot_restore_replays_a_command_exactly(arm_geo):
    """The simulator is deterministic from a snapshot: the same command lands on the same θ (1e-9 rad)."""
    arm, geo = arm_geo
    state = _rest_near(arm, geo, THETA_0)
    snap = arm.snapshot()
    target = state.length + 0.003 * np.sign(np.arange(10) - 4.5)
    first = arm.command(target).theta
    arm.restore(snap)
    assert np.allclose(arm.state().theta, state.theta, atol=1e-12)
    second = arm.command(target).theta
    assert np.allclose(first, second, atol=1e-9)


def test_oracle_needs_a_simulated_arm(arm_geo):
    """The oracle rewinds the simulation, so only a `SimulatedArm` can build it."""
    _, geo = arm_geo
    with pytest.raises(ConfigError, match="SimulatedArm"):
        OracleController(LinearFakeBody(), geo)


def test_oracle_leaves_the_arm_where_it_was(arm_geo):
    """Its rollouts are undone: after a step is planned the arm is in the state it was given."""
    arm, geo = arm_geo
    state = _rest_near(arm, geo, THETA_0 + np.deg2rad([3, -3, 3, -3, 3]))
    oracle = OracleController(arm, geo, n_rollouts=3)
    oracle.delta_length(state, THETA_0)
    assert np.allclose(arm.state().theta, state.theta, atol=1e-12)
    assert oracle.rollouts == 3


@pytest.mark.parametrize(
    ("cls", "kwargs"),
    [
        (BandEdgeConfig, {"tension_min_N": 50.0}),
        (BandEdgeConfig, {"budget_growth": float("nan")}),
        (StaticsConfig, {"kernel_rad": 0.0}),
        (StaticsConfig, {"max_samples": 0}),
    ],
)
def test_bad_settings_are_config_errors(cls, kwargs):
    with pytest.raises(ConfigError):
        cls(**kwargs)
