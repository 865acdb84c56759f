"""Property-based tests: random shapes, NaN/inf, out-of-range values and corrupt files into the public API.

Every call either returns a finite answer or raises one of the package's own errors (`OlfcError`); nothing
else may escape, and nothing may hang (every call here is bounded).
"""

import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import array_shapes, arrays

from calibration.files import calibration_from_dict, load_calibration
from olfc.control import GeometricFeedback, SafetyGuard
from olfc.control.base import check_theta_ref
from olfc.errors import OlfcError
from olfc.learning.store import TransitionStore
from olfc.networks.checkpoint import load_network
from olfc.networks.transition import TypeANetwork
from olfc.protocol import parse_target_deg
from olfc.sim import SimArmConfig
from olfc.sim.muscle import WireLaw

SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
wild_arrays = arrays(np.float64, array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=12), elements=floats)
near_arrays = st.one_of(
    wild_arrays,
    arrays(np.float64, 5, elements=st.floats(-4.0, 4.0)),
    arrays(np.float64, 10, elements=st.floats(-0.2, 0.2)),
)
anything = st.one_of(st.none(), st.booleans(), st.text(max_size=8), floats, st.integers(-(10**6), 10**6), near_arrays)


def _one_line(exc: OlfcError) -> None:
    """A package error reads as one bounded line."""
    text = str(exc)
    assert text and "\n" not in text and len(text) <= OlfcError.MAX_MESSAGE_CHARS


def _finite(x) -> bool:
    return bool(np.all(np.isfinite(np.asarray(x, dtype=float))))


@SETTINGS
@given(theta=anything)
def test_check_theta_ref_returns_a_valid_target_or_an_olfc_error(theta):
    try:
        out = check_theta_ref(theta)
    except OlfcError as exc:
        _one_line(exc)
        return
    assert out.shape == (5,) and _finite(out)


@SETTINGS
@given(theta=anything)
def test_geometric_lengths_are_finite_or_an_olfc_error(geo, theta):
    try:
        out = geo.lengths(theta)
    except OlfcError as exc:
        _one_line(exc)
        return
    assert _finite(out) and out.shape[-1] == 10


@SETTINGS
@given(theta_cur=near_arrays, theta_ref=anything)
def test_controller_answers_finite_or_an_olfc_error(geo, theta_cur, theta_ref):
    from olfc.body import BodyState

    z = np.zeros(10)
    try:
        state = BodyState(np.asarray(theta_cur, float), z, z + 30.0, z, 0.0, np.zeros(10, bool))
        out = GeometricFeedback(geo).delta_length(state, theta_ref)
    except OlfcError as exc:
        _one_line(exc)
        return
    assert out.shape == (10,) and _finite(out)


@SETTINGS
@given(delta=anything, c_length=st.floats(1e-4, 1.0))
def test_guard_clip_is_bounded_and_finite_or_an_olfc_error(delta, c_length):
    try:
        out, _ = SafetyGuard(c_length).clip(delta)
    except OlfcError as exc:
        _one_line(exc)
        return
    assert _finite(out) and np.linalg.norm(out) <= c_length * (1 + 1e-9)


@SETTINGS
@given(rows=st.lists(st.tuples(anything, anything, anything, anything), max_size=6), c_length=anything)
def test_store_add_keeps_only_finite_short_samples(tmp_path_factory, rows, c_length):
    path = tmp_path_factory.mktemp("store") / "s.jsonl"
    try:
        store = TransitionStore(c_length, path)
    except OlfcError as exc:
        _one_line(exc)
        return
    for row in rows:
        try:
            store.add(*row)
        except OlfcError as exc:
            _one_line(exc)
    again = TransitionStore(store.c_length, path)
    assert len(again) == len(store)
    b = again.batch()
    for k in ("theta", "theta_next", "delta_length", "tension"):
        assert _finite(getattr(b, k))
    assert np.all(np.linalg.norm(b.delta_length, axis=1) < store.c_length)


