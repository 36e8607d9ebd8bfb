"""The classical baselines of Table 4.1 (thesis Section 4.4.3): ProMP, trajectory GMM, time GMR."""

from __future__ import annotations

import numpy as np
import pytest
from gmr import GMM
from gmr.gmm import covariance_initialization
from movement_primitives import promp as mp_promp
from scipy.spatial.distance import pdist
from scipy.stats import norm

from lfdbook.baselines.gmm_gmr import (
    TimeGMR,
    TrajectoryGMM,
    fit_gmm,
    interpolation_matrix,
    mean_pairwise_distance,
    select_gmm_components,
)
from lfdbook.baselines.promp import (
    PROMP_BASIS_COUNTS,
    ProMP,
    condition_weight_gaussian,
    sweep_basis_counts,
)
from lfdbook.data import synthetic
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation import protocols


def _one_mode(n=30, n_steps=60, d_y=1, seed=0):
    """One mode with continuous variation: ``y = a sin(2 pi t) + c`` per demo and dimension.

    Two parameters per dimension, so two via points (one at t = 1, where ``y = c``) pin a demo.
    """
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n_steps)
    a = 1 + 0.3 * rng.standard_normal((n, 1, d_y))
    c = 0.2 * rng.standard_normal((n, 1, d_y))
    y = a * np.sin(2 * np.pi * t)[None, :, None] + c
    return Demonstrations(y, t)


@pytest.fixture(scope="module")
def bimodal():
    demos = synthetic.bimodal_sinusoids(80, 200, rng=np.random.default_rng(0))
    train, val = demos.split(0.2, seed=0)
    tests = protocols.via_point_tests(train, synthetic.bimodal_mode_means(train.t), 50,
                                      rng=np.random.default_rng(1))
    val_tests = protocols.via_point_tests(val, synthetic.bimodal_mode_means(val.t), 50,
                                          rng=np.random.default_rng(2))
    return train, val, tests, val_tests


def _mad(model, demos, tests):
    return protocols.evaluate_via_point_tests(model.predict, demos, tests)["mad"].mean()


# -- ProMP against movement_primitives ---------------------------------------------------------

def test_promp_weights_are_movement_primitives_weights():
    demos = _one_mode(5, 40, d_y=2)
    model = ProMP(7).fit(demos)
    ref = mp_promp.ProMP(n_dims=2, n_weights_per_dim=7)
    want = np.stack([ref.weights(demos.t.copy(), y) for y in demos.Y])
    np.testing.assert_allclose(model.weights_, want, atol=1e-8)
    np.testing.assert_allclose(model.weight_mean_, want.mean(axis=0), atol=1e-8)
    np.testing.assert_allclose(model.weight_cov_,
                               np.cov(want.T, bias=True) + 1e-8 * np.eye(14), atol=1e-8)


@pytest.mark.parametrize("obs_var", ["residual", 0.05])
def test_promp_closed_form_equals_chained_condition_position(obs_var):
    demos = _one_mode(12, 50, d_y=2)
    model = ProMP(8, obs_var=obs_var).fit(demos)
    obs_t = np.array([0.13, 0.5, 1.0])
    obs_y = np.array([[0.7, -0.2], [0.1, 0.3], [0.4, 0.0]])
    slow = model.conditioned_promp(obs_t, obs_y)
    np.testing.assert_allclose(model.predict(obs_t, obs_y, demos.t),
                               slow.mean_trajectory(demos.t), atol=1e-9)
    noise = model.residual_var_ if obs_var == "residual" else np.full(2, obs_var)
    mean, cov = condition_weight_gaussian(model.weight_mean_, model.weight_cov_, 8, obs_t, obs_y,
                                          noise)
    np.testing.assert_allclose(mean, slow.weight_mean, atol=1e-9)
    np.testing.assert_allclose(cov, slow.weight_cov, atol=1e-9)


# -- shared helpers ----------------------------------------------------------------------------

