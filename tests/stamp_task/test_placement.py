"""Fine placement: the design-model length change of a face move, and the secant (Broyden) task-space loop."""

import numpy as np
import pytest

from olfc.errors import OlfcError
from olfc.geometric import GeometricModel
from stamp_task.placement import PlacementConfig, SecantPlacer, face_move_lengths, upward_dither_pattern
from stamp_task.scene import SceneConfig
from stamp_task.targets import StampIK

THETA = np.deg2rad([43.0, -11.0, -31.0, -108.0, 41.0])  # a pose over the paper


@pytest.fixture(scope="module")
def models():
    return GeometricModel(), StampIK(SceneConfig().stamp_face_center_hand)


def test_face_move_lengths_match_the_ik_difference(models):
    geo, ik = models
    x0, _ = ik.face_pose(THETA)
    u = np.array([0.002, -0.001, -0.003])
    theta0 = ik.solve(x0, THETA).theta
    theta1 = ik.solve(x0 + u, theta0).theta
    expected = geo.motor_lengths(theta1) - geo.motor_lengths(theta0)
    got = face_move_lengths(geo, ik, theta0, u)
    assert np.abs(expected).max() > 5e-4  # the move changes lengths by more than half a millimetre
    np.testing.assert_allclose(got, expected, atol=3e-5)  # first order: 30 µm on ~1 mm


def _plant(A):
    """A linear 'arm': the face moves by A u for a commanded move u."""
    x = np.array([0.26, 0.004, -0.29])

    def move(u):
        nonlocal x
        x = x + A @ u
        return x.copy()

    return (lambda: x.copy()), move


def _run(placer, A, target, steps):
    now, move = _plant(A)
    errors = []
    for _ in range(steps):
        x = now()
        errors.append(float(np.linalg.norm(target - x)))
        move(placer.step(x, target))
    return errors


def _rotation_z(deg):
    c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_the_secant_gain_learns_a_wrong_model():
    A = 0.5 * _rotation_z(40.0)  # the arm moves half as far as asked, 40 deg off the asked direction
    target = np.array([0.255, -0.002, -0.2915])
    learned = _run(SecantPlacer(), A, target, 7)
    fixed = _run(SecantPlacer(PlacementConfig(min_update=np.inf)), A, target, 7)  # never updates B
    assert learned[-1] < 0.02 * learned[0]
    assert learned[-1] < 0.5 * fixed[-1]


def test_steps_are_clipped_and_a_flip_is_not_learned():
    placer = SecantPlacer(PlacementConfig(max_step=0.005, gain=1.0))
    u = placer.step(np.zeros(3), np.array([0.03, 0.0, 0.0]))
    assert np.linalg.norm(u) == pytest.approx(0.005)
    placer.step(np.array([-0.005, 0.0, 0.0]), np.array([0.03, 0.0, 0.0]))  # moved the other way: would flip x
    np.testing.assert_allclose(placer.B, np.eye(3))
    assert placer.updates == 0


def test_forget_drops_the_pending_move():
    placer = SecantPlacer()
    placer.step(np.zeros(3), np.array([0.004, 0.0, 0.0]))
    placer.forget()
    placer.step(np.array([0.001, 0.0, 0.0]), np.array([0.004, 0.0, 0.0]), learn=False)
    placer.step(np.array([0.002, 0.0, 0.0]), np.array([0.004, 0.0, 0.0]))
    assert placer.updates == 0  # neither the forgotten move nor the one without learning updated B
    placer.step(np.array([0.0035, 0.0, 0.0]), np.array([0.004, 0.0, 0.0]))
    assert placer.updates == 1  # the control: a learning move of 1.6 mm does


def test_bad_input_is_a_clear_error(models):
    geo, ik = models
    with pytest.raises(OlfcError):
        SecantPlacer().step(np.array([np.nan, 0.0, 0.0]), np.zeros(3))
    with pytest.raises(OlfcError):
        SecantPlacer().step(np.zeros(2), np.zeros(3))
    with pytest.raises(OlfcError):
        PlacementConfig(gain=0.0)
    with pytest.raises(OlfcError):
        PlacementConfig(min_gain=2.0)
    with pytest.raises(OlfcError):  # NaN from an estimator: a clear error, not a NaN length command
        face_move_lengths(geo, ik, np.full(5, np.nan), np.zeros(3))


class _Recorder:
    """A body that records every length command (the dither's half-cycles)."""

    def __init__(self) -> None:
        from tests.olfc.fakes import LinearFakeBody

        self.inner, self.sent = LinearFakeBody(), []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def command(self, length_ref, duration=3.0, settle=True):
        self.sent.append(np.asarray(length_ref, float).copy())
        return self.inner.command(length_ref, duration, settle)


@pytest.mark.parametrize("upward", [True, False])
def test_the_upward_dither_only_raises_the_face(models, upward):
    from olfc.control.dither import DitherConfig, DitheredBody

    geo, ik = models
    J = ik.pose_jacobian(THETA)
    rec = _Recorder()
    body = DitheredBody(rec, geo, DitherConfig(), theta_hint=THETA)
    if upward:
        body.directions, body.bias_direction, body.bias = upward_dither_pattern(J, margin=0.05)
    target = rec.inner.l0 + 0.01
    body.command(target)
    G = geo.jacobian(THETA)
    dz = np.array([J[2] @ np.linalg.lstsq(G, sent - target, rcond=None)[0] for sent in rec.sent[1:-1]])
    np.testing.assert_allclose(rec.sent[-1], target)  # it still ends on the target
    assert len(dz) == 2 * DitherConfig().cycles
    if upward:  # every half-cycle lifts the face (first order) by at least margin x amplitude
        a = DitherConfig().amplitude * DitherConfig().decay ** np.repeat(np.arange(DitherConfig().cycles), 2)
        assert (dz >= 0.05 * a - 1e-9).all()
    else:  # the control: the plain every-joint dither moves the face down by centimetres
        assert dz.min() < -0.01


@pytest.mark.parametrize("block_diagonal", [True, False])
def test_a_vertical_move_that_drifts_sideways_teaches_no_cross_terms(block_diagonal):
    placer = SecantPlacer(PlacementConfig(block_diagonal=block_diagonal))  # the default is the full B
    u = placer.step(np.zeros(3), np.array([0.0, 0.0, -0.004]))  # straight down
    placer.step(np.array([0.002, 0.001, 0.5 * u[2]]), np.array([0.0, 0.0, -0.004]))  # went half as far, and sideways
    if block_diagonal:
        assert placer.B[2, 2] == pytest.approx(0.5)
        np.testing.assert_allclose(placer.B[:2, 2], 0.0)
        np.testing.assert_allclose(placer.B[2, :2], 0.0)
        np.testing.assert_allclose(placer.B[:2, :2], np.eye(2))  # no horizontal command: the horizontal block is kept
    else:  # a full B (the default) takes the drift as a cross term
        assert np.abs(placer.B[:2, 2]).min() > 0.1
