"""The Gymnasium environment `olfc/MusculoskeletalArm-v0`: Gymnasium's API, the protocol's step, and the optional
dependency (olfc works without gymnasium)."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import olfc.envs  # noqa: E402  (registers the ids)
from olfc.envs import MusculoskeletalArmEnv, state_from_observation  # noqa: E402
from olfc.errors import ConfigError, InvalidTargetError  # noqa: E402
from olfc.protocol import ProtocolConfig  # noqa: E402

#: check_env's advice on the unbounded length and tension boxes, and on checking a made (wrapped) env.
ALLOWED_WARNINGS = ("infinity", "different from the unwrapped version")


def check_env_warnings(env_id: str, **kwargs) -> list[str]:
    """Run Gymnasium's `check_env` on `env_id` made with `kwargs`; the warnings it gave that are not expected."""
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(env_id, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    env.close()
    return [str(w.message) for w in caught if not any(a in str(w.message) for a in ALLOWED_WARNINGS)]


def test_check_env_passes_for_the_arm():
    """Gymnasium's environment checker (spaces, seeded and optioned resets, step determinism, the rgb_array render
    mode, close) passes without an unexpected warning."""
    assert check_env_warnings("olfc/MusculoskeletalArm-v0", render_mode="rgb_array", width=64, height=48) == []


def test_check_env_passes_for_the_second_design():
    """The environment on `olfc.designs()[1]`: its sizes, the design's reference posture as θ_ref and its start box,
    and Gymnasium's checker passes."""
    name = olfc.designs()[1]
    design = olfc.get_design(name)
    kwargs = {"body_config": {"design": name}, "render_mode": "rgb_array", "width": 64, "height": 48}
    assert check_env_warnings("olfc/MusculoskeletalArm-v0", **kwargs) == []
    env = gymnasium.make("olfc/MusculoskeletalArm-v0", body_config={"design": name})
    obs, _ = env.reset(seed=0)
    assert env.action_space.shape == (design.n_muscles,) and obs["theta"].shape == (design.n_joints,)
    assert np.allclose(np.rad2deg(obs["theta_ref"]), design.reference_posture_deg)
    assert np.allclose(env.unwrapped.protocol.start_range_deg, design.start_range_deg)
    for sign in (1.0, -1.0, 1.0):  # large commands: the body-health check compares the design's joints
        env.step(sign * env.action_space.high)
    env.close()


def test_spaces_come_from_the_body():
    """Action: Δl [m] per muscle of the body, bounded by C_length; observation: θ, θ_ref per joint, l, l_ref, f and
    slack per muscle, float64; the rendered frame has the asked size."""
    protocol = ProtocolConfig(c_length_m=0.05)
    env = gymnasium.make("olfc/MusculoskeletalArm-v0", protocol=protocol, render_mode="rgb_array", width=64, height=48)
    body = env.unwrapped.body
    n_joints, n_muscles = len(body.joint_names), len(body.muscle_names)
    assert env.action_space.shape == (n_muscles,) and np.allclose(env.action_space.high, 0.05)
    obs, _ = env.reset(seed=1)
    assert {k: v.shape for k, v in obs.items()} == {
        "theta": (n_joints,),
        "theta_ref": (n_joints,),
        "length": (n_muscles,),
        "length_ref": (n_muscles,),
        "tension": (n_muscles,),
        "slack": (n_muscles,),
    }
    assert obs["theta"].dtype == np.float64 and obs in env.observation_space
    assert np.allclose(np.rad2deg(obs["theta_ref"]), [30, -30, 30, -60, 30])
    assert env.render().shape == (48, 64, 3)
    env.close()


def test_step_is_the_protocol_feedback_step():
    """An action above C_length is scaled down to it (the guard), the reward is −‖θ_ref − θ‖ [rad] of the new
    observation, and `state_from_observation` gives back the sensors' numbers."""
    env = gymnasium.make("olfc/MusculoskeletalArm-v0", tolerance_deg=None)
    obs, _ = env.reset(seed=0, options={"start_deg": [10, -20, 10, -50, 20]})
    state = state_from_observation(obs)
    assert np.array_equal(state.theta, obs["theta"]) and np.array_equal(state.length_ref, obs["length_ref"])
    action = np.full(10, 0.05)  # every muscle 50 mm longer: ‖Δl‖ = 158 mm, above C_length; loosens, never stops
    obs2, reward, terminated, truncated, info = env.step(action)
    executed = info["executed_delta_m"]
    assert np.linalg.norm(executed) == pytest.approx(0.1, abs=1e-9)
    assert np.allclose(executed / np.linalg.norm(executed), action / np.linalg.norm(action))
    assert np.allclose(obs2["length_ref"] - obs["length_ref"], executed)
    assert reward == pytest.approx(-np.linalg.norm(obs2["theta_ref"] - obs2["theta"]))
    assert info["error_deg"] == pytest.approx(np.rad2deg(-reward)) and not terminated and not truncated


def test_terminated_on_a_tension_stop_truncated_at_n_trial():
    """Winding every muscle at once reaches the tension limit: terminated with the body's stop reason, and nothing
    more is sent. Zero actions run until `n_trial` steps: truncated then, not before."""
    env = gymnasium.make("olfc/MusculoskeletalArm-v0", n_trial=2)
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(-np.full(10, 0.1))
    assert terminated and not truncated and "limit" in info["stop_reason"] and info["stopped_muscle"]
    length_ref = env.unwrapped.body.state().length_ref
    _, _, terminated, _, _ = env.step(np.full(10, 0.01))
    assert terminated and np.array_equal(env.unwrapped.body.state().length_ref, length_ref)
    env.reset(seed=0)
    flags = [env.step(np.zeros(10))[2:4] for _ in range(2)]
    assert flags == [(False, False), (False, True)]
    env.reset(options={"n_trial": 1})
    assert env.step(np.zeros(10))[3]


def test_terminated_at_the_tolerance():
    """With a tolerance wider than the error, the first step ends the episode as reached (no stop reason)."""
    env = gymnasium.make("olfc/MusculoskeletalArm-v0", tolerance_deg=90.0)
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(np.zeros(10))
    assert terminated and not truncated and info["stop_reason"] == "" and info["error_deg"] <= 90.0


def test_seeded_resets_rebuild_the_body_unseeded_keep_it():
    """reset(seed) builds a fresh body (same observation for the same seed and options); reset() goes on with the
    body the last episode left; a new body seed gives another body."""
    env = gymnasium.make("olfc/MusculoskeletalArm-v0").unwrapped
    options = {"body_seed": 2, "target_deg": [20, -40, 20, -70, 20], "start_deg": [10, -20, 10, -50, 20]}
    first, _ = env.reset(seed=5, options=options)
    body = env.body
    env.step(np.zeros(10))
    env.reset()
    assert env.body is body and env.body_seed == 2
    again, _ = env.reset(seed=5, options=options)
    assert env.body is not body and all(np.array_equal(first[k], again[k]) for k in first)
    assert np.allclose(np.rad2deg(again["theta_ref"]), options["target_deg"])
    other, _ = env.reset(seed=5, options={**options, "body_seed": 3})
    assert not np.allclose(other["length"], first["length"])


def test_bad_arguments_are_clear_errors():
    """Unknown reset options, targets outside the joint limits, bad counts and render modes are refused by name."""
    env = MusculoskeletalArmEnv()
    with pytest.raises(ConfigError, match="unknown reset options"):
        env.reset(options={"target": [0, 0, 0, 0, 0]})
    with pytest.raises(InvalidTargetError, match="E-p"):
        env.reset(options={"target_deg": [30, -30, 30, 60, 30]})
    with pytest.raises(InvalidTargetError, match="shape"):
        MusculoskeletalArmEnv(target_deg=[1, 2, 3])
    with pytest.raises(ConfigError, match="n_trial"):
        MusculoskeletalArmEnv(n_trial=0)
    with pytest.raises(ConfigError, match="render_mode"):
        MusculoskeletalArmEnv(render_mode="human")
    with pytest.raises(ConfigError, match="reset"):
        MusculoskeletalArmEnv().step(np.zeros(10))


def test_olfc_works_without_gymnasium():
    """With gymnasium unavailable, olfc, its protocol and every tool's module import; `olfc.envs` says what to
    install. Importing olfc does not import gymnasium."""
    code = (
        "import sys\n"
        "import olfc, olfc.protocol, olfc.variants\n"
        "assert 'gymnasium' not in sys.modules, 'olfc imported gymnasium'\n"
        "sys.modules['gymnasium'] = None  # as if not installed\n"
        "import olfc.experiments.cli, stamp_task.cli, stamp_task.estimate_cli, stamp_task.sweep\n"
        "import stamp_task.sim_calibration\n"
        "try:\n"
        "    import olfc.envs\n"
        "except ImportError as exc:\n"
        "    assert 'olfc[gym]' in str(exc), exc\n"
        "else:\n"
        "    raise SystemExit('olfc.envs imported without gymnasium')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]


def test_the_ids_are_registered_on_import():
    """Both ids are in gymnasium's registry after `import olfc.envs`, and registering again is harmless."""
    olfc.envs.register_envs()
    assert {"olfc/MusculoskeletalArm-v0", "olfc/StampApproach-v0"} <= set(gymnasium.registry)
    assert gymnasium.spec("olfc/StampApproach-v0").entry_point == "stamp_task.approach_env:StampApproachEnv"