def test_interpolation_matrix_hand_computed():
    grid = np.array([0.0, 0.5, 1.0])
    b = interpolation_matrix(grid, [0.0, 0.25, 0.5, 1.0])
    np.testing.assert_allclose(b, [[1, 0, 0], [0.5, 0.5, 0], [0, 1, 0], [0, 0, 1]])
    # Outside the grid the nearest end value is taken, as numpy.interp does.
    np.testing.assert_allclose(interpolation_matrix([0.2, 0.6], [0.0, 0.9]), [[1, 0], [0, 1]])


def test_kmeans_start_is_gmrs_without_the_quadratic_cost():
    x = np.random.default_rng(3).normal(size=(120, 3)) * [1.0, 2.0, 0.5]
    np.testing.assert_allclose(mean_pairwise_distance(x),
                               [pdist(x[:, [i]]).mean() for i in range(3)], rtol=1e-12)
    np.testing.assert_allclose(covariance_initialization(x, 4)[0],
                               np.diag((mean_pairwise_distance(x) / 4) ** 2), rtol=1e-12)
    ours = fit_gmm(x, 3, random_state=5, init_params="kmeans++", reg_covar=0.0)
    theirs = GMM(3, random_state=5).from_samples(x, init_params="kmeans++")
    np.testing.assert_allclose(ours.means, theirs.means, atol=1e-9)
    np.testing.assert_allclose(ours.covariances, theirs.covariances, atol=1e-9)


# -- shapes and the models' own limits ---------------------------------------------------------

@pytest.mark.parametrize("make", [lambda: ProMP(8), lambda: TrajectoryGMM(2),
                                  lambda: TimeGMR(4)])
def test_fit_predict_shapes_and_seeded_determinism(make):
    demos = _one_mode(16, 40, d_y=2)
    a, b = make().fit(demos), make().fit(demos)
    query = np.linspace(0, 1, 17)
    obs_t, obs_y = demos.t[[5, 39]], demos.Y[3, [5, 39]]
    pred = a.predict(obs_t, obs_y, query)
    assert pred.shape == (17, 2) and np.all(np.isfinite(pred))
    np.testing.assert_array_equal(pred, b.predict(obs_t, obs_y, query))
    assert a.predict(obs_t[:0], obs_y[:0], query).shape == (17, 2)


def test_unconditioned_predictions_are_the_models_means():
    demos = _one_mode(16, 40, d_y=1)
    none_t, none_y = np.zeros(0), np.zeros((0, 1))
    promp = ProMP(9).fit(demos)
    np.testing.assert_allclose(promp.predict(none_t, none_y, demos.t),
                               promp.promp().mean_trajectory(demos.t), atol=1e-10)
    # EM's mixture mean is the sample mean of the scores, so the trajectory GMM returns the
    # mean demonstration.
    traj = TrajectoryGMM(3).fit(demos)
    np.testing.assert_allclose(traj.predict(none_t, none_y, demos.t), demos.Y.mean(axis=0),
                               atol=1e-8)
    gmr_model = TimeGMR(4).fit(demos)
    np.testing.assert_allclose(gmr_model.predict(none_t, none_y, demos.t),
                               gmr_model.gmm_.predict(np.array([0]), demos.t[:, None]),
                               atol=1e-12)


@pytest.mark.parametrize("d_y", [1, 2])
def test_one_mode_both_promp_and_trajectory_gmm_pass_through_the_via_points(d_y):
    every = _one_mode(31, 60, d_y=d_y, seed=4)
    demos, truth = every.subset(np.arange(30)), every.Y[30]   # the last one is held out
    obs_idx = np.array([20, 59])
    obs_t, obs_y = demos.t[obs_idx], truth[obs_idx]
    # ProMP is limited by its basis (fit residual RMS 0.004 with 20 weights, MAD measured
    # 0.010); the trajectory GMM represents the demos exactly (MAD measured 7e-6).
    for model, tol in ((ProMP(20).fit(demos), 0.02), (TrajectoryGMM(1).fit(demos), 1e-3)):
        pred = model.predict(obs_t, obs_y, demos.t)
        np.testing.assert_allclose(pred[obs_idx], obs_y, atol=tol / 4)
        assert np.abs(pred - truth).mean() < tol