@SETTINGS
@given(data=st.binary(max_size=400), lines=st.lists(st.text(max_size=60), max_size=6))
def test_a_corrupt_store_file_loads_what_is_valid_or_raises_an_olfc_error(tmp_path_factory, data, lines):
    path = tmp_path_factory.mktemp("store") / "s.jsonl"
    good = {"theta": [0.1] * 5, "theta_next": [0.2] * 5, "delta_length": [0.001] * 10, "tension": [5.0] * 10}
    text = "\n".join([json.dumps(good), *lines, json.dumps(good)]) + "\n"
    path.write_bytes(text.encode("utf-8", "surrogatepass") + data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            store = TransitionStore(0.1, path)
        except OlfcError as exc:
            _one_line(exc)
            return
        assert len(store) >= 2  # both complete samples around the garbage are kept
        assert _finite(store.batch().theta) and _finite(store.batch().delta_length)
        store.add(np.zeros(5), np.zeros(5), np.zeros(10), np.zeros(10))
        assert len(TransitionStore(0.1, path)) == len(store)


@SETTINGS
@given(
    values=st.dictionaries(
        st.sampled_from(
            [
                "torso_bend_deg",
                "payload_kg",
                "timestep_s",
                "tension_limit_N",
                "zero_tension_N",
                "theta_noise_deg",
                "body_seed",
                "joint_friction_Nm",
                "settle_max_s",
                "wire",
            ]
        ),
        anything,
        max_size=3,
    )
)
def test_sim_arm_config_accepts_only_valid_values(values):
    try:
        cfg = SimArmConfig(**values)
    except OlfcError as exc:
        _one_line(exc)
        return
    for v in (cfg.torso_bend_deg, cfg.payload_kg, cfg.timestep_s, cfg.tension_limit_N, *cfg.joint_friction_Nm):
        assert math.isfinite(v)
    assert isinstance(cfg.wire, WireLaw)


@SETTINGS
@given(k1=anything, k2=anything, x=arrays(np.float64, 4, elements=st.floats(-0.05, 0.05)))
def test_wire_law_is_valid_or_an_olfc_error(k1, k2, x):
    try:
        law = WireLaw(k1, k2)
    except OlfcError as exc:
        _one_line(exc)
        return
    assert _finite(law.tension(x)) and np.all(law.tension(x) >= 0)
    assert _finite(law.elongation(np.abs(x) * 1e4))


@SETTINGS
@given(text=st.text(max_size=40))
def test_parse_target_deg_text(text):
    try:
        out = parse_target_deg(text)
    except OlfcError as exc:
        _one_line(exc)
        return
    assert out.shape == (5,) and _finite(out)


def _json_values():
    return st.recursive(
        st.one_of(st.none(), st.booleans(), st.integers(-(10**4), 10**4), floats, st.text(max_size=6)),
        lambda inner: st.one_of(st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=6), inner, max_size=5)),
        max_leaves=20,
    )


@SETTINGS
@given(
    mutation=st.tuples(
        st.sampled_from(
            [
                "camera",
                "markers",
                "T_body_camera",
                "T_hand_board",
                "schema_version",
                "camera.cx",
                "camera.width",
                "markers.desk_marker_id",
                "markers.hand_board.ids",
                "markers.hand_board",
            ]
        ),
        _json_values(),
    )
)
def test_calibration_dicts_with_random_fields(mutation):
    from calibration.files import calibration_to_dict
    from tests.calibration.test_files import _cal, _set

    d = calibration_to_dict(_cal())
    _set(d, mutation[0], mutation[1])
    try:
        cal = calibration_from_dict(d)
    except OlfcError as exc:
        _one_line(exc)
        return
    assert 0 <= cal.camera.cx <= cal.camera.width and cal.markers.desk_marker_id not in cal.markers.hand_board.ids


@SETTINGS
@given(data=st.binary(max_size=300))
def test_calibration_file_of_random_bytes(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("cal") / "c.json"
    path.write_bytes(data)
    with pytest.raises(OlfcError):
        load_calibration(path)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    return TypeANetwork.create().save(tmp_path_factory.mktemp("ckpt") / "a.pt")


@SETTINGS
@given(which=st.sampled_from([".pt", ".json"]), cut=st.integers(0, 4000), junk=st.binary(max_size=64))
def test_corrupt_checkpoint_files_are_checkpoint_errors(tmp_path_factory, checkpoint, which, cut, junk):
    folder = tmp_path_factory.mktemp("bad")
    for suffix in (".pt", ".json"):
        (folder / f"a{suffix}").write_bytes(checkpoint.with_suffix(suffix).read_bytes())
    victim = folder / f"a{which}"
    raw = victim.read_bytes()
    victim.write_bytes(raw[: min(cut, len(raw) - 1)] + junk)
    try:
        model, _ = load_network(folder / "a.pt", "A")
    except OlfcError as exc:
        _one_line(exc)
        return
    import torch

    assert all(torch.isfinite(p).all() for p in model.state_dict().values())


@SETTINGS
@given(
    key=st.sampled_from(["n_in", "n_out", "hidden", "scaling", "extra", "kind", "format_version"]), value=_json_values()
)
def test_checkpoint_metadata_with_random_fields(tmp_path_factory, checkpoint, key, value):
    folder = tmp_path_factory.mktemp("meta")
    (folder / "a.pt").write_bytes(checkpoint.read_bytes())
    meta = json.loads(checkpoint.with_suffix(".json").read_text())
    meta[key] = value
    (folder / "a.json").write_text(json.dumps(meta))
    from olfc.networks.transition import load_transition_network

    try:
        net = load_transition_network(folder / "a.pt", "A")
    except OlfcError as exc:
        _one_line(exc)
        return
    assert _finite(net.delta_length(np.zeros(5), np.zeros(5)))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    offset=st.one_of(anything, arrays(np.float64, 10, elements=st.floats(-0.02, 0.02))),
    duration=st.one_of(anything, st.floats(0.01, 0.05)),
)
def test_body_commands_move_validly_or_raise_an_olfc_error(arm, offset, duration):
    """Random length commands into the simulated arm: a finite state or an OlfcError; short ramps only."""
    arm.reset()
    try:
        target = arm.state().length_ref + np.asarray(offset, dtype=float)
    except (TypeError, ValueError):
        target = offset
    try:
        state = arm.command(target, duration=duration, settle=False)
    except OlfcError as exc:
        _one_line(exc)
        return
    assert _finite(state.theta) and _finite(state.tension) and np.all(state.tension >= 0)


