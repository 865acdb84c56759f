"""The force press: tensions for a face wrench (design model) and their length commands."""

import numpy as np
import pytest

from olfc.errors import OlfcError
from olfc.geometric import GeometricModel
from olfc.sim.muscle import WireLaw
from stamp_task.press import press_tensions, tension_length_delta
from stamp_task.scene import SceneConfig
from stamp_task.targets import StampIK

THETA = np.deg2rad([43.0, -11.0, -31.0, -108.0, 41.0])  # a press pose over the paper
F_NOW = np.array([5.0, 12.0, 8.0, 34.0, 12.0, 14.0, 28.0, 51.0, 10.0, 5.0])


@pytest.fixture(scope="module")
def models():
    return GeometricModel(), StampIK(SceneConfig().stamp_face_center_hand)


@pytest.mark.parametrize("moment", [(0.0, 0.0, 0.0), (0.15, 0.0, 0.0), (0.0, -0.15, 0.0)])
def test_tensions_add_the_torque_of_the_wrench(models, moment):
    geo, ik = models
    force, moment = np.array([0.0, 0.0, -20.0]), np.array(moment)
    plan = press_tensions(geo, ik, THETA, F_NOW, force, moment)
    Jp, Jw = ik.face_jacobians(THETA)
    wanted = Jp.T @ force + Jw.T @ moment
    added = -geo.jacobian(THETA).T @ (plan.tension - F_NOW)  # a tension f gives the joint torque -Gᵀ f
    np.testing.assert_allclose(added, wanted, atol=0.02)  # N·m, against torques of several N·m
    assert np.abs(wanted).max() > 1.0
    assert plan.residual < 0.02
    assert (plan.tension >= 2.0 - 1e-9).all() and (plan.tension <= 400.0 + 1e-9).all()


def test_zero_wrench_changes_nothing(models):
    geo, ik = models
    plan = press_tensions(geo, ik, THETA, F_NOW, np.zeros(3))
    np.testing.assert_allclose(plan.tension, F_NOW, atol=0.5)


def test_face_jacobians_match_finite_differences(models):
    _, ik = models
    Jp, Jw = ik.face_jacobians(THETA)
    eps = 1e-6
    for j in range(5):
        d = np.zeros(5)
        d[j] = eps
        (p1, a1), (p0, a0) = ik.face_pose(THETA + d), ik.face_pose(THETA - d)
        np.testing.assert_allclose((p1 - p0) / (2 * eps), Jp[:, j], atol=1e-6)
        np.testing.assert_allclose((a1 - a0) / (2 * eps), np.cross(Jw[:, j], ik.face_pose(THETA)[1]), atol=1e-6)


def test_length_delta_follows_the_wire_law():
    wire = WireLaw()
    f_now = np.array([0.0, 50.0, 100.0, 200.0])
    f_target = np.array([0.0, 100.0, 50.0, 200.0])
    dl = tension_length_delta(f_now, f_target, wire, slack_step=0.002)
    assert dl[0] == 0.0 and dl[3] == 0.0
    assert dl[1] < 0 < dl[2]  # shorten to pull harder, lengthen to relax
    np.testing.assert_allclose(wire.tension(wire.elongation(50.0) - dl[1]), 100.0)
    slack = tension_length_delta(np.array([0.0]), np.array([30.0]), wire, slack_step=0.002)
    np.testing.assert_allclose(slack, -wire.elongation(30.0) - 0.002)


def test_bad_input_is_a_clear_error(models):
    geo, ik = models
    with pytest.raises(OlfcError, match="finite"):
        press_tensions(geo, ik, THETA, F_NOW, np.array([0.0, 0.0, np.nan]))
    with pytest.raises(OlfcError, match="bounds"):
        press_tensions(geo, ik, THETA, F_NOW, np.zeros(3), min_tension=5.0, max_tension=1.0)
