"""Periodic sets, the conditioning test and the contextual ProMP baseline (thesis Section 5.3)."""

from __future__ import annotations

import numpy as np
import pytest
from movement_primitives import promp as mp_promp

from lfdbook.baselines.promp import (
    DEFAULT_COUNTS,
    ProMP,
    oracle_best_on,
    rbf_basis,
    sweep_basis_counts,
)
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.data.periodic import (
    PeriodicTests,
    complex_cycle,
    complex_periodic_set,
    periodic_tests,
    score_periodic_tests,
    simple_periodic_set,
)


def _draws(seed, n, n_steps, max_cycles=5):
    """The documented draw order of the generators: cycles, phases, noise."""
    rng = np.random.default_rng(seed)
    cycles = rng.integers(1, max_cycles + 1, size=n)
    phases = rng.random(n)
    noise = rng.standard_normal((n, n_steps))
    return cycles, phases, noise


# -- generators ----------------------------------------------------------------------------

def test_simple_set_follows_its_formula():
    d = simple_periodic_set(30, 120, rng=np.random.default_rng(4), noise_std=0.0)
    cycles, phases, _ = _draws(4, 30, 120)
    t = np.linspace(0, 1, 120)
    want = 0.98 * np.sin(2 * np.pi * (cycles[:, None] * t + phases[:, None]))
    assert d.Y.shape == (30, 120, 1)
    np.testing.assert_allclose(d.t, t)
    np.testing.assert_allclose(d.Y[:, :, 0], want, atol=1e-12)
    np.testing.assert_array_equal(d.labels, cycles)
    assert d.context.shape == (30, 1)
    np.testing.assert_allclose(d.context[:, 0], cycles / 5)
    assert set(np.unique(d.labels)) <= {1, 2, 3, 4, 5}


def test_complex_set_follows_its_formula():
    d = complex_periodic_set(30, 400, rng=np.random.default_rng(5), noise_std=0.0)
    cycles, phases, _ = _draws(5, 30, 400)
    x = 4 * np.pi * (cycles[:, None] * np.linspace(0, 1, 400) + phases[:, None])
    want = 0.98 * (0.6 * np.sin(x) + 0.3 * np.sin(2.5 * x) + 0.1 * np.sin(5 * x))
    np.testing.assert_allclose(d.Y[:, :, 0], want, atol=1e-12)
    np.testing.assert_allclose(d.context[:, 0], cycles / 5)
    u = np.linspace(0, 1, 97)
    np.testing.assert_allclose(complex_cycle(u + 1), complex_cycle(u), atol=1e-12)  # period 1
    # The 0.6 sin x term oscillates twice per cycle: the strongest line is at 2 c.
    spectrum = np.abs(np.fft.rfft(d.Y[:, :-1, 0], axis=1))
    np.testing.assert_array_equal(spectrum.argmax(axis=1), 2 * cycles)


def test_generators_are_seeded_and_add_the_stated_noise():
    a = simple_periodic_set(20, 100, rng=np.random.default_rng(1))
    b = simple_periodic_set(20, 100, rng=np.random.default_rng(1))
    c = simple_periodic_set(20, 100, rng=np.random.default_rng(2))
    np.testing.assert_array_equal(a.Y, b.Y)
    assert not np.allclose(a.Y, c.Y)
    clean = simple_periodic_set(20, 100, rng=np.random.default_rng(1), noise_std=0.0)
    _, _, noise = _draws(1, 20, 100)
    np.testing.assert_allclose(a.Y - clean.Y, 0.02 * noise[:, :, None], atol=1e-12)
    cx = complex_periodic_set(20, 100, rng=np.random.default_rng(1))
    cx_clean = complex_periodic_set(20, 100, rng=np.random.default_rng(1), noise_std=0.0)
    np.testing.assert_allclose(cx.Y - cx_clean.Y, 0.01 * noise[:, :, None], atol=1e-12)


