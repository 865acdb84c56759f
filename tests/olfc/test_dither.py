"""Dithered settling (`olfc.control.dither`): history-independent rest postures, pass-through, tension stops."""

import numpy as np
import pytest

from olfc.body import MusculoskeletalBody
from olfc.control.dither import DitherConfig, DitheredBody
from olfc.errors import OlfcError, TensionLimitError
from tests.olfc.fakes import LinearFakeBody


def _rest_spread_deg(arm, geo, command) -> np.ndarray:
    """Range [deg] per joint of the rest posture reached by one length command from four different sides."""
    theta = np.deg2rad([40.0, -20.0, 20.0, -80.0, 20.0])
    finals = []
    for sign in ([1, 1, 1, 1, 1], [-1, -1, -1, -1, -1], [1, -1, 1, -1, 1], [-1, 1, -1, 1, -1]):
        arm.command(geo.motor_lengths(theta + np.deg2rad(8.0) * np.array(sign)))
        command(geo.motor_lengths(theta))
        finals.append(arm.true_theta())
    f = np.rad2deg(np.array(finals))
    return f.max(axis=0) - f.min(axis=0)


def test_dither_makes_the_rest_posture_history_independent(arm, geo):
    plain = _rest_spread_deg(arm, geo, arm.command)
    body = DitheredBody(arm, geo, DitherConfig(), theta_hint=np.deg2rad([40.0, -20.0, 20.0, -80.0, 20.0]))
    dithered = _rest_spread_deg(arm, geo, body.command)
    assert plain.max() > 3.0  # the body has friction hysteresis to erase
    assert dithered.max() < 0.3 * plain.max(), (plain, dithered)
    assert body.dithers == 4 and body.dither_stops == 0


def test_dithered_body_is_a_body_and_passes_through_when_off():
    fake = LinearFakeBody()
    body = DitheredBody(fake, _FakeGeo(), DitherConfig(cycles=4))
    assert isinstance(body, MusculoskeletalBody)
    target = fake.l0 + 0.01
    body.command(target, settle=False)
    assert fake.commands == 1
    body.enabled = False
    body.command(target)
    assert fake.commands == 2
    body.enabled = True
    body.command(target)
    assert fake.commands == 2 + 1 + 2 * 4 + 1
    np.testing.assert_allclose(fake.length_ref, target)  # ends on the target itself
    assert body.active
    body.scale = 0.0
    assert not body.active
    n = fake.commands
    body.command(target)
    assert fake.commands == n + 1  # `active` is what decides: scale 0 sends the target plainly
    assert not DitheredBody(fake, _FakeGeo(), DitherConfig(cycles=0)).active


def test_dither_amplitude_decays_around_the_target():
    fake = _RecordingBody()
    body = DitheredBody(fake, _FakeGeo(), DitherConfig(amplitude=0.1, cycles=6, decay=0.5))
    target = fake.l0 + 0.02
    body.command(target)
    offsets = np.array([np.abs(c - target).max() for c in fake.sent[1:-1]])
    assert offsets[0] > 0 and np.all(np.diff(offsets[::2]) < 0)  # one decaying amplitude per cycle
    np.testing.assert_allclose(fake.sent[-1], target)
    body.scale = 0.0
    n = len(fake.sent)
    body.command(target)
    assert len(fake.sent) == n + 1  # zero amplitude: a plain settled command


def test_tension_stop_ends_the_dither_then_commands_the_target():
    fake = _RecordingBody(fail_at=3)
    body = DitheredBody(fake, _FakeGeo(), DitherConfig(cycles=10))
    target = fake.l0 + 0.01
    body.command(target)
    assert body.dither_stops == 1
    assert len(fake.sent) == 4  # ramp, one half-cycle, the stopped one, the target
    np.testing.assert_allclose(fake.sent[-1], target)


@pytest.mark.parametrize(
    "kwargs", [{"amplitude": -0.1}, {"cycles": -1}, {"decay": 0.0}, {"decay": 1.5}, {"half_cycle_s": 0.0}]
)
def test_bad_dither_config_is_a_clear_error(kwargs):
    with pytest.raises(OlfcError, match="dither needs"):
        DitherConfig(**kwargs)


class _FakeGeo:
    """Length Jacobian of a fixed random pattern (10, 5) [m/rad]."""

    def jacobian(self, theta):
        return np.random.default_rng(1).normal(0.0, 0.02, (10, 5))


class _RecordingBody(LinearFakeBody):
    """Records every command; the `fail_at`-th command raises the tension-limit stop."""

    def __init__(self, fail_at: int | None = None) -> None:
        super().__init__()
        self.sent: list[np.ndarray] = []
        self.fail_at = fail_at

    def command(self, length_ref, duration=3.0, settle=True):
        self.sent.append(np.asarray(length_ref, float).copy())
        if self.fail_at is not None and len(self.sent) == self.fail_at:
            raise TensionLimitError("biceps", 900.0, 800.0, self.state())
        return super().command(length_ref, duration, settle)


def test_experiments_use_a_dithered_body_only_when_asked():
    from olfc.errors import ConfigError
    from olfc.experiments.olfc_common import TargetExperiment, setup

    su = setup(TargetExperiment(dither_deg=10.0))
    assert isinstance(su.arm, DitheredBody) and np.isclose(np.rad2deg(su.arm.config.amplitude), 10.0)
    np.testing.assert_allclose(su.arm.theta_hint, su.theta_ref)
    assert not isinstance(setup(TargetExperiment()).arm, DitheredBody)
    with pytest.raises(ConfigError, match="dither"):
        TargetExperiment(dither_deg=-1.0)
