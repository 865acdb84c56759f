import dataclasses

import numpy as np
import pytest

from olfc.body import BodyState, MusculoskeletalBody
from olfc.design import get_design
from olfc.errors import InvalidCommandError, TensionLimitError
from olfc.sim import SimArmConfig, SimulatedArm, scenario_config

MUSCLE_NAMES = get_design().muscle_names

THETA_0 = np.deg2rad([30, -30, 30, -60, 30])


def _states_equal(a: BodyState, b: BodyState) -> bool:
    return (
        np.array_equal(a.theta, b.theta)
        and np.array_equal(a.length, b.length)
        and np.array_equal(a.tension, b.tension)
        and np.array_equal(a.length_ref, b.length_ref)
        and a.time == b.time
    )


def test_implements_body_protocol(arm):
    """SimulatedArm is a MusculoskeletalBody with 5 joints and 10 muscles."""
    assert isinstance(arm, MusculoskeletalBody)
    assert arm.joint_limits.shape == (5, 2) and arm.length_range.shape == (10, 2)
    assert len(arm.muscle_names) == 10 and len(arm.joint_names) == 5


def test_tensions_never_negative(arm, geo, rng):
    """Over random posture commands, every sampled tension is >= 0 and slack means < threshold."""
    arm.reset()
    lim = np.deg2rad([[-10, 60], [-60, 10], [-40, 40], [-100, 0], [-50, 50]])
    for q in rng.uniform(lim[:, 0], lim[:, 1], size=(6, 5)):
        s = arm.command(geo.motor_lengths(q), duration=1.0)
        assert np.all(s.tension >= 0)
        np.testing.assert_array_equal(s.slack, s.tension < arm.config.slack_threshold_N)


def test_same_seed_same_trajectory(geo):
    """Two arms with the same seeds give bit-identical states after the same commands."""
    a, b = SimulatedArm(SimArmConfig(body_seed=3), seed=1), SimulatedArm(SimArmConfig(body_seed=3), seed=1)
    for q in (THETA_0, THETA_0 / 2):
        sa, sb = a.command(geo.motor_lengths(q)), b.command(geo.motor_lengths(q))
        assert _states_equal(sa, sb)


def test_different_body_seeds_give_different_bodies():
    """Manufacturing errors depend on body_seed: path lengths differ by more than 0.5 mm somewhere."""
    a, b = SimulatedArm(SimArmConfig(body_seed=0)), SimulatedArm(SimArmConfig(body_seed=1))
    q = np.vstack([np.zeros(5), THETA_0])
    assert np.abs(a.path_lengths(q) - b.path_lengths(q)).max() > 5e-4


@pytest.mark.parametrize("body_seed", [0, 1, 2])
def test_no_tendon_length_jumps(body_seed, rng):
    """Sweeping each joint over its range (0.35° steps) never changes a path length by > 1 mm.

    The largest moment arm is < 90 mm, so a smooth path changes < 0.55 mm per step; a wrap
    that snaps to the other side of its geom jumps by several mm.
    """
    arm = SimulatedArm(SimArmConfig(body_seed=body_seed))
    lim = arm.joint_limits
    for base in rng.uniform(lim[:, 0], lim[:, 1], size=(8, 5)):
        for j in range(5):
            q = np.tile(base, (401, 1))
            q[:, j] = np.linspace(lim[j, 0], lim[j, 1], 401)
            steps = np.abs(np.diff(arm.path_lengths(q), axis=0))
            assert steps.max() < 1e-3, f"jump of {steps.max() * 1e3:.2f} mm sweeping joint {j}"


@pytest.mark.parametrize(
    "bad",
    [
        np.full(10, np.nan),
        np.r_[np.zeros(9), np.inf],
        np.zeros(9),
        np.zeros((2, 10)),
        "ten metres",
    ],
)
def test_command_rejects_bad_input_and_leaves_state(arm, bad):
    """NaN/inf, wrong shape or non-numeric lengths raise InvalidCommandError; nothing moved."""
    before = arm.state()
    with pytest.raises(InvalidCommandError):
        arm.command(bad)
    assert _states_equal(before, arm.state())


def test_command_rejects_out_of_range_lengths(arm):
    """A length beyond the motor travel is rejected, naming the muscle; nothing moved."""
    before = arm.state()
    target = before.length_ref.copy()
    target[6] = arm.length_range[6, 1] + 0.01
    with pytest.raises(InvalidCommandError, match="biceps"):
        arm.command(target)
    assert _states_equal(before, arm.state())


def test_body_at_rest_after_command(arm, geo):
    """After command(settle=True) the joints are still: holding 2 s more moves them < 0.01°."""
    arm.reset()
    s = arm.command(geo.motor_lengths(THETA_0))
    assert np.abs(arm.data.qvel).max() < arm.config.settle_velocity_rad_s
    s2 = arm.command(s.length_ref, duration=2.0)
    assert np.abs(np.rad2deg(s2.theta - s.theta)).max() < 0.01


def test_theta_none_without_joint_sensors(geo):
    """With joint sensors off the state has theta None; lengths and tensions are still there."""
    arm = SimulatedArm(scenario_config("no_joint_sensors"))
    s = arm.command(geo.motor_lengths(THETA_0 / 2), duration=1.0)
    assert s.theta is None and s.tension.shape == (10,)


def test_tension_limit_stops_and_relaxes(arm):
    """Winding every muscle 25 mm at once exceeds the limit: error names a muscle, arm relaxes."""
    arm.reset()
    before = arm.state()
    with pytest.raises(TensionLimitError) as info:
        arm.command(before.length_ref - 0.025)
    err = info.value
    assert err.muscle in MUSCLE_NAMES and err.tension > err.limit
    after = arm.state()
    assert after.tension.max() < arm.config.tension_limit_N
    np.testing.assert_allclose(after.length_ref, before.length_ref)
    np.testing.assert_allclose(after.length, before.length)


def test_slack_takeup_keeps_muscles_taut(geo):
    """With slack take-up no muscle ends slack; without it the same command leaves some slack."""
    target = geo.motor_lengths(THETA_0)
    plain = SimulatedArm(SimArmConfig()).command(target)
    taut = SimulatedArm(SimArmConfig(slack_takeup=True)).command(target)
    assert plain.slack.any()
    assert not taut.slack.any()
    assert np.all(taut.length <= target + 1e-12)


def test_payload_and_bent_torso_change_the_posture(geo):
    """The same command ends elsewhere with 3.6 kg in the hand or the torso bent 45°."""
    target = geo.motor_lengths(THETA_0)
    normal = SimulatedArm(SimArmConfig()).command(target).theta
    for name in ("payload", "bent"):
        other = SimulatedArm(scenario_config(name)).command(target).theta
        assert np.abs(np.rad2deg(other - normal)).max() > 1.0, name


def test_sensor_noise_and_quantisation():
    """theta noise is seeded; quantisation puts readings on the grid."""
    cfg = SimArmConfig(theta_noise_deg=0.5, theta_resolution_deg=0.1)
    a, b = SimulatedArm(cfg, seed=4), SimulatedArm(cfg, seed=4)
    ta, tb = a.state().theta, b.state().theta
    np.testing.assert_array_equal(ta, tb)
    steps = np.rad2deg(ta) / 0.1
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    clean = SimulatedArm(dataclasses.replace(cfg, theta_noise_deg=0.0, theta_resolution_deg=0.0))
    assert not np.array_equal(clean.state().theta, ta)