def test_context_scales_with_max_cycles():
    d = simple_periodic_set(40, 50, rng=np.random.default_rng(0), max_cycles=8)
    assert d.labels.max() <= 8
    np.testing.assert_allclose(d.context[:, 0], d.labels / 8)


# -- the tests and their scoring -----------------------------------------------------------

@pytest.fixture(scope="module")
def small_set():
    return simple_periodic_set(60, 300, rng=np.random.default_rng(0))


def test_periodic_tests_are_seeded_and_valid(small_set):
    a = periodic_tests(small_set, 1000, rng=np.random.default_rng(3), min_obs=2, max_obs=10)
    b = periodic_tests(small_set, 1000, rng=np.random.default_rng(3), min_obs=2, max_obs=10)
    np.testing.assert_array_equal(a.traj, b.traj)
    assert all(np.array_equal(x, y) for x, y in zip(a.obs, b.obs, strict=True))
    assert len(a) == 1000
    counts = np.bincount(a.traj, minlength=60)
    assert counts.min() >= 1000 // 60 and counts.max() <= 1000 // 60 + 1
    assert set(a.n_obs) == set(range(2, 11))  # uniform on 2..10, all values drawn
    for obs in a.obs:
        assert obs.dtype.kind == "i"
        assert np.all((obs >= 0) & (obs < 300))
        assert np.all(np.diff(obs) > 0)  # sorted and unique
    c = periodic_tests(small_set, 1000, rng=np.random.default_rng(4))
    assert not np.array_equal(a.traj, c.traj)
    assert c.n_obs.min() >= 1 and c.n_obs.max() <= 100


def test_scoring_hand_computed_case():
    demos = Demonstrations(np.array([[[0.0], [1.0], [2.0], [3.0]]]), context=[[0.4]])
    tests = PeriodicTests(np.array([0]), (np.array([1]),), n_demos=1, n_steps=4)
    seen = {}

    def zero(obs_t, obs_y, query_t, context):
        seen.update(obs_t=obs_t, obs_y=obs_y, query_t=query_t, context=context)
        return np.zeros((len(query_t), 1))

    scores = score_periodic_tests(zero, demos, tests)
    np.testing.assert_allclose(scores.full, [(0 + 1 + 4 + 9) / 4])
    np.testing.assert_allclose(scores.unobserved, [(0 + 4 + 9) / 3])
    np.testing.assert_allclose(seen["obs_t"], [1 / 3])
    np.testing.assert_allclose(seen["obs_y"], [[1.0]])
    np.testing.assert_allclose(seen["query_t"], demos.t)
    np.testing.assert_allclose(seen["context"], [0.4])


def test_perfect_and_constant_predictors(small_set):
    tests = periodic_tests(small_set, 200, rng=np.random.default_rng(0))
    order = iter(tests.traj)
    perfect = score_periodic_tests(lambda *a: small_set.Y[next(order)], small_set, tests)
    np.testing.assert_array_equal(perfect.full, 0.0)
    np.testing.assert_array_equal(perfect.unobserved, 0.0)
    zero = score_periodic_tests(lambda ot, oy, qt, c: np.zeros((len(qt), 1)), small_set, tests)
    # E[(A sin + noise)^2] = A^2 / 2 + noise_std^2 over whole cycles.
    assert zero.full.mean() == pytest.approx(0.98**2 / 2 + 0.02**2, rel=0.02)
    assert zero.unobserved.shape == zero.full.shape == (200,)


def test_scoring_rejects_bad_input(small_set):
    tests = periodic_tests(small_set, 5, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="predict"):
        score_periodic_tests(lambda ot, oy, qt, c: np.zeros(len(qt)), small_set, tests)
    with pytest.raises(ValueError, match="predict"):
        score_periodic_tests(lambda ot, oy, qt, c: np.full((len(qt), 1), np.nan), small_set,
                             tests)
    with pytest.raises(TypeError, match="predict"):
        score_periodic_tests(None, small_set, tests)
    with pytest.raises(TypeError, match="tests"):
        score_periodic_tests(lambda *a: None, small_set, [(0, [1])])
    other = simple_periodic_set(10, 300, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="tests were drawn"):
        score_periodic_tests(lambda *a: None, other, tests)


