"""CNMP, PEMP, CNEP and FFNN: shapes, masks, losses against hand-computed values."""

import math

import numpy as np
import pytest
import torch

from lfdbook.models.cnep import (
    CNEP,
    ExpertMLP,
    LossWeights,
    batch_entropy,
    cnep_loss,
    expert_usage,
    gate_information,
    gate_weighted_nll,
    individual_entropy,
    rescaled_weights,
)
from lfdbook.models.cnp import (
    CNMP,
    FFNN,
    PreparedInputs,
    gaussian_nll,
    masked_mean,
    masked_target_mean,
    mlp,
)
from lfdbook.models.pemp import PEMP
from lfdbook.models.phases import PositionalEncoding, step_index_scale


def _inputs(b=3, n=4, m=5, d_y=2, d_g=0, seed=0):
    g = torch.Generator().manual_seed(seed)
    out = dict(obs_t=torch.rand(b, n, 1, generator=g),
               obs_y=torch.randn(b, n, d_y, generator=g),
               obs_mask=torch.ones(b, n, dtype=torch.bool),
               query_t=torch.rand(b, m, 1, generator=g))
    if d_g:
        out["obs_gamma"] = torch.randn(b, n, d_g, generator=g)
        out["query_gamma"] = torch.randn(b, m, d_g, generator=g)
    return out


def test_mlp_width_convention():
    net = mlp(3, (8, 8), 2)
    linears = [layer for layer in net if isinstance(layer, torch.nn.Linear)]
    assert [(lin.in_features, lin.out_features) for lin in linears] == [(3, 8), (8, 8), (8, 2)]


def test_masked_mean_hand_computed():
    h = torch.tensor([[[1.0, 2.0], [3.0, 4.0], [100.0, 100.0]]])
    mask = torch.tensor([[True, True, False]])
    assert torch.allclose(masked_mean(h, mask), torch.tensor([[2.0, 3.0]]))


def test_gaussian_nll_hand_computed():
    nll = gaussian_nll(torch.tensor(0.0), torch.tensor(2.0), torch.tensor(1.0))
    assert float(nll) == pytest.approx(0.5 * math.log(2 * math.pi) + math.log(2.0) + 0.125)


def test_masked_target_mean_ignores_padding():
    v = torch.tensor([[[1.0, 3.0], [5.0, 7.0], [1e6, 1e6]]])  # (B=1, M=3, D=2)
    mask = torch.tensor([[True, True, False]])
    assert float(masked_target_mean(v, mask)) == pytest.approx(4.0)


@pytest.mark.parametrize("model_cls,kwargs", [
    (CNMP, {}), (PEMP, {"encoder_widths": (16,), "latent_dim": 16, "decoder_widths": (16,)}),
])
def test_cnmp_and_pemp_shapes_and_positive_std(model_cls, kwargs):
    torch.manual_seed(0)
    model = model_cls(d_y=2, d_gamma=1, **kwargs)
    mean, std = model(**_inputs(d_g=1))
    assert mean.shape == std.shape == (3, 5, 2)
    assert (std >= model.std_floor).all()


def test_cnep_shapes_and_gate():
    torch.manual_seed(0)
    model = CNEP(d_y=2, n_experts=3, encoder_widths=(16,), latent_dim=16, decoder_widths=(16,))
    mean, std, gate = model(**_inputs())
    assert mean.shape == std.shape == (3, 3, 5, 2) and gate.shape == (3, 3)
    assert torch.allclose(gate.sum(1), torch.ones(3))


@pytest.mark.parametrize("make", [lambda: CNMP(d_y=2), lambda: CNEP(d_y=2, n_experts=2),
                                  lambda: PEMP(d_y=2, encoder_widths=(16,), latent_dim=16,
                                               decoder_widths=(16,))])
def test_padding_never_changes_the_aggregate_or_prediction(make):
    torch.manual_seed(0)
    model = make()
    x = _inputs(b=2, n=3)
    padded = {k: v.clone() for k, v in x.items()}
    g = torch.Generator().manual_seed(1)
    padded["obs_t"] = torch.cat([x["obs_t"], torch.rand(2, 4, 1, generator=g)], 1)
    padded["obs_y"] = torch.cat([x["obs_y"], 1e3 * torch.randn(2, 4, 2, generator=g)], 1)
    padded["obs_mask"] = torch.cat([x["obs_mask"], torch.zeros(2, 4, dtype=torch.bool)], 1)
    r = model.encode(x["obs_t"], x["obs_y"], x["obs_mask"])
    r_pad = model.encode(padded["obs_t"], padded["obs_y"], padded["obs_mask"])
    assert torch.allclose(r, r_pad, atol=1e-6)
    for a, b in zip(model(**x), model(**padded), strict=True):
        assert torch.allclose(a, b, atol=1e-6)


