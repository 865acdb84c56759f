import dataclasses

import numpy as np
import pytest

from olfc.body import BodyState
from olfc.control import BasicFeedback, GeometricFeedback, SafetyGuard, UnsafeCommandError
from olfc.errors import OlfcError
from olfc.networks.jmm import JMMConfig, JointMuscleMap, geometric_dataset
from olfc.sim.muscle import WireLaw

SMALL = JMMConfig(geometric_samples=10000, geometric_epochs=100)


@pytest.fixture(scope="module")
def small_jmm(geo):
    return JointMuscleMap.from_geometric(geo, SMALL, seed=0)


def _state(theta, tension):
    z = np.zeros(10)
    return BodyState(np.asarray(theta, float), z, np.asarray(tension, float), z, 0.0, np.zeros(10, bool))


@pytest.mark.parametrize("which", ["bfc", "geometric"])
def test_bfc_is_antisymmetric_at_fixed_tension(which, geo, small_jmm, rng):
    """Δl(θ1 → θ2) = −Δl(θ2 → θ1) when the tension is the same."""
    ctrl = BasicFeedback(small_jmm) if which == "bfc" else GeometricFeedback(geo)
    for _ in range(5):
        inside = np.array([15.0, 0.0, 0.0, -40.0, 0.0])  # ±30° around a posture inside the joint limits
        t1, t2 = np.deg2rad(rng.uniform(-30, 30, 5) + inside), np.deg2rad(rng.uniform(-30, 30, 5) + inside)
        f = rng.uniform(10, 100, 10)
        np.testing.assert_allclose(
            ctrl.delta_length(_state(t1, f), t2), -ctrl.delta_length(_state(t2, f), t1), atol=1e-7
        )  # float32 network: 0.1 µm round-off


def test_jmm_reproduces_geometric_model(geo, small_jmm):
    """Trained on geometric data, h(θ, f) matches h_geo + wire law within 2 mm RMS (held out).

    The default, larger training budget gives ~0.9 mm.
    """
    th, f, length = geometric_dataset(geo, SMALL, WireLaw(), 1000, seed=123)
    rms = np.sqrt(np.mean((small_jmm.lengths(th, f) - length) ** 2))
    assert rms < 2e-3, f"{rms * 1e3:.2f} mm"


def test_jmm_nan_is_a_clear_error(small_jmm):
    from olfc.errors import OlfcError

    with pytest.raises(OlfcError, match="NaN"):
        small_jmm.lengths(np.full(5, np.nan), 30.0)


def test_guard_clips_to_c_length_and_rejects_nan():
    """‖Δl‖ above C_length is scaled to C_length; smaller Δl pass unchanged; NaN raises."""
    guard = SafetyGuard(0.1)
    big = np.full(10, 0.1)
    clipped, was = guard.clip(big)
    assert was and abs(np.linalg.norm(clipped) - 0.1) < 1e-12
    np.testing.assert_allclose(clipped / np.linalg.norm(clipped), big / np.linalg.norm(big))
    small, was = guard.clip(np.full(10, 0.001))
    assert not was and np.allclose(small, 0.001)
    with pytest.raises(UnsafeCommandError):
        guard.clip(np.r_[np.zeros(9), np.nan])


def test_guard_stops_cleanly_on_over_tension(arm):
    """A Δl that winds every muscle 25 mm ends as a recorded stop, not an exception."""
    arm.reset()
    state = arm.state()
    outcome = SafetyGuard(0.1).execute(arm, state, np.full(10, -0.025))
    assert outcome.stopped and outcome.stopped_muscle in arm.muscle_names
    assert "limit" in outcome.stop_reason
    np.testing.assert_allclose(outcome.executed_delta, 0.0)
    assert outcome.state.tension.max() < arm.config.tension_limit_N