def test_generators_and_tests_reject_bad_input(small_set):
    with pytest.raises(ValueError, match="n must"):
        simple_periodic_set(0, rng=np.random.default_rng(0))
    with pytest.raises(TypeError, match="rng"):
        simple_periodic_set(10, rng=0)
    with pytest.raises(ValueError, match="noise_std"):
        complex_periodic_set(10, rng=np.random.default_rng(0), noise_std=-1.0)
    with pytest.raises(ValueError, match="n_steps"):
        complex_periodic_set(10, 1, rng=np.random.default_rng(0))
    with pytest.raises(TypeError, match="max_cycles"):
        simple_periodic_set(10, rng=np.random.default_rng(0), max_cycles=2.5)
    with pytest.raises(ValueError, match="max_obs"):
        periodic_tests(small_set, rng=np.random.default_rng(0), max_obs=300)
    with pytest.raises(ValueError, match="max_obs"):
        periodic_tests(small_set, rng=np.random.default_rng(0), min_obs=5, max_obs=4)
    with pytest.raises(ValueError, match="n_tests"):
        periodic_tests(small_set, 0, rng=np.random.default_rng(0))
    with pytest.raises(TypeError, match="demos"):
        periodic_tests(small_set.Y, rng=np.random.default_rng(0))


# -- contextual ProMP ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def model(small_set):
    return ProMP(30, contextual=True).fit(small_set)


def test_basis_matches_movement_primitives():
    t = np.linspace(0, 1, 200)
    w = np.random.default_rng(0).standard_normal(17)
    want = mp_promp.ProMP(1, 17).trajectory_from_weights(t.copy(), w)[:, 0]
    np.testing.assert_allclose(rbf_basis(17, t) @ w, want, atol=1e-12)


def test_closed_form_matches_condition_position(small_set, model):
    i, obs = 3, np.array([5, 40, 41, 180, 299])
    fast = model.predict(small_set.t[obs], small_set.Y[i][obs], small_set.t,
                         small_set.context[i])
    slow = model.conditioned_promp(small_set.t[obs], small_set.Y[i][obs], small_set.context[i])
    np.testing.assert_allclose(fast, slow.mean_trajectory(small_set.t.copy()), atol=1e-8)


def test_closed_form_matches_condition_position_in_two_dimensions(small_set):
    y2 = np.concatenate([small_set.Y, 0.5 - 0.3 * small_set.Y ** 2], axis=2)
    demos2 = Demonstrations(y2, small_set.t, small_set.context, small_set.labels)
    m = ProMP(12, contextual=True, obs_var=1e-3).fit(demos2)
    obs = np.array([0, 77, 150, 222])
    fast = m.predict(demos2.t[obs], y2[7][obs], demos2.t, demos2.context[7])
    slow = m.conditioned_promp(demos2.t[obs], y2[7][obs], demos2.context[7])
    assert fast.shape == (300, 2)
    np.testing.assert_allclose(fast, slow.mean_trajectory(demos2.t.copy()), atol=1e-8)


def test_conditioning_goes_through_the_observations(small_set, model):
    rng = np.random.default_rng(1)
    err_cond, err_prior = [], []
    for i in range(0, 60, 6):
        obs = np.sort(rng.choice(300, 8, replace=False))
        y, t, g = small_set.Y[i], small_set.t, small_set.context[i]
        cond = model.predict(t[obs], y[obs], t, g)
        prior = model.predict(t[:0], y[:0], t, g)
        err_cond.append(((cond[obs] - y[obs]) ** 2).mean())
        err_prior.append(((prior[obs] - y[obs]) ** 2).mean())
    assert np.mean(err_cond) < 0.05 * np.mean(err_prior)
    assert np.mean(err_cond) < 5e-3