_CONFIG_FIELDS = {
    "OnlineConfig": ["c_length_m", "n_thre", "n_data", "n_limit", "n_const", "n_epoch", "noise_m", "epochs_scale"],
    "PretrainConfig": ["samples", "epochs", "lr", "batch_size", "sigma_rad", "margin_deg", "tension_range_N", "hidden"],
    "JMMConfig": ["hidden", "tension_range_N", "zero_tension_N", "margin_deg", "geometric_samples", "lr"],
    "ProtocolConfig": ["n_trial_max", "n_rand_max", "f_const_N", "command_duration_s", "c_length_m", "soft_tension_N"],
}


@SETTINGS
@given(data=st.data())
def test_learning_and_protocol_configs_accept_only_valid_values(data):
    from olfc.learning.online import OnlineConfig
    from olfc.learning.pretraining import PretrainConfig
    from olfc.networks.jmm import JMMConfig
    from olfc.protocol import ProtocolConfig

    classes = {
        "OnlineConfig": OnlineConfig,
        "PretrainConfig": PretrainConfig,
        "JMMConfig": JMMConfig,
        "ProtocolConfig": ProtocolConfig,
    }
    name = data.draw(st.sampled_from(sorted(classes)))
    fields = data.draw(st.dictionaries(st.sampled_from(_CONFIG_FIELDS[name]), anything, max_size=2))
    try:
        cfg = classes[name](**fields)
    except OlfcError as exc:
        _one_line(exc)
        return
    for value in vars(cfg).values():
        if isinstance(value, float):
            assert math.isfinite(value)


@SETTINGS
@given(samples=st.lists(st.tuples(near_arrays, near_arrays, near_arrays, near_arrays), min_size=1, max_size=4))
def test_online_learner_keeps_finite_weights_or_raises_an_olfc_error(geo, samples):
    import torch

    from olfc.learning.online import OnlineConfig, OnlineLearner
    from olfc.learning.pretraining import PretrainConfig, geometric_transitions

    pool = geometric_transitions(geo, 20, PretrainConfig(samples=20), seed=0)
    net = TypeANetwork.create(hidden=(8,))
    learner = OnlineLearner(net, pool, OnlineConfig(n_thre=0, n_epoch=1), rng=0)
    for s in samples:
        try:
            learner.observe(*s)
        except OlfcError as exc:
            _one_line(exc)
    assert all(torch.isfinite(p).all() for p in net.mlp.parameters())


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_experiment_cli_options_give_exit_0_or_2(data, tmp_path_factory):
    """Random option values for every experiment: the run (stubbed) starts only with a valid config, and bad
    values end with exit code 2, never a traceback."""
    import dataclasses

    from olfc.experiments import cli

    name = data.draw(st.sampled_from(sorted(cli.EXPERIMENTS)))
    config_cls, _, desc = cli.EXPERIMENTS[name]
    fields = [f for f in dataclasses.fields(config_cls) if f.name != "cache_dir"]
    chosen = data.draw(st.lists(st.sampled_from(fields), max_size=2, unique_by=lambda f: f.name))
    value = st.one_of(
        st.sampled_from(["-1", "0", "nan", "inf", "-inf", "1e12", "abc", "", "3", "0.5", "30,-30,30,-60,30"]),
        st.integers(-5, 50).map(str),
    )
    argv = [name, "--out", str(tmp_path_factory.mktemp("out")), "--cache-dir", str(tmp_path_factory.mktemp("c"))]
    for f in chosen:
        flag = "--" + f.name.replace("_", "-")
        if f.type in (bool, "bool"):
            argv.append(flag if data.draw(st.booleans()) else "--no-" + flag[2:])
        else:
            argv += [flag, data.draw(value)]
    ran = []
    original = cli.EXPERIMENTS[name]
    cli.EXPERIMENTS[name] = (config_cls, lambda config, out, progress=True, **fanout: ran.append(config) or {}, desc)
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse: a value of the wrong type
        code = exc.code
    finally:
        cli.EXPERIMENTS[name] = original
    assert code in (0, 2)
    assert (code == 0) == bool(ran)
    for config in ran:  # what reached the run is a valid config
        for f in dataclasses.fields(config):
            value = getattr(config, f.name)
            if isinstance(value, int | float) and not isinstance(value, bool):
                assert math.isfinite(value) and (isinstance(value, float) or value >= 0)
