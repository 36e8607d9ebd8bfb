"""Demonstrations, the sampler, fit, checkpoints, resume, determinism and the PID controller."""

import json

import numpy as np
import pytest
import torch

from lfdbook.control import pid
from lfdbook.data import synthetic
from lfdbook.data.demonstrations import Demonstrations, Normaliser
from lfdbook.models.cnep import CNEP
from lfdbook.models.cnp import CNMP
from lfdbook.models.pemp import PEMP
from lfdbook.seeding import seed_everything
from lfdbook.training import ContextTargetSampler, fit, load_model, save_checkpoint


def _demos(n=12, seed=0):
    return synthetic.bimodal_sinusoids(n // 2, 50, rng=np.random.default_rng(seed))


def _small(cls=CNMP, **kw):
    seed_everything(0)
    kw.setdefault("encoder_widths", (16, 16))
    kw.setdefault("latent_dim", 16)
    kw.setdefault("decoder_widths", (16, 16))
    return cls(d_y=1, **kw)


def test_normalisation_round_trip():
    rng = np.random.default_rng(0)
    y = rng.normal([3.0, -1.0], [2.0, 0.1], size=(5, 40, 2))
    norm = Demonstrations(y).normaliser()
    z = norm.transform(y)
    np.testing.assert_allclose(z.reshape(-1, 2).mean(0), 0, atol=1e-12)
    np.testing.assert_allclose(z.reshape(-1, 2).std(0), 1, atol=1e-12)
    np.testing.assert_allclose(norm.inverse(z), y, atol=1e-12)
    np.testing.assert_allclose(norm.inverse_std(np.ones(2)), norm.scale)
    const = Normaliser.fit(np.ones((2, 3, 1)))  # a constant dimension keeps scale 1
    np.testing.assert_allclose(const.transform(np.ones((1, 1))), 0)


def test_split_is_seeded_stratified_and_disjoint():
    d = _demos(40)
    tr, va = d.split(0.25, seed=3)
    tr2, va2 = d.split(0.25, seed=3)
    np.testing.assert_array_equal(va.Y, va2.Y)
    assert len(tr) == 30 and len(va) == 10
    assert np.bincount(va.labels).tolist() == [5, 5]
    assert not set(map(bytes, tr.Y)) & set(map(bytes, va.Y))


def test_demonstrations_save_load(tmp_path):
    d = _demos()
    path = d.save(tmp_path / "demos.npz")
    back = Demonstrations.load(path)
    np.testing.assert_array_equal(back.Y, d.Y)
    np.testing.assert_array_equal(back.labels, d.labels)
    assert back.t.shape == (50,)


def test_sampler_draws_disjoint_variable_contexts():
    d = _demos()
    s = ContextTargetSampler(d, batch_size=64, n_max=5, m_max=7)
    b = s.sample(torch.Generator().manual_seed(0))
    assert b.obs_t.shape == (64, 5, 1) and b.query_y.shape == (64, 7, 1)
    n, m = b.obs_mask.sum(1), b.query_mask.sum(1)
    assert n.min() >= 1 and n.max() <= 5 and m.min() >= 1 and m.max() <= 7
    assert len(set(n.tolist())) > 1  # the context size varies within a batch
    # masks are prefixes, and observed and target times never coincide
    assert (b.obs_mask.int().diff(dim=1) <= 0).all()
    for i in range(64):
        obs = set(b.obs_t[i, : n[i], 0].tolist())
        tgt = set(b.query_t[i, : m[i], 0].tolist())
        assert not obs & tgt
    # values are read from the right demonstration at the right time
    k = torch.searchsorted(torch.tensor(d.t, dtype=torch.float32), b.obs_t[0, 0, 0])
    assert float(b.obs_y[0, 0, 0]) == pytest.approx(d.Y[int(b.traj[0]), int(k), 0], abs=1e-5)


def test_sampler_with_context_per_demo_and_per_step():
    d = _demos()
    per_demo = Demonstrations(d.Y, d.t, context=np.arange(12.0)[:, None])
    b = ContextTargetSampler(per_demo, batch_size=4, n_max=3, m_max=3).sample(
        torch.Generator().manual_seed(0))
    assert torch.equal(b.obs_gamma[:, 0, 0], b.traj.float())
    per_step = Demonstrations(d.Y, d.t, context=np.broadcast_to(d.t[None, :, None], (12, 50, 1)))
    b = ContextTargetSampler(per_step, batch_size=4, n_max=3, m_max=3).sample(
        torch.Generator().manual_seed(0))
    assert torch.allclose(b.obs_gamma, b.obs_t)


def test_loss_falls_and_history_is_recorded():
    d = _demos()
    model = _small()
    h = fit(model, d, d, n_iters=400, batch_size=16, n_max=5, m_max=5, lr=3e-3, seed=0,
            val_every=100, log_every=10, progress=False)
    assert len(h.loss) == 40 and h.val_iters == [100, 200, 300, 400]
    # measured: NLL 1.45 -> 1.08 (means of 5 logs), validation MSE 0.695 -> 0.552
    assert np.mean(h.loss[-5:]) < np.mean(h.loss[:5]) - 0.2
    assert h.val_mse[-1] < 0.85 * h.val_mse[0]
    assert all(b < a for a, b in zip(h.val_mse, h.val_mse[1:], strict=False))
    assert h.best_val_mse == min(h.val_mse) and h.best_iter == 400


def test_same_seed_same_loss_curve():
    d = _demos()
    curves = []
    for _ in range(2):
        model = _small(CNEP, n_experts=2)
        curves.append(fit(model, d, n_iters=60, batch_size=8, n_max=5, m_max=5, seed=4,
                          log_every=5, progress=False).loss)
    assert curves[0] == curves[1]
    other = fit(_small(CNEP, n_experts=2), d, n_iters=60, batch_size=8, n_max=5, m_max=5,
                seed=5, log_every=5, progress=False).loss
    assert other != curves[0]


@pytest.mark.parametrize("cls,kw", [(CNMP, {}), (CNEP, {"n_experts": 3}),
                                    (PEMP, {"pe_dim": 8, "pe_scale": 10.0})])
def test_checkpoint_round_trip_gives_identical_predictions(tmp_path, cls, kw):
    model = _small(cls, **kw)
    fit(model, _demos(), n_iters=20, batch_size=4, n_max=3, m_max=3, progress=False)
    path = save_checkpoint(tmp_path / "model", model)
    assert path.name == "model.pt" and (tmp_path / "model.json").exists()
    back = load_model(tmp_path / "model")
    assert type(back) is cls and back.config() == model.config()
    q = np.linspace(0, 1, 9)
    a, b = model.predict([0.2], [[0.4]], q), back.predict([0.2], [[0.4]], q)
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.std, b.std)


