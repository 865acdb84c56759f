"""Properties of the OLFC pieces: losses, Type B optimisation, the online learner and the store."""

import numpy as np
import pytest
import torch

from olfc.control.losses import loss_value
from olfc.control.type_b import TypeBController
from olfc.learning.online import OnlineConfig, OnlineLearner
from olfc.learning.pretraining import PretrainConfig, geometric_transitions
from olfc.learning.store import StoreWarning, TransitionStore
from olfc.networks.transition import TransitionBatch, TypeANetwork, TypeBNetwork, load_transition_network

THETA = np.deg2rad([20.0, -20.0, 20.0, -50.0, 20.0])
REF = np.deg2rad([30.0, -30.0, 30.0, -60.0, 30.0])


@pytest.fixture(scope="module")
def pool(geo):
    return geometric_transitions(geo, 300, PretrainConfig(), seed=1)


def _scaled_b(pool, **kw) -> TypeBNetwork:
    torch.manual_seed(0)
    net = TypeBNetwork.create(**kw)
    x, y = net.inputs_targets(pool)
    net.mlp.set_scaling(x, y)
    return net


@pytest.mark.parametrize("loss", ["L0", "L1", "L2"])
@pytest.mark.parametrize("kw", [{}, {"context": "tension"}, {"residual": True}])
def test_gradient_matches_finite_differences(geo, pool, loss, kw):
    """∂L/∂Δl by torch autograd and by the NumPy backprop both equal central finite differences."""
    net = _scaled_b(pool, **kw)
    ctrl = TypeBController(net, geo, loss=loss)
    f = np.linspace(5, 90, 10)
    dl = np.linspace(-0.01, 0.012, 10)
    _, g_torch = ctrl.loss_and_gradient_torch(THETA, f, REF, dl)
    eps = 1e-7
    fd = np.array(
        [
            (
                ctrl.loss_and_gradient_torch(THETA, f, REF, dl + eps * e)[0]
                - ctrl.loss_and_gradient_torch(THETA, f, REF, dl - eps * e)[0]
            )
            / (2 * eps)
            for e in np.eye(10)
        ]
    )
    np.testing.assert_allclose(g_torch, fd, rtol=1e-5, atol=1e-6)
    mlp = net.mlp.numpy_params()
    prefix = np.concatenate([THETA, net.context_features(f)])
    y, acts = mlp.forward(np.concatenate([prefix, dl])[None])
    pred = THETA + y if net.residual else y
    diff = pred - REF
    g_np = mlp.input_gradient(acts, diff / np.linalg.norm(diff))[0, len(prefix) :] + ctrl._penalty_gradient(dl)
    np.testing.assert_allclose(g_np, g_torch, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("step", ["normalized", "paper"])
def test_line_search_never_worse_than_gamma_zero(geo, pool, step, rng):
    """The optimised Δl has a loss ≤ the loss of the initial Δl_geo (γ = 0 is always a candidate)."""
    ctrl = TypeBController(_scaled_b(pool), geo, step=step)
    for _ in range(5):
        th, ref = (
            np.deg2rad(rng.uniform(0, 50, 5)) * [1, -1, 1, -2, 1],
            np.deg2rad(rng.uniform(0, 50, 5)) * [1, -1, 1, -2, 1],
        )
        dl0 = geo.lengths(ref) - geo.lengths(th)
        init, _ = ctrl.loss_and_gradient_torch(th, np.zeros(10), ref, dl0)
        _, best = ctrl.solve(th, np.zeros(10), ref, dl0)
        assert best <= init + 1e-12


def test_numpy_and_torch_solvers_agree(geo, pool):
    """The fast NumPy solve and the torch reference pick the same Δl (within float32 noise)."""
    ctrl = TypeBController(_scaled_b(pool), geo)
    dl0 = geo.lengths(REF) - geo.lengths(THETA)
    a, _ = ctrl.solve(THETA, np.zeros(10), REF, dl0)
    b, _ = ctrl.solve_torch(THETA, np.zeros(10), REF, dl0)
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_l2_penalises_only_negative_lengths():
    """L2 − L0 is zero for Δl ≥ 0 and α‖min(Δl, 0)‖ otherwise; L1 penalises both signs."""
    pred, ref = torch.zeros(1, 5), torch.zeros(5)
    pos = torch.full((1, 10), 0.01)
    neg = -pos
    assert float(loss_value("L2", pred, ref, pos)) == 0.0
    assert float(loss_value("L2", pred, ref, neg)) == pytest.approx(0.3 * float(torch.linalg.vector_norm(neg)))
    assert float(loss_value("L1", pred, ref, pos)) > 0.0


def _transition(rng, scale=0.01):
    return rng.normal(0, 0.3, 5), rng.normal(0, 0.3, 5), rng.normal(0, scale, 10), rng.uniform(0, 50, 10)


def test_learner_waits_for_n_thre_and_builds_exact_batches(pool, rng):
    """No update while ≤ N_thre samples are stored; then every batch is N_data + N_limit + N_const."""
    net = TypeANetwork.create()
    learner = OnlineLearner(net, pool, OnlineConfig(), rng=0)
    before = [p.detach().clone() for p in net.mlp.parameters()]
    for _ in range(10):
        assert learner.observe(*_transition(rng)) is False
    assert all(torch.equal(a, b) for a, b in zip(before, net.mlp.parameters(), strict=True))
    assert learner.observe(*_transition(rng)) is True
    batch = learner.last_batch
    assert len(batch) == 10 + 5 + 5
    limit = batch.take(np.arange(10, 15))
    np.testing.assert_array_equal(limit.theta, limit.theta_next)
    np.testing.assert_array_equal(limit.delta_length, 0.0)
    assert not all(torch.equal(a, b) for a, b in zip(before, net.mlp.parameters(), strict=True))


def test_const_samples_are_the_networks_own_outputs(pool):
    """The N_const part of a batch equals what the network predicted before the update."""
    net = _scaled_b(pool)
    learner = OnlineLearner(net, pool, OnlineConfig(n_thre=0), rng=1)
    learner.store.add(THETA, REF, np.full(10, 0.001), np.zeros(10))
    batch = learner.build_batch()
    const = batch.take(np.arange(len(batch) - 5, len(batch)))
    np.testing.assert_allclose(const.theta_next, net.predict_batch(const), atol=1e-12)


def test_c_length_filter(rng):
    """Samples with ‖Δl‖₂ ≥ C_length (100 mm) or non-finite values are not stored."""
    store = TransitionStore(0.1)
    th, th2, _, f = _transition(rng)
    assert store.add(th, th2, np.full(10, 0.0316), f)  # ‖Δl‖ = 99.9 mm
    assert not store.add(th, th2, np.full(10, 0.0317), f)  # 100.2 mm
    assert not store.add(th, th2, np.full(10, np.nan), f)
    assert len(store) == 1 and store.rejected == 2


def test_store_round_trip_and_resume_after_interrupt(tmp_path, rng):
    """A reopened store holds every complete sample; a line cut off by a kill is dropped, none lost."""
    path = tmp_path / "store.jsonl"
    store = TransitionStore(0.1, path)
    samples = [_transition(rng) for _ in range(7)]
    for s in samples:
        store.add(*s)
    with open(path, "a") as fh:  # a write interrupted mid-line by a kill
        fh.write('{"theta": [0.1, 0.2')
    with pytest.warns(StoreWarning, match="cut-off last line"):
        resumed = TransitionStore(0.1, path)
    assert len(resumed) == 7 and resumed.dropped_lines == 1
    np.testing.assert_allclose(resumed.batch().delta_length, np.array([s[2] for s in samples]))
    np.testing.assert_allclose(resumed.batch().tension, store.batch().tension)


def test_learner_resumes_from_its_store(tmp_path, pool, rng):
    """A learner built on an existing store starts with its samples and trains at once."""
    path = tmp_path / "store.jsonl"
    first = OnlineLearner(TypeANetwork.create(), pool, OnlineConfig(), rng=0, store_path=path)
    for _ in range(10):
        first.observe(*_transition(rng))
    second = OnlineLearner(TypeANetwork.create(), pool, OnlineConfig(), rng=0, store_path=path)
    assert len(second.store) == 10
    assert second.observe(*_transition(rng)) is True


def test_transition_network_checkpoint_round_trip(tmp_path, pool):
    """save → load keeps outputs and the Type B options (context, residual)."""
    net = _scaled_b(pool, context="slack", residual=True)
    path = net.save(tmp_path / "b.pt")
    loaded = load_transition_network(path, "B")
    assert loaded.context == "slack" and loaded.residual
    np.testing.assert_allclose(
        loaded.predict_batch(pool.take(np.arange(5))), net.predict_batch(pool.take(np.arange(5)))
    )


def test_type_b_nan_output_is_a_clear_error(geo, pool):
    """A network with NaN weights makes the controller raise OlfcError, not return NaN."""
    from olfc.errors import OlfcError

    net = _scaled_b(pool)
    with torch.no_grad():
        next(net.mlp.parameters()).fill_(float("nan"))
    with pytest.raises(OlfcError):
        net.predict_batch(TransitionBatch(THETA[None], REF[None], np.zeros((1, 10)), np.zeros((1, 10))))
    with pytest.raises(OlfcError, match="NaN"):
        TypeBController(net, geo).solve(THETA, np.zeros(10), REF, np.zeros(10))


def test_trust_radius_keeps_delta_near_the_bfc_step(geo, pool, rng):
    """With trust_radius r, ‖Δl − Δl_geo‖₂ ≤ r for every answer of the controller."""
    from olfc.body import BodyState

    ctrl = TypeBController(_scaled_b(pool), geo, trust_radius=0.003)
    for _ in range(5):
        th = np.deg2rad(rng.uniform(0, 50, 5)) * [1, -1, 1, -2, 1]
        state = BodyState(th, np.zeros(10), np.full(10, 30.0), np.zeros(10), 0.0, np.zeros(10, bool))
        dl = ctrl.delta_length(state, REF)
        dl_geo = geo.lengths(REF) - geo.lengths(th)
        assert np.linalg.norm(dl - dl_geo) <= 0.003 + 1e-12


def test_anchored_type_b_sends_nothing_at_the_target_and_the_paper_form_does(geo, pool):
    """anchor_zero solves h_B(θ, Δl) − h_B(θ, 0) = θ_ref − θ: at θ_ref = θ the answer is exactly Δl = 0, while
    the paper's form chases the network's own bias h_B(θ, 0) − θ of an untrained network."""
    from olfc.body import BodyState

    net = _scaled_b(pool)
    state = BodyState(THETA, np.zeros(10), np.full(10, 30.0), np.zeros(10), 0.0, np.zeros(10, bool))
    anchored = TypeBController(net, geo, anchor_zero=True).delta_length(state, THETA)
    np.testing.assert_array_equal(anchored, np.zeros(10))
    bias = TypeBController(net, geo).predict(THETA, np.zeros(10), np.zeros(10)) - THETA
    assert np.linalg.norm(bias) > 1e-3
    assert np.linalg.norm(TypeBController(net, geo).delta_length(state, THETA)) > 0.0


def test_pretraining_does_not_depend_on_what_ran_before():
    """The initial weights are seeded too: a process that drew random numbers first gets the same network."""
    import torch

    from olfc.geometric import GeometricModel
    from olfc.learning.pretraining import PretrainConfig, pretrained_network

    geo = GeometricModel()
    cfg = PretrainConfig(samples=200, epochs=2)
    a = pretrained_network("B", geo, cfg, seed=0).mlp.state_dict()
    torch.rand(1000)  # e.g. another component used torch's global generator first
    b = pretrained_network("B", geo, cfg, seed=0).mlp.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