def test_time_gmr_reweighting_matches_its_formula():
    model = TimeGMR(3)
    # Components A and B share the time t = 0.5 with opposite values; C sits far away at t = 0.
    means = np.array([[0.5, 1.0], [0.5, -1.0], [0.0, 0.0]])
    covs = np.array([np.diag([0.01, 0.04]), np.diag([0.01, 0.04]), np.diag([1e-4, 0.04])])
    priors = np.array([0.3, 0.3, 0.4])
    model.gmm_ = GMM(3, priors=priors, means=means, covariances=covs)
    model.d_y_ = 1
    obs_t, obs_y = np.array([0.5]), np.array([[0.9]])
    h = priors * norm.pdf(0.5, means[:, 0], np.sqrt(covs[:, 0, 0]))
    h /= h.sum()
    p = norm.pdf(0.9, means[:, 1], 0.2)                 # y | t is y's own Gaussian here
    want = priors * (p / (h @ p)) ** h
    np.testing.assert_allclose(model.component_priors(obs_t, obs_y), want / want.sum(),
                               rtol=1e-10)
    # C does not cover t = 0.5, so the observation leaves its prior (relative to A + B) alone.
    assert want[2] == pytest.approx(priors[2])
    assert model.predict(obs_t, obs_y, obs_t)[0, 0] == pytest.approx(1.0, abs=1e-6)
    assert model.predict(obs_t[:0], obs_y[:0], obs_t)[0, 0] == pytest.approx(0.0, abs=1e-6)


# -- the bimodal set of Table 4.1 --------------------------------------------------------------

def test_bimodal_via_point_mads(bimodal):
    """Measured MADs (thesis Table 4.1, bimodal column: ProMP 0.312, GMM-GMR 0.096).

    The set is ``y = m_k(t) + c`` with one constant offset ``c`` per demo, so it lies on a
    two-parameter family (which mode, and ``c``) that a single Gaussian already spans; two via
    points, one of them at t = 1 where the modes are 1 apart, pin both parameters.  Properly
    conditioned linear-Gaussian models therefore do not average the modes here: ProMP is limited
    only by its basis, the trajectory GMM reproduces the demos.  Weakly conditioned or
    unconditioned ProMPs, and time-input GMR, land near the average of the two modes.
    """
    train, _, tests, _ = bimodal
    means = synthetic.bimodal_mode_means(train.t)
    mode_average = np.abs(means - means.mean(axis=0)).mean()        # 0.521
    promp8 = _mad(ProMP(8).fit(train), train, tests)        # measured 0.168
    weak = _mad(ProMP(30, obs_var=1.0).fit(train), train, tests)  # measured 0.420
    promp = ProMP(30).fit(train)
    prior = protocols.evaluate_via_point_tests(
        lambda ot, oy, qt: promp.predict(ot[:0], oy[:0], qt), train, tests)["mad"].mean()
    # measured 0.524: the unconditioned mean is the average of the modes
    traj = _mad(TrajectoryGMM(2).fit(train), train, tests)          # measured 9.1e-6
    time_gmr = _mad(TimeGMR(12).fit(train), train, tests)           # measured 0.477
    promp30 = _mad(promp, train, tests)                             # measured 0.0138
    assert 0.005 < promp30 < 0.03
    assert 0.12 < promp8 < 0.22
    assert traj < 1e-3 and traj < promp30 / 10
    assert 0.35 < weak < 0.5
    assert prior == pytest.approx(mode_average, abs=0.01)
    assert 0.8 * mode_average < time_gmr < 1.1 * mode_average