def test_loss_terms_hand_computed():
    # two trajectories, two experts, one target each, d_y = 1
    mean = torch.zeros(2, 2, 1, 1)
    std = torch.ones(2, 2, 1, 1)
    y = torch.tensor([[[1.0]], [[0.0]]])
    mask = torch.ones(2, 1, dtype=torch.bool)
    gate = torch.tensor([[0.75, 0.25], [0.5, 0.5]])
    c = 0.5 * math.log(2 * math.pi)
    nll = torch.tensor([[c + 0.5, c + 0.5], [c, c]])
    want_rec = float((gate * nll).mean())  # mean over batch AND experts (carries 1/K)
    assert float(gate_weighted_nll(mean, std, y, mask, gate)) == pytest.approx(want_rec)
    p = torch.tensor([0.625, 0.375])
    assert float(batch_entropy(gate)) == pytest.approx(float(-(p * p.log()).sum()))
    h = [-(0.75 * math.log(0.75) + 0.25 * math.log(0.25)), math.log(2)]
    assert float(individual_entropy(gate)) == pytest.approx(sum(h) / 2)
    w = LossWeights(2.0, 3.0, 5.0)
    total, parts = cnep_loss(mean, std, y, mask, gate, w)
    assert float(total) == pytest.approx(2 * want_rec - 3 * parts["batch_entropy"]
                                         + 5 * parts["ind_entropy"])


def test_entropy_extremes():
    uniform = torch.full((4, 4), 0.25)
    assert float(batch_entropy(uniform)) == pytest.approx(math.log(4))
    one_hot = torch.eye(4)
    assert float(individual_entropy(one_hot)) == pytest.approx(0.0, abs=1e-9)
    assert float(batch_entropy(one_hot)) == pytest.approx(math.log(4))
    np.testing.assert_allclose(expert_usage(one_hot), [0.25] * 4)


def test_gate_information_against_hand_computed_splits():
    eye = np.eye(4)
    clean = np.repeat(eye, 2, axis=0)[:, None].repeat(5, axis=1)  # 8 demos, 2 per expert
    assert gate_information(clean) == pytest.approx(1.0)
    assert gate_information(np.full((8, 5, 4), 0.25)) == pytest.approx(0.0, abs=1e-12)
    one = np.zeros((8, 5, 4))
    one[..., 2] = 1.0
    assert gate_information(one) == pytest.approx(0.0, abs=1e-12)
    # 4 groups of demos; groups 1 and 2 share expert 3; group 3 takes expert 2 for 7 of
    # its 10 steps and expert 1 for 3 (the split seen in notebook 04d's development)
    g = np.zeros((4, 10, 4))
    g[0, :, 0] = g[1, :, 3] = g[2, :, 3] = 1.0
    g[3, :7, 2] = g[3, 7:, 1] = 1.0
    p = np.array([0.25, 0.075, 0.175, 0.5])
    h_e = -(p * np.log(p)).sum()
    h_e_given_d = -(0.7 * math.log(0.7) + 0.3 * math.log(0.3)) / 4
    assert gate_information(g) == pytest.approx((h_e - h_e_given_d) / math.log(4))
    assert 0.7 < gate_information(g) < 0.8
    for bad, msg in ((np.ones((4, 4)), "shape"), (np.ones((4, 2, 1)), "two experts"),
                     (np.full((2, 2, 2), np.nan), "finite"), (np.full((2, 2, 2), 0.7), "sum")):
        with pytest.raises(ValueError, match=msg):
            gate_information(bad)


def test_k_rescaling_matches_the_author():
    w = LossWeights(16.81, 10.672, 7.553)
    assert rescaled_weights(w, 2) == w
    w4 = rescaled_weights(w, 4)
    assert (w4.rec, w4.batch, w4.ind) == pytest.approx((16.81 * 2, 10.672 / 2, 7.553 / 2))
    w8 = rescaled_weights(w, 8)
    assert (w8.rec, w8.batch, w8.ind) == pytest.approx((16.81 * 4, 10.672 / 3, 7.553 / 3))
    assert rescaled_weights(w, 1) == LossWeights(1.0, 0.0, 0.0)
    assert CNEP(n_experts=4).loss_weights == w4
    assert CNEP(n_experts=4, rescale_by_experts=False).loss_weights == w