def test_checkpoint_round_trip(tmp_path, small_jmm, rng):
    """save → load gives the same outputs."""
    path = small_jmm.save(tmp_path / "jmm.pt")
    loaded = JointMuscleMap.load(path)
    th, f = rng.uniform(-0.5, 0.5, (4, 5)), rng.uniform(0, 100, (4, 10))
    np.testing.assert_allclose(loaded.lengths(th, f), small_jmm.lengths(th, f))


def test_corrupt_or_mismatched_checkpoint_is_a_clear_error(tmp_path, small_jmm):
    """Garbage weights, broken JSON, wrong muscle names or a missing file raise CheckpointError."""
    import json

    from olfc.networks import CheckpointError

    path = small_jmm.save(tmp_path / "jmm.pt")
    meta = json.loads(path.with_suffix(".json").read_text())
    path.write_bytes(b"not a torch file")
    with pytest.raises(CheckpointError, match="corrupt"):
        JointMuscleMap.load(path)
    path = small_jmm.save(tmp_path / "jmm.pt")
    path.with_suffix(".json").write_text("{broken")
    with pytest.raises(CheckpointError, match="JSON"):
        JointMuscleMap.load(path)
    meta["muscle_names"] = meta["muscle_names"][::-1]
    path.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="muscle_names"):
        JointMuscleMap.load(path)
    with pytest.raises(CheckpointError, match="does not exist"):
        JointMuscleMap.load(tmp_path / "missing.pt")


def test_geometric_feedback_needs_theta(geo):
    from olfc.errors import OlfcError

    state = dataclasses.replace(_state(np.zeros(5), np.zeros(10)), theta=None)
    with pytest.raises(OlfcError, match="joint sensors"):
        GeometricFeedback(geo).delta_length(state, np.zeros(5))


def test_soft_tension_limit_blocks_winding_of_tight_muscles():
    """Above the soft limit a muscle's Δl is clipped to ≥ 0; other muscles and lengthening pass."""
    guard = SafetyGuard(0.1, soft_tension_N=400.0)
    tension = np.array([500.0, 100.0] * 5)
    delta = np.array([-0.002, -0.002, 0.003, 0.001, -0.001, 0.0, 0.002, -0.004, -0.003, 0.001])
    out, changed = guard.soften(delta, tension)
    assert changed
    tight = tension > 400
    np.testing.assert_array_equal(out[~tight], delta[~tight])
    np.testing.assert_array_equal(out[tight], np.maximum(delta[tight], 0.0))
    assert SafetyGuard(0.1).soften(delta, tension)[1] is False


def test_slack_take_up_winds_slack_muscles_only():
    """Below the slack tension a muscle is wound by slack_step more than commanded; off by default."""
    guard = SafetyGuard(0.1, slack_tension_N=5.0, slack_step_m=0.002)
    tension = np.array([0.0, 3.0, 5.0, 80.0, 0.5, 200.0, 10.0, 0.0, 6.0, 4.9])
    delta = np.linspace(-0.002, 0.002, 10)
    out, changed = guard.take_up(delta, tension)
    slack = tension < 5.0
    assert changed and guard.taken_up == int(slack.sum())
    np.testing.assert_allclose(out[slack], delta[slack] - 0.002)
    np.testing.assert_array_equal(out[~slack], delta[~slack])
    assert SafetyGuard(0.1).take_up(delta, tension)[1] is False
    with pytest.raises(OlfcError, match="slack take-up"):
        SafetyGuard(0.1, slack_tension_N=5.0, slack_step_m=0.05)


def test_relieve_lengthens_tight_muscles_until_below_threshold(arm):
    """Relief after a co-contraction command leaves no muscle above the threshold and only lengthens."""
    arm.reset()
    state = SafetyGuard(0.1).execute(arm, arm.state(), np.full(10, -0.006)).state
    assert state.tension.max() > 150.0
    relieved = SafetyGuard(0.1).relieve(arm, state, threshold_N=150.0)
    assert relieved.tension.max() <= 150.0
    assert np.all(relieved.length_ref >= state.length_ref - 1e-12)