def test_sizes_are_chosen_on_validation_tests(bimodal):
    train, val, _, val_tests = bimodal
    sweep = sweep_basis_counts(train, val, val_tests, (8, 15, 30), tie_rtol=0.01)
    assert sweep.best == 30 and sweep.model.n_weights_per_dim == 30
    assert np.all(np.diff(sweep.score) < 0)       # measured 0.169, 0.049, 0.014
    assert set(PROMP_BASIS_COUNTS) <= set(range(8, 31))
    # Measured 2.6e-5, 9.0e-6, 9.0e-6 (8 components a hair lower): the tie goes to 2.
    gmm = select_gmm_components(train, val, val_tests, counts=(1, 2, 8))
    assert gmm.best == 2 and gmm.score[1] < gmm.score[0] < 1e-3
    assert isinstance(gmm.model, TrajectoryGMM) and gmm.model.n_components == 2
    strict = select_gmm_components(train, val, val_tests, counts=(1, 2, 8), tie_rtol=0.0)
    assert strict.best == strict.candidates[np.argmin(strict.score)]
    small = synthetic.bimodal_sinusoids(8, 40, rng=np.random.default_rng(5))
    s_train, s_val = small.split(0.25, seed=0)
    s_tests = protocols.via_point_tests(s_val, synthetic.bimodal_mode_means(s_val.t), 10,
                                        rng=np.random.default_rng(6))
    tg = select_gmm_components(s_train, s_val, s_tests, counts=(2, 6), model_class=TimeGMR)
    assert isinstance(tg.model, TimeGMR) and tg.model.n_components == tg.best == 6
    assert tg.score[1] < tg.score[0]                # measured 0.739, 0.715


# -- bad input -----------------------------------------------------------------------------------

@pytest.mark.parametrize("make", [lambda: ProMP(8), lambda: TrajectoryGMM(2),
                                  lambda: TimeGMR(3)])
def test_bad_input_is_rejected(make):
    demos = _one_mode(10, 30, d_y=2)
    t2, y2 = demos.t[[3, 29]], demos.Y[0, [3, 29]]
    with pytest.raises(RuntimeError, match="fit"):
        make().predict(t2, y2, demos.t)
    with pytest.raises(TypeError, match="Demonstrations"):
        make().fit(demos.Y)
    model = make().fit(demos)
    with pytest.raises(ValueError, match="obs_y"):
        model.predict(t2, y2[:, :1], demos.t)
    with pytest.raises(ValueError, match="obs_y"):
        model.predict(t2, y2[:1], demos.t)
    with pytest.raises(ValueError, match="NaN"):
        model.predict(t2, np.where(np.eye(2, dtype=bool), np.nan, y2), demos.t)
    with pytest.raises(ValueError, match=r"obs_t must lie in \[0, 1\]"):
        model.predict(t2 * 30, y2, demos.t)
    with pytest.raises(ValueError, match=r"query_t must lie in \[0, 1\]"):
        model.predict(t2, y2, np.array([0.5, 1.5]))
    with pytest.raises(ValueError, match="query_t must have 1 dimensions"):
        model.predict(t2, y2, demos.t[:, None])
    with pytest.raises(TypeError, match="obs_t"):
        model.predict(["a", "b"], y2, demos.t)


def test_bad_settings_are_rejected(bimodal):
    with pytest.raises(ValueError, match="n_weights_per_dim"):
        ProMP(1)
    with pytest.raises(ValueError, match="obs_var"):
        ProMP(8, obs_var="noise")
    with pytest.raises(ValueError, match="obs_var"):
        ProMP(8, obs_var=-1.0)
    with pytest.raises(ValueError, match="explained_variance"):
        TrajectoryGMM(2, explained_variance=1.5)
    with pytest.raises(ValueError, match="init_params"):
        TimeGMR(3, init_params="kmeans")
    with pytest.raises(TypeError, match="random_state"):
        TrajectoryGMM(2, random_state=True)
    with pytest.raises(ValueError, match="n_components"):
        TrajectoryGMM(0)
    with pytest.raises(ValueError, match="n_components=12"):
        TrajectoryGMM(12).fit(_one_mode(10, 20))
    train, val, tests, val_tests = bimodal
    with pytest.raises(TypeError, match="val_tests"):
        sweep_basis_counts(train, val, [], counts=(8,))
    with pytest.raises(ValueError, match="validation set"):
        sweep_basis_counts(train, val, tests, counts=(8,))   # drawn from the 128 training demos
    with pytest.raises(ValueError, match="counts"):
        sweep_basis_counts(train, val, val_tests, counts=())
    with pytest.raises(TypeError, match="model_class"):
        select_gmm_components(train, val, val_tests, model_class=ProMP)
    with pytest.raises(ValueError, match="counts"):
        select_gmm_components(train, val, val_tests, counts=[0])