def test_winner_take_all_vs_mixture():
    mean = torch.tensor([[[[1.0]], [[3.0]]]])  # (B=1, K=2, M=1, D=1)
    std = torch.tensor([[[[0.5]], [[1.0]]]])
    gate = torch.tensor([[0.25, 0.75]])
    m, s = CNEP.select(mean, std, gate, "wta")
    assert float(m) == 3.0 and float(s) == 1.0
    m, s = CNEP.select(mean, std, gate, "moe")
    assert float(m) == pytest.approx(2.5)
    second = 0.25 * (0.25 + 1) + 0.75 * (1 + 9)
    assert float(s) == pytest.approx(math.sqrt(second - 2.5**2))
    with pytest.raises(ValueError, match="mode"):
        CNEP.select(mean, std, gate, "vote")


def test_batched_experts_equal_a_python_loop_over_experts():
    torch.manual_seed(0)
    experts = ExpertMLP(3, 5, (7, 6), 2)
    x = torch.randn(4, 9, 5)
    out = experts(x)
    loop = torch.stack([experts.expert(k)(x) for k in range(3)], dim=1)
    assert torch.allclose(out, loop, atol=1e-5)
    r, f = x[:, 0, :3], torch.randn(4, 9, 2)
    full = experts(torch.cat([r[:, None].expand(-1, 9, -1), f], -1))
    assert torch.allclose(experts.forward_split(r, f), full, atol=1e-5)


def test_positional_encoding_matches_eq_5_1():
    dim, scale = 6, 50.0
    pe = PositionalEncoding(dim=dim, scale=scale)
    t = torch.tensor([[0.0], [0.3], [1.0]])
    got = pe(t)
    for row, tv in zip(got, t[:, 0].tolist(), strict=True):
        pos = scale * tv
        for j in range(dim):
            i = j // 2
            arg = pos / 10000 ** (2 * i / dim)
            want = math.sin(arg) if j % 2 == 0 else math.cos(arg)
            assert float(row[j]) == pytest.approx(want, abs=1e-5)
    assert step_index_scale(1200, 0.2) == pytest.approx(0.2 * 1199)
    # on the step grid t = k / (T - 1), pos is the author's 0.2 * k
    t_grid = torch.tensor([[7 / 1199]])
    pe_author = PositionalEncoding(27, step_index_scale(1200))
    assert float(pe_author(t_grid)[0, 0]) == pytest.approx(math.sin(0.2 * 7), abs=1e-5)


def test_ffnn_shapes_and_predict():
    torch.manual_seed(0)
    net = FFNN(4, 2, (8, 8))
    assert net(torch.randn(5, 4)).shape == (5, 2)
    assert net.predict(np.zeros((3, 4))).shape == (3, 2)


def test_predict_single_and_batched_agree():
    torch.manual_seed(0)
    model = CNEP(d_y=1, n_experts=2, encoder_widths=(16,), latent_dim=16, decoder_widths=(16,))
    obs_t, obs_y = np.array([0.1, 0.5]), np.array([[0.3], [-0.2]])
    q = np.linspace(0, 1, 7)
    single = model.predict(obs_t, obs_y, q)
    batched = model.predict(np.stack([obs_t, obs_t]), np.stack([obs_y, obs_y]), np.stack([q, q]))
    assert single.mean.shape == (7, 1) and batched.mean.shape == (2, 7, 1)
    np.testing.assert_allclose(batched.mean[1], single.mean, atol=1e-6)
    assert isinstance(single.expert, int) and batched.expert.shape == (2,)
    moe = model.predict(obs_t, obs_y, q, mode="moe")
    assert moe.mean.shape == (7, 1)
    torch_in = model.predict(torch.tensor(obs_t), torch.tensor(obs_y), torch.tensor(q))
    np.testing.assert_allclose(torch_in.mean, single.mean, atol=1e-6)


