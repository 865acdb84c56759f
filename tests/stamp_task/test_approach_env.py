"""The Gymnasium environment `olfc/StampApproach-v0`: Gymnasium's API and the stamp task's target."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import olfc.envs  # noqa: E402, F401  (registers the ids)
from olfc.control import GeometricFeedback  # noqa: E402
from olfc.envs import state_from_observation  # noqa: E402
from stamp_task.routine import WAYPOINTS_DEG  # noqa: E402
from stamp_task.scene import SceneConfig  # noqa: E402
from stamp_task.targets import StampIK  # noqa: E402


def test_check_env_passes_for_the_stamp_approach():
    """Gymnasium's environment checker passes on the stamp approach, render mode included, with no warning beyond
    the advice on the unbounded length and tension boxes."""
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("olfc/StampApproach-v0", render_mode="rgb_array", width=64, height=48)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    env.close()
    assert [str(w.message) for w in caught if "infinity" not in str(w.message)] == []


def test_theta_ref_is_the_stamp_ik_of_x_ref_and_feedback_approaches_it():
    """θ_ref puts the stamp face (design kinematics) on x_ref, 50 mm above x_place, axis vertical, as the routine's
    IK from its last waypoint; the episode starts at that waypoint; three BFC steps through the environment lower
    the joint error and the face error of the start, and θ comes from the joint sensors (flagged)."""
    env = gymnasium.make("olfc/StampApproach-v0", tolerance_deg=None)
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    assert np.allclose(u.targets.x_ref - u.targets.x_place, [0.0, 0.0, 0.05])
    ik = StampIK(SceneConfig().stamp_face_center_hand)
    expected = ik.solve(u.targets.x_ref, np.deg2rad(WAYPOINTS_DEG[-1])).theta
    assert np.allclose(obs["theta_ref"], expected)
    face, axis = ik.face_pose(obs["theta_ref"])
    assert np.linalg.norm(face - u.targets.x_ref) < 2e-4 and axis[2] > 0.999
    assert np.rad2deg(np.abs(obs["theta"] - np.deg2rad(WAYPOINTS_DEG[-1]))).max() < 25.0
    assert info["theta_source"] == "joint_sensors"
    bfc = GeometricFeedback(u.geo)
    first = info
    for _ in range(3):
        obs, _, _, _, info = env.step(bfc.delta_length(state_from_observation(obs), obs["theta_ref"]))
    assert info["error_deg"] < 0.5 * first["error_deg"] and info["face_error_m"] < first["face_error_m"]


def test_the_marker_offset_moves_the_target():
    """Moving the desk marker and the paper 20 mm along body x moves x_ref by about as much along x."""
    near = gymnasium.make("olfc/StampApproach-v0").unwrapped.targets.x_ref
    far = gymnasium.make("olfc/StampApproach-v0", marker_offset_m=0.02).unwrapped.targets.x_ref
    assert far[0] - near[0] == pytest.approx(0.02, abs=0.002) and abs(far[2] - near[2]) < 1e-3