# -- one ProMP for both tables ---------------------------------------------------------------------

#: Recorded with the two former classes (``ProMPBaseline`` of Table 4.1, ``ContextualProMP`` of
#: Table 5.1) and their two sweeps, before they became :class:`ProMP` and one sweep.
_PLAIN_SWEEP = (
    [0.1638419008796878, 0.04548881663719667, 0.011163398073202446])
_PLAIN_PRED = (
    [0.02871833640698171, 0.9707589918570032, 1.5792685894134202, 1.5225629374576455,
     0.878247727388469, -0.016032093856851337, -0.8972181678248409, -1.4970274397253416,
     -1.4841788213969807, -0.8184976984226531])
_PLAIN_UNCOND = (
    [0.567559277472212, 0.463839521216877, 0.21118079870067863, 0.7207522767654988,
     0.9109427291332043, -0.06669847203321672, -0.9476278773259008, -0.6466205639893131,
     -0.18425663959224994, -0.48414182543558654])
_CTX_SWEEP = (
    [0.2210026558082233, 0.007890259401956088, 0.0007583028453732395])
_CTX_PRED = (
    [0.04442492522475727, -0.24359896525407035, -0.6142921205007386, -0.8905043517997884,
     -0.9655359332445825, -0.8678008644515428, -0.6582779756971312, -0.3388232145592114,
     0.08354263981174131, 0.4832309800261911, 0.7564121816683755, 0.9129740261400039])


def test_one_promp_reproduces_the_two_former_classes():
    from lfdbook.data.periodic import periodic_tests, simple_periodic_set

    demos = synthetic.bimodal_sinusoids(40, 100, rng=np.random.default_rng(0))
    train, val = demos.split(0.2, seed=0)
    tests = protocols.via_point_tests(train, synthetic.bimodal_mode_means(train.t), 10,
                                      rng=np.random.default_rng(1))
    vt = protocols.via_point_tests(val, synthetic.bimodal_mode_means(val.t), 10,
                                   rng=np.random.default_rng(2))
    sweep = sweep_basis_counts(train, val, vt, (8, 15, 30), tie_rtol=0.01)
    assert sweep.best == 30
    np.testing.assert_allclose(sweep.score, _PLAIN_SWEEP, rtol=1e-12)
    plain = ProMP(12).fit(train)
    t0 = tests[0]
    np.testing.assert_allclose(plain.predict(t0.obs_t, t0.obs_y, train.t)[::10, 0], _PLAIN_PRED,
                               rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(plain.predict(t0.obs_t[:0], t0.obs_y[:0], train.t)[::10, 0],
                               _PLAIN_UNCOND, rtol=1e-12, atol=1e-14)

    periodic = simple_periodic_set(40, rng=np.random.default_rng(0))
    p_train, p_val = periodic.split(0.25, seed=0)
    p_tests = periodic_tests(p_val, 6, rng=np.random.default_rng(3))
    sweep = sweep_basis_counts(p_train, p_val, p_tests, (8, 14, 25))
    assert sweep.best == 25 and sweep.model.contextual
    np.testing.assert_allclose(sweep.score, _CTX_SWEEP, rtol=1e-12)
    ctx = ProMP(20, contextual=True).fit(p_train)
    obs = np.array([3, 50, 120])
    pred = ctx.predict(p_val.t[obs], p_val.Y[1][obs], p_val.t, p_val.context[1])
    np.testing.assert_allclose(pred[::20, 0][:12], _CTX_PRED, rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match="context"):
        plain.predict(t0.obs_t, t0.obs_y, train.t, [0.2])
    with pytest.raises(TypeError, match="contextual"):
        ProMP(8, contextual=1)
    # Both fits solve the same least squares: the weights agree to rounding.
    both = ProMP(20).fit(p_train)
    np.testing.assert_allclose(both.weights_, ctx.weights_, atol=1e-8)