def test_prepare_batches_the_inputs_of_predict():
    torch.manual_seed(0)
    model = CNEP(d_y=1, n_experts=2, encoder_widths=(16,), latent_dim=16, decoder_widths=(16,))
    obs_t, obs_y, q = np.array([0.1, 0.5]), np.array([[0.3], [-0.2]]), np.linspace(0, 1, 7)
    inputs = model.prepare(obs_t, obs_y, q)
    assert isinstance(inputs, PreparedInputs) and inputs.single
    assert inputs.obs_t.shape == (1, 2, 1) and inputs.obs_y.shape == (1, 2, 1)
    assert inputs.obs_mask.shape == (1, 2) and inputs.obs_mask.dtype == torch.bool
    assert inputs.query_t.shape == (1, 7, 1)
    assert inputs.obs_gamma is None and inputs.query_gamma is None
    model.eval()
    with torch.no_grad():
        mean, std, gate = model(*inputs[:-1])
    assert mean.shape == (1, 2, 7, 1) and gate.shape == (1, 2)
    pred = model.predict(obs_t, obs_y, q)
    k = int(gate[0].argmax())
    assert pred.expert == k
    np.testing.assert_array_equal(pred.mean, mean[0, k].double().numpy())
    batched = model.prepare(np.stack([obs_t] * 3), np.stack([obs_y] * 3), np.stack([q] * 3))
    assert not batched.single and batched.obs_y.shape == (3, 2, 1)
    cnmp = CNMP(d_y=1, d_gamma=2, encoder_widths=(8,), latent_dim=8, decoder_widths=(8,))
    ctx = cnmp.prepare([0.2], [[0.1]], [0.5, 0.7], context=[1.0, 2.0])
    assert ctx.obs_gamma.shape == (1, 1, 2) and ctx.query_gamma.shape == (1, 2, 2)
    with pytest.raises(ValueError, match="obs_t"):
        model.prepare(obs_t[:1], obs_y, q)
    with pytest.raises(ValueError, match="d_gamma"):
        model.prepare(obs_t, obs_y, q, context=[1.0])


def test_predict_with_context():
    torch.manual_seed(0)
    model = CNMP(d_y=1, d_gamma=2, encoder_widths=(8,), latent_dim=8, decoder_widths=(8,))
    a = model.predict([0.2], [[0.1]], [0.5, 0.7], context=[1.0, 2.0])
    b = model.predict([0.2], [[0.1]], [0.5, 0.7], obs_context=[[1.0, 2.0]],
                      query_context=[[1.0, 2.0], [1.0, 2.0]])
    np.testing.assert_allclose(a.mean, b.mean, atol=1e-6)


def test_beta_nll_gradients_and_config_round_trip(tmp_path):
    from lfdbook.models.cnp import beta_nll
    from lfdbook.models.registry import build_model
    from lfdbook.training import load_model, save_checkpoint

    y = torch.tensor([0.0, 0.0])
    mean = torch.tensor([1.0, 1.0], requires_grad=True)
    std = torch.tensor([0.01, 1.0])
    # beta = 0 is the NLL: the mean's gradient is (mean - y) / std^2, 10^4 times larger for
    # the confident target; beta = 1 gives both the squared error's gradient (mean - y)
    torch.testing.assert_close(beta_nll(mean, std, y, 0.0), gaussian_nll(mean, std, y))
    beta_nll(mean, std, y, 0.0).sum().backward()
    torch.testing.assert_close(mean.grad, torch.tensor([1e4, 1.0]))
    mean.grad = None
    beta_nll(mean, std, y, 1.0).sum().backward()
    torch.testing.assert_close(mean.grad, torch.tensor([1.0, 1.0]))
    # the std's optimum is unchanged: d/dstd at std = |mean - y| is zero for any beta
    s = torch.tensor([1.0], requires_grad=True)
    beta_nll(torch.tensor([1.0]), s, torch.tensor([0.0]), 1.0).sum().backward()
    assert abs(float(s.grad)) < 1e-6

    model = PEMP(d_y=2, d_gamma=1, encoder_widths=(8,), latent_dim=8, decoder_widths=(8,),
                 nll_beta=0.5)
    assert build_model(model.config()).nll_beta == 0.5
    path = save_checkpoint(tmp_path / "m", model)
    assert load_model(path).nll_beta == 0.5
    assert "nll_beta" not in CNMP().config()  # old configs stay valid
    with pytest.raises(ValueError, match="nll_beta"):
        CNMP(nll_beta=2.0)
    with pytest.raises(TypeError, match="nll_beta"):
        CNMP(nll_beta="1")


