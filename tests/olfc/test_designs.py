"""Designs: the registry, the design file's checks, and a second design running through every layer."""

import json
import subprocess
import sys

import numpy as np
import pytest

import olfc
from olfc.body import MusculoskeletalBody
from olfc.design import DEFAULT_DESIGN, DesignError, get_design
from olfc.design.design import read_design
from olfc.errors import ConfigError, InvalidTargetError
from olfc.experiments.benchmark import BenchmarkConfig, default_targets_deg
from olfc.experiments.common import make_arm
from olfc.geometric import GeometricModel
from olfc.learning.pretraining import PretrainConfig
from olfc.networks.checkpoint import CheckpointError
from olfc.networks.jmm import JMMConfig, JointMuscleMap
from olfc.networks.transition import TypeANetwork, TypeBNetwork, load_transition_network
from olfc.protocol import ProtocolConfig, draw_starts, parse_target_deg, run_episode
from olfc.variants import make_learned

SECOND = olfc.designs()[1]


def test_the_registry_lists_the_default_first_and_a_second_design():
    """`olfc.designs()` names the shipped designs with the default (the paper's 5-joint arm) first."""
    names = olfc.designs()
    assert names[0] == DEFAULT_DESIGN == "left_arm" and len(names) >= 2
    first, second = olfc.get_design(names[0]), olfc.get_design(SECOND)
    assert (first.n_joints, first.n_muscles) == (5, 10)
    assert (second.n_joints, second.n_muscles) == (2, 6)
    with pytest.raises(DesignError, match=r"unknown design 'nope'.*left_arm"):
        get_design("nope")


def test_the_second_design_has_a_biarticular_pair():
    """At least two muscles of the planar arm have moment arms at both joints, of opposite signs (a pair)."""
    geo = GeometricModel(SECOND)
    G = geo.jacobian(np.deg2rad(geo.design.reference_posture_deg))  # (6, 2) [m/rad]
    both = np.all(np.abs(G) > 0.005, axis=1)
    assert both.sum() >= 2
    assert np.any(G[both, 0] > 0) and np.any(G[both, 0] < 0)


def test_a_design_file_with_a_wrong_size_names_the_field(tmp_path):
    """A field with one value too few is refused, naming the field and the joints."""
    meta = json.loads(get_design(SECOND).mjcf.with_suffix(".json").read_text())
    meta["joint_friction_Nm"] = [1.0]
    meta["mjcf"] = str(get_design(SECOND).mjcf)
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(meta))
    with pytest.raises(DesignError, match=r"joint_friction_Nm.*S-p"):
        read_design(path)
    meta["joint_friction_Nm"] = [1.0, 1.0]
    path.write_text(json.dumps(meta))
    assert get_design(str(path)).n_joints == 2  # a design outside the package, by path


def test_the_second_design_runs_networks_model_body_and_protocol():
    """Networks, geometric model, simulated body and the protocol take their sizes from the design: a tiny
    episode of the band-edge controller and of a pretrained Type B on the planar arm."""
    d = get_design(SECOND)
    nj, nm = d.n_joints, d.n_muscles
    assert (TypeANetwork.create(design=d).mlp.n_in, TypeANetwork.create(design=d).mlp.n_out) == (2 * nj, nm)
    b = TypeBNetwork.create(context="tension", design=d)
    assert (b.mlp.n_in, b.mlp.n_out) == (nj + 2 * nm, nj)
    arm, geo = make_arm(0, 0, SECOND)
    assert isinstance(arm, MusculoskeletalBody)
    assert arm.joint_names == d.joint_names and arm.length_range.shape == (nm, 2)
    assert geo.lengths(np.zeros(nj)).shape == (nm,) and geo.jacobian(np.zeros(nj)).shape == (nm, nj)
    jmm = JointMuscleMap.from_geometric(geo, JMMConfig(hidden=(8,), geometric_samples=200, geometric_epochs=1))
    assert jmm.lengths(np.zeros(nj), 30.0).shape == (nm,)
    theta_ref = parse_target_deg(",".join(str(v) for v in d.reference_posture_deg), d)
    start = draw_starts(np.random.default_rng(0), 1, d.start_range_deg)[0]
    pretrain = PretrainConfig(samples=300, epochs=2)
    for variant in ("band_edge", "B"):
        lc = make_learned(variant, geo, None, pretrain=pretrain)
        result = run_episode(
            arm, lc.controller, theta_ref, start, geo.motor_lengths, ProtocolConfig(n_trial_max=2), lc.learner
        )
        assert result.theta.shape == (3, nj) and np.all(np.isfinite(result.error_deg))
    assert result.error_deg[-1] < result.error_deg[0] + 1.0


def test_targets_and_starts_are_checked_against_the_design():
    """A left-arm target on the planar arm is refused; the planar arm's default benchmark targets are its own."""
    with pytest.raises(ConfigError, match="2 finite numbers"):
        parse_target_deg("30,-30,30,-60,30", SECOND)
    assert default_targets_deg(SECOND) == [list(t) for t in get_design(SECOND).benchmark_targets_deg]
    assert len(BenchmarkConfig(design=SECOND).target_list()[0]) == 2
    with pytest.raises(ConfigError, match="unknown design"):
        BenchmarkConfig(design="nope")
    arm, geo = make_arm(0, 0, SECOND)
    with pytest.raises(InvalidTargetError, match="shape \\(2,\\)"):
        run_episode(arm, make_learned("band_edge", geo, None).controller, np.zeros(5), np.zeros(2), geo.motor_lengths)


def test_a_checkpoint_refuses_another_design(tmp_path):
    """A network saved for the planar arm does not load on the left arm (nor the reverse): one line naming both."""
    path = TypeBNetwork.create(design=SECOND).save(tmp_path / "b.pt")
    assert load_transition_network(path, "B", design=SECOND).n_joints == 2
    with pytest.raises(CheckpointError) as err:
        load_transition_network(path, "B")
    message = str(err.value)
    assert "\n" not in message
    assert "'planar_arm' (2 joints, 6 muscles)" in message and "'left_arm' (5 joints, 10 muscles)" in message
    jmm_path = JointMuscleMap.from_geometric(
        GeometricModel(), JMMConfig(hidden=(8,), geometric_samples=100, geometric_epochs=1)
    ).save(tmp_path / "jmm.pt")
    with pytest.raises(CheckpointError, match="trained for design 'left_arm'"):
        JointMuscleMap.load(jmm_path, SECOND)


def _run(*argv) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=120)


def test_tools_refuse_an_unknown_design_and_the_stamp_tools_any_other(tmp_path):
    """`--design` is checked before any work: exit 2 with a one-line error."""
    cases = [
        ("olfc.experiments.cli", "benchmark", "--design", "nope"),
        ("olfc.experiments.cli", "hysteresis", "--design", SECOND),
        ("stamp_task.cli", "--design", SECOND),
    ]
    for module, *args in cases:
        out = tmp_path / module
        if module == "stamp_task.cli":
            code = (
                f"import sys; from stamp_task.cli import task_main; sys.exit(task_main({[*args, '--out', str(out)]!r}))"
            )
            r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
        else:
            r = _run(module, *args, "--out", str(out))
        assert r.returncode == 2, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "design" in r.stderr, r.stderr
