"""Bad input to the public API ends in one of the package's own errors, naming the problem."""

import json
import warnings

import numpy as np
import pytest
import torch

from olfc.body import BodyState
from olfc.control import GeometricFeedback, SafetyGuard, TypeAController, TypeBController
from olfc.errors import ConfigError, InvalidCommandError, InvalidInputError, InvalidTargetError, OlfcError
from olfc.geometric import GeometricModel
from olfc.learning.online import OnlineConfig, OnlineLearner
from olfc.learning.pretraining import PretrainConfig, geometric_transitions, pretrained_network
from olfc.learning.store import StoreError
from olfc.networks.checkpoint import CacheWarning, CheckpointError
from olfc.networks.jmm import JMMConfig, JointMuscleMap
from olfc.networks.mlp import ScaledMLP
from olfc.networks.transition import TypeANetwork, TypeBNetwork, load_transition_network
from olfc.protocol import ProtocolConfig
from olfc.sim import SimArmConfig
from olfc.sim.muscle import WireLaw
from tests.olfc.fakes import LinearFakeBody

THETA = np.deg2rad([20.0, -20.0, 20.0, -50.0, 20.0])
TINY = PretrainConfig(samples=200, epochs=1, batch_size=100)


def _state(theta=THETA):
    z = np.zeros(10)
    return BodyState(np.asarray(theta, float), z + 0.3, np.full(10, 30.0), z + 0.3, 0.0, np.zeros(10, bool))


@pytest.fixture(scope="module")
def pool(geo):
    return geometric_transitions(geo, 50, TINY, seed=1)


@pytest.fixture(scope="module")
def controllers(geo, pool):
    b = TypeBNetwork.create()
    b.mlp.set_scaling(*b.inputs_targets(pool))
    return [GeometricFeedback(geo), TypeAController(TypeANetwork.create()), TypeBController(b, geo)]


@pytest.mark.parametrize("deg", [100.0, 400.0, -300.0])
def test_every_controller_refuses_a_target_outside_the_joint_limits(controllers, deg):
    theta_ref = np.deg2rad([deg, -30.0, 30.0, -60.0, 30.0])
    for ctrl in controllers:
        with pytest.raises(InvalidTargetError, match=rf"theta_ref S-r = {deg:.1f} deg is outside the joint limits"):
            ctrl.delta_length(_state(), theta_ref)


@pytest.mark.parametrize("bad", [np.zeros(4), np.zeros((5, 1)), "abc", None, [np.nan, 0, 0, -1, 0]])
def test_every_controller_refuses_a_target_of_the_wrong_form(controllers, bad):
    for ctrl in controllers:
        with pytest.raises(InvalidTargetError, match="theta_ref"):
            ctrl.delta_length(_state(), bad)


def test_the_guard_refuses_a_target_outside_the_joint_limits():
    body = LinearFakeBody()
    with pytest.raises(InvalidTargetError, match=r"E-p = 30\.0 deg"):
        SafetyGuard().execute(body, body.state(), np.zeros(10), theta_ref=np.deg2rad([0, 0, 0, 30, 0]))
    assert body.commands == 0


def test_geometric_model_rejects_nan_wrong_shapes_and_a_missing_design(geo, tmp_path):
    for bad in ([np.nan, 0, 0, 0, 0], np.full((6, 5), np.inf), np.zeros(4), np.zeros((2, 3)), "x"):
        with pytest.raises(InvalidInputError, match="theta"):
            geo.lengths(bad)
        with pytest.raises(InvalidInputError, match="theta"):
            geo.jacobian(bad)
    with pytest.raises(OlfcError, match=r"design MJCF .*missing.xml does not exist"):
        GeometricModel(tmp_path / "missing.xml")
    (tmp_path / "bad.xml").write_text("<mujoco><worldbody>")
    with pytest.raises(OlfcError, match=r"no metadata file bad\.json"):
        GeometricModel(tmp_path / "bad.xml")
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(OlfcError, match="cannot be loaded"):
        GeometricModel(tmp_path / "bad.xml")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("torso_bend_deg", float("nan"), "torso_bend_deg must be a finite number"),
        ("torso_bend_deg", 120.0, r"torso_bend_deg must be in \[-90, 90\]"),
        ("payload_kg", float("nan"), "payload_kg must be a finite number"),
        ("payload_kg", -1.0, "payload_kg must be >= 0"),
        ("joint_friction_Nm", (5.0, float("nan"), 1.5, 2.0, 0.5), "joint_friction_Nm must be finite"),
        ("joint_friction_Nm", (5.0, 5.0), "joint_friction_Nm needs 5 values"),
        ("timestep_s", float("inf"), "timestep_s must be a finite number"),
        ("body_seed", -1, "body_seed must be an integer >= 0"),
        ("wire", "stiff", "wire must be a WireLaw"),
    ],
)
def test_sim_arm_config_validates_in_post_init(field, value, message):
    with pytest.raises(ConfigError, match=message):
        SimArmConfig(**{field: value})


@pytest.mark.parametrize(("k1", "k2"), [(float("nan"), 1.0), (4000.0, 0.0), (-1.0, 2.5e6), (4000.0, float("inf"))])
def test_wire_law_validates(k1, k2):
    with pytest.raises(ConfigError, match="WireLaw"):
        WireLaw(k1, k2)


@pytest.mark.parametrize("duration", [None, "3", float("nan"), 0.0, -1.0, 1e12, True])
def test_command_duration_is_checked_before_anything_moves(arm, duration):
    arm.reset()
    before = arm.state()
    with pytest.raises(InvalidCommandError, match="duration must be a number of seconds"):
        arm.command(before.length_ref, duration=duration)
    assert arm.state().time == before.time