def test_no_phase_model_ignores_times_and_round_trips(tmp_path):
    """NoPhase: the CNP sees only gamma (the navigation local controller's form)."""
    from lfdbook.models.phases import NoPhase
    from lfdbook.training import load_model, save_checkpoint

    torch.manual_seed(0)
    model = CNMP(d_y=2, d_gamma=3, encoder_widths=(16,), latent_dim=8, decoder_widths=(16,),
                 phase=NoPhase())
    assert model.d_phase == 0 and model.encoder[0].in_features == 3 + 2
    obs_y = np.array([[0.1, 0.2]])
    ctx_obs = np.array([[0.0, 1.0, 2.0]])
    ctx_q = np.array([[0.5, -1.0, 0.3], [1.0, 0.0, 0.0]])
    a = model.predict([0.0], obs_y, [0.0, 0.0], obs_context=ctx_obs, query_context=ctx_q)
    b = model.predict([0.9], obs_y, [0.3, 1.0], obs_context=ctx_obs, query_context=ctx_q)
    np.testing.assert_array_equal(a.mean, b.mean)
    assert not np.allclose(a.mean[0], a.mean[1])
    path = save_checkpoint(tmp_path / "nophase", model)
    again = load_model(path)
    assert isinstance(again.phase, NoPhase)
    c = again.predict([0.0], obs_y, [0.0, 0.0], obs_context=ctx_obs, query_context=ctx_q)
    np.testing.assert_array_equal(a.mean, c.mean)
    with pytest.raises(ValueError, match="d_gamma"):
        CNMP(d_y=2, d_gamma=0, phase=NoPhase())


def test_linear_and_positional_phase_and_pe_cnep_round_trip(tmp_path):
    """The Section 6.3 phase [t, PE(t)] inside a CNEP (PE-CNEP) survives a checkpoint."""
    from lfdbook.models.phases import LinearAndPositional
    from lfdbook.training import load_model, save_checkpoint

    both = LinearAndPositional(dim=6, scale=50.0)
    t = torch.tensor([[0.0], [0.3], [1.0]])
    feats = both(t)
    assert both.out_dim == 7 and feats.shape == (3, 7)
    torch.testing.assert_close(feats[:, :1], t)
    torch.testing.assert_close(feats[:, 1:], PositionalEncoding(dim=6, scale=50.0)(t))
    torch.manual_seed(0)
    model = CNEP(d_y=2, n_experts=3, encoder_widths=(16,), latent_dim=16,
                 decoder_widths=(16,), phase=LinearAndPositional(dim=6, scale=50.0))
    assert model.encoder[0].in_features == 7 + 2
    obs_t, obs_y, q = np.array([0.2]), np.array([[0.1, -0.3]]), np.linspace(0, 1, 5)
    before = model.predict(obs_t, obs_y, q)
    loaded = load_model(save_checkpoint(tmp_path / "pecnep", model))
    assert loaded.phase.config() == {"kind": "linear+positional", "dim": 6, "scale": 50.0,
                                     "base": 10000.0}
    np.testing.assert_array_equal(loaded.predict(obs_t, obs_y, q).mean, before.mean)


def test_cnep_gamma_for_the_decoder_only(tmp_path):
    """``gamma_to_encoder=False``: the task parameters reach the experts but not the encoder,
    so the latent and the gate ignore them; the setting survives a checkpoint."""
    from lfdbook.training import load_model, save_checkpoint

    torch.manual_seed(0)
    model = CNEP(d_y=2, d_gamma=3, n_experts=2, encoder_widths=(16,), latent_dim=16,
                 decoder_widths=(16,), gamma_to_encoder=False)
    assert model.encoder[0].in_features == 1 + 2
    x = _inputs(b=2, n=3)
    g1, g2 = torch.randn(2, 3, 3), torch.randn(2, 3, 3)
    q1, q2 = torch.randn(2, 5, 3), torch.randn(2, 5, 3)
    r1 = model.encode(x["obs_t"], x["obs_y"], x["obs_mask"], g1)
    r2 = model.encode(x["obs_t"], x["obs_y"], x["obs_mask"], g2)
    torch.testing.assert_close(r1, r2)
    m1, _, gate1 = model(**x, obs_gamma=g1, query_gamma=q1)
    m2, _, gate2 = model(**x, obs_gamma=g2, query_gamma=q2)
    torch.testing.assert_close(gate1, gate2)
    assert not torch.allclose(m1, m2)
    assert model.config()["gamma_to_encoder"] is False
    assert "gamma_to_encoder" not in CNEP(d_y=2, d_gamma=3).config()
    loaded = load_model(save_checkpoint(tmp_path / "dec", model))
    assert loaded.gamma_to_encoder is False
    torch.testing.assert_close(loaded(**x, obs_gamma=g1, query_gamma=q1)[0], m1)
    with pytest.raises(TypeError, match="gamma_to_encoder"):
        CNEP(d_y=2, d_gamma=3, gamma_to_encoder="no")