def test_interrupted_and_resumed_run_ends_with_the_same_weights(tmp_path):
    d = _demos()
    kwargs = dict(batch_size=8, n_max=5, m_max=5, lr=1e-3, seed=2, val_every=20,
                  progress=False)
    whole = _small(CNEP, n_experts=2)
    fit(whole, d, d, n_iters=80, **kwargs)
    part = _small(CNEP, n_experts=2)
    fit(part, d, d, n_iters=40, checkpoint=tmp_path / "run", **kwargs)  # "interrupted" at 40
    resumed = _small(CNEP, n_experts=2)  # a fresh process would rebuild the model like this
    h = fit(resumed, d, d, n_iters=80, checkpoint=tmp_path / "run", resume=True, **kwargs)
    for (name, a), b in zip(whole.state_dict().items(), resumed.state_dict().values(),
                            strict=True):
        assert torch.equal(a, b), name
    assert h.val_iters == [20, 40, 60, 80]
    meta = json.loads((tmp_path / "run.json").read_text())
    assert meta["history"]["iters"][-1] == 80


def test_pid_passes_via_points_and_returns_to_the_model_trajectory():
    t = np.linspace(0, 1, 101)
    traj = np.sin(2 * np.pi * t)
    via_t, via_y = np.array([0.3, 1.0]), np.array([[1.5], [0.4]])
    out = pid.pid_via_points(traj, t, via_t, via_y, decay_steps=10)
    assert out.shape == traj.shape
    assert out[30] == pytest.approx(1.5, abs=1e-9) and out[100] == pytest.approx(0.4, abs=1e-9)
    far = np.r_[0:20, 41:90]
    np.testing.assert_allclose(out[far], traj[far], atol=1e-9)
    # the correction fades linearly: half of it 5 steps away
    ref = pid.via_point_reference(traj, t, via_t, via_y, decay_steps=10)
    assert ref[35, 0] - traj[35] == pytest.approx(0.5 * (1.5 - traj[30]))


def test_pid_converges_from_an_offset_start():
    t = np.linspace(0, 1, 201)
    traj = np.stack([t, t**2], axis=1)
    out = pid.pid_via_points(traj, t, [0.5], [[0.5, 0.25]], x0=[0.5, -0.5], kp=40.0, ki=5.0)
    assert np.abs(out[0] - [0.5, -0.5]).max() < 1e-12
    assert np.abs(out[-20:] - traj[-20:]).max() < 0.02


def test_sampler_options_share_sizes_or_times_across_the_batch():
    d = _demos()
    gen = torch.Generator().manual_seed(0)
    sizes = ContextTargetSampler(d, batch_size=16, n_max=5, m_max=7, sizes_per_batch=True)
    for _ in range(5):
        b = sizes.sample(gen)
        assert len(set(b.obs_mask.sum(1).tolist())) == 1
        assert len(set(b.query_mask.sum(1).tolist())) == 1
        assert len({tuple(row) for row in b.obs_t[:, :, 0].tolist()}) > 1  # times differ
    shared = ContextTargetSampler(d, batch_size=16, n_max=5, m_max=7, shared_times=True)
    b = shared.sample(gen)
    assert (b.obs_t == b.obs_t[:1]).all() and (b.query_t == b.query_t[:1]).all()


def test_observation_noise_perturbs_observations_only():
    """``obs_noise``: Gaussian noise of the given per-dimension std on the observations, none
    on the targets; without it (or with zeros) the batches are exactly the plain ones."""
    from lfdbook.training import ContextTargetSampler

    demos = Demonstrations(np.random.default_rng(0).normal(size=(6, 30, 3)))

    def draw(noise):
        s = ContextTargetSampler(demos, batch_size=200, n_max=4, m_max=4, obs_noise=noise)
        return s.sample(torch.Generator().manual_seed(3))

    plain, zero, noisy = draw(None), draw([0.0, 0.0, 0.0]), draw([0.0, 0.5, 0.0])
    assert torch.equal(plain.obs_y, zero.obs_y) and torch.equal(plain.query_y, zero.query_y)
    assert torch.equal(plain.query_y, noisy.query_y) and torch.equal(plain.obs_t, noisy.obs_t)
    diff = noisy.obs_y - plain.obs_y
    assert torch.equal(diff[..., [0, 2]], torch.zeros_like(diff[..., [0, 2]]))
    assert 0.45 < float(diff[..., 1].std()) < 0.55
    assert torch.allclose(draw(0.5).obs_y.sub(plain.obs_y).std(), torch.tensor(0.5), atol=0.05)
    for bad in ([0.1, 0.2], [-0.1, 0.0, 0.0], [np.nan, 0.0, 0.0]):
        with pytest.raises(ValueError, match="obs_noise"):
            draw(bad)