def test_checkpoint_extra_null_is_a_load_error(tmp_path):
    path = TypeANetwork.create().save(tmp_path / "a.pt")
    meta = json.loads(path.with_suffix(".json").read_text())
    path.with_suffix(".json").write_text(json.dumps({**meta, "extra": None}))
    with pytest.raises(CheckpointError, match="'extra' must be a JSON object"):
        load_transition_network(path, "A")


def test_checkpoint_context_that_does_not_fit_n_in_fails_at_load(tmp_path):
    path = TypeBNetwork.create(context="none").save(tmp_path / "b.pt")
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["extra"]["context"] = "tension"
    path.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="context 'tension' needs 25 inputs"):
        load_transition_network(path, "B")


def test_checkpoint_scaling_is_checked_against_the_weights(tmp_path):
    path = TypeANetwork.create().save(tmp_path / "a.pt")
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["scaling"]["in_std"] = [2.0] * 10
    path.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="scaling 'in_std' does not match"):
        load_transition_network(path, "A")


@pytest.mark.parametrize("damage", ["truncate", "no_json"])
def test_a_corrupt_cache_entry_is_rebuilt_with_a_warning(geo, tmp_path, damage):
    first = pretrained_network("A", geo, TINY, cache_dir=tmp_path)
    (entry,) = tmp_path.glob("pretrained_A_*.pt")
    if damage == "truncate":
        entry.write_bytes(entry.read_bytes()[:100])
    else:
        entry.with_suffix(".json").unlink()
    with pytest.warns(CacheWarning, match=entry.name):
        again = pretrained_network("A", geo, TINY, cache_dir=tmp_path)
    x = torch.zeros(1, 10)
    torch.testing.assert_close(again.mlp(x), first.mlp(x))  # rebuilt: the same seeded fit
    with warnings.catch_warnings():
        warnings.simplefilter("error", CacheWarning)
        pretrained_network("A", geo, TINY, cache_dir=tmp_path)  # the rebuilt entry loads cleanly


def test_checkpoint_writes_leave_no_temporary_files(tmp_path):
    TypeANetwork.create().save(tmp_path / "a.pt")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.pt"]


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: OnlineConfig(n_data=0), "n_data must be"),
        (
            lambda: OnlineConfig(c_length_m=float("nan")),
            "c_length_m",
        ),
        (lambda: OnlineConfig(noise_m=-0.001), "noise_m"),
        (lambda: PretrainConfig(samples=0), "samples must be"),
        (lambda: PretrainConfig(hidden=(40, 0)), "hidden must be"),
        (lambda: PretrainConfig(tension_range_N=(300.0, 0.0)), "low <= high"),
        (lambda: JMMConfig(lr=float("inf")), "JMMConfig.lr"),
        (lambda: ProtocolConfig(command_duration_s=1e12), "command_dur"),
        (lambda: ProtocolConfig(soft_tension_N=float("nan")), "soft_ten"),
    ],
)
def test_learning_and_protocol_configs_validate_in_post_init(make, message):
    with pytest.raises(ConfigError, match=message):
        make()


def test_jmm_input_of_the_wrong_form_is_an_input_error():
    jmm = JointMuscleMap(ScaledMLP(15, 10, (8,)))
    for theta, f in ((np.zeros(4), 30.0), (np.zeros(5), np.zeros(3)), (np.full(5, np.nan), 30.0), ("x", 1.0)):
        with pytest.raises(InvalidInputError, match="JMM input"):
            jmm.lengths(theta, f)


def test_online_learner_refuses_a_non_numeric_sample(geo, pool):
    learner = OnlineLearner(TypeANetwork.create(), pool, OnlineConfig(noise_m=0.005), rng=0)
    with pytest.raises(StoreError, match="delta_length"):
        learner.observe(THETA, THETA, "ten", np.zeros(10))
    with pytest.raises(StoreError, match="delta_length must hold 10"):
        learner.observe(THETA, THETA, np.zeros(4), np.zeros(10))
    assert len(learner.store) == 0


@pytest.mark.parametrize("bad", [np.zeros(4), np.full(5, np.nan), "abc"])
def test_validate_target_of_the_wrong_form_is_a_config_error(bad):
    from olfc.protocol import validate_target

    with pytest.raises(ConfigError, match="target"):
        validate_target(bad, np.deg2rad(np.tile([-90.0, 90.0], (5, 1))))


def test_run_episode_checks_target_and_start_before_anything_moves():
    from olfc.protocol import run_episode

    body = LinearFakeBody()
    ctrl = GeometricFeedback.__new__(GeometricFeedback)  # never asked: the episode is refused first
    with pytest.raises(InvalidTargetError, match=r"theta_ref S-y = 200\.0 deg"):
        run_episode(body, ctrl, np.deg2rad([0, 0, 200, -60, 0]), np.zeros(5), body.lengths)
    with pytest.raises(InvalidTargetError, match="start must have shape"):
        run_episode(body, ctrl, THETA, np.zeros(3), body.lengths)
    assert body.commands == 0


def test_calibration_save_into_a_missing_folder_is_a_calibration_error(tmp_path):
    from calibration.files import CalibrationError, save_calibration
    from tests.calibration.test_files import _cal

    with pytest.raises(CalibrationError, match="cannot write"):
        save_calibration(tmp_path / "missing" / "c.json", _cal())


def test_package_errors_print_as_one_bounded_line(geo):
    with pytest.raises(OlfcError) as info:
        geo.lengths(np.full((40, 5), np.nan))
    text = str(info.value)
    assert "\n" not in text and len(text) <= OlfcError.MAX_MESSAGE_CHARS and text.endswith("...")
    assert str(OlfcError("a\n  b")) == "a b"