def test_context_selects_the_frequency():
    d = simple_periodic_set(60, 300, rng=np.random.default_rng(3), noise_std=0.0)
    m = ProMP(30, contextual=True).fit(d)
    obs = np.array([10, 37])  # the same two points of one trajectory for every context
    for cycles in range(1, 6):
        y = m.predict(d.t[obs], d.Y[0][obs], d.t, [cycles / 5])
        assert np.abs(np.fft.rfft(y[:-1, 0])).argmax() == cycles


def test_component_prior_and_fixed_obs_var_run(small_set):
    m = ProMP(20, contextual=True, weight_prior="component", obs_var=1e-4).fit(small_set)
    y = m.predict(small_set.t[[3, 90]], small_set.Y[0][[3, 90]], small_set.t,
                  small_set.context[0])
    assert y.shape == (300, 1) and np.all(np.isfinite(y))


def test_sweep_basis_counts_and_oracle(small_set):
    train, val = small_set.split(0.2, seed=0)
    val_tests = periodic_tests(val, 40, rng=np.random.default_rng(0))
    counts = np.array([8.0, 14.0, 25.0])
    sel = sweep_basis_counts(train, val, val_tests, counts)
    assert sel.best in (8, 14, 25)
    assert sel.score.shape == (3,) and np.all(np.isfinite(sel.score))
    assert sel.best == sel.candidates[np.argmin(sel.score)]
    orc = oracle_best_on(train, val, val_tests, counts, metric="unobserved")
    assert orc.best in (8, 14, 25) and np.all(np.isfinite(orc.score))
    assert len(DEFAULT_COUNTS) == 30 and DEFAULT_COUNTS[0] == 5 and DEFAULT_COUNTS[-1] == 50


def test_contextual_promp_rejects_bad_input(small_set, model):
    with pytest.raises(ValueError, match="n_weights_per_dim"):
        ProMP(1, contextual=True)
    with pytest.raises(ValueError, match="n_weights_per_dim"):
        ProMP(10.5, contextual=True)
    with pytest.raises(TypeError, match="n_weights_per_dim"):
        ProMP("10", contextual=True)
    with pytest.raises(ValueError, match="init_params"):
        ProMP(10, contextual=True, init_params="best")
    with pytest.raises(ValueError, match="weight_prior"):
        ProMP(10, contextual=True, weight_prior="mode")
    with pytest.raises(ValueError, match="obs_var"):
        ProMP(10, contextual=True, obs_var=-1.0)
    with pytest.raises(ValueError, match="obs_var"):
        ProMP(10, contextual=True, obs_var="auto")
    with pytest.raises(ValueError, match="context"):
        ProMP(10, contextual=True).fit(Demonstrations(small_set.Y))
    with pytest.raises(TypeError, match="demos"):
        ProMP(10, contextual=True).fit(small_set.Y)
    with pytest.raises(ValueError, match="demos.t"):
        ProMP(10, contextual=True).fit(Demonstrations(small_set.Y, 0.5 * small_set.t,
                                               small_set.context))
    with pytest.raises(RuntimeError, match="fit"):
        ProMP(10, contextual=True).predict([0.5], [[0.0]], small_set.t, [0.2])
    t, y, g = small_set.t, small_set.Y[0], small_set.context[0]
    with pytest.raises(ValueError, match="context"):
        model.predict(t[:2], y[:2], t, [0.2, 0.4])
    with pytest.raises(ValueError, match="obs_t"):
        model.predict([1.5], [[0.0]], t, g)
    with pytest.raises(ValueError, match="obs_y"):
        model.predict(t[:2], y[:3], t, g)
    with pytest.raises(ValueError, match="query_t"):
        model.predict(t[:2], y[:2], t[:, None], g)
    train, val = small_set.split(0.2, seed=0)
    vt = periodic_tests(val, 5, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"counts\[1\]"):
        sweep_basis_counts(train, val, vt, [10, 12.5])
    with pytest.raises(ValueError, match="metric"):
        sweep_basis_counts(train, val, vt, [10], metric="l2")
