"""The GMM-GMR baselines of thesis Table 4.1 (Section 4.4.3).

Section 4.4.3 conditions every model on two via points (one where the modes come close, one at
the end) and scores the generated trajectory against the nearest training demonstration
(:func:`lfdbook.evaluation.protocols.evaluate_via_point_tests`).  The two models here and the
plain ProMP (:class:`lfdbook.baselines.promp.ProMP`) all have
``fit(demos) -> self`` and ``predict(obs_t, obs_y, query_t) -> (len(query_t), d_y)``, the mean
trajectory given the observed points, so they plug into that protocol.  None of them uses a
demonstration's context or labels.

Trajectory GMM (:class:`TrajectoryGMM`)
    The thesis author's GMM-GMR: a ``gmr.GMM`` over whole trajectories, each demonstration
    flattened to a ``T d_y`` vector ``x_n``, conditioned on the entries at the observed times.
    With about a hundred demonstrations and ``T d_y = 200`` entries, a full covariance per
    component is singular (its rank is at most the component's demonstration count minus one), so
    EM on the raw vectors is ill-posed.  Instead the vectors are reduced by PCA,
    ``x = m + V z + eps``, keeping the ``q`` leading directions that explain ``explained_variance``
    of the variance, and the GMM is fitted by EM to the scores ``z`` (``q`` small: the directions
    the demonstrations actually vary in).  ``eps`` is isotropic with the variance the PCA
    discards (probabilistic PCA's estimate, floored at ``min_noise_var``).  For a query, the
    observed entries are ``y_obs = m_S + L z + eps`` with ``L = B V`` (``B`` interpolates the
    training time grid at ``obs_t``; on-grid times pick rows), so each component defines a joint
    Gaussian over ``[z, y_obs]``; ``gmr.GMM.condition`` on ``y_obs`` reweights the components by
    how well they explain the observations and conditions each one.  The prediction is
    ``m + V E[z | y_obs]`` on the training grid, linearly interpolated to ``query_t``.  Working in
    ``[z, y_obs]`` instead of the lifted ``T d_y``-dimensional mixture gives the same mean at the
    unobserved entries at a cost that does not grow with ``T``.

Time-input GMR (:class:`TimeGMR`)
    Classic GMR: a ``gmr.GMM`` over the points ``(t, y)`` of all demonstrations, and the
    regression ``E[y | t] = sum_k h_k(t) (mu_y,k + Sigma_yt,k / sigma_tt,k (t - mu_t,k))`` with
    ``h_k(t) = P(k | t)``.  Such a model is a density over *points*, not trajectories, so it has
    no native way to condition on via points.  The conditioning used here updates the component
    priors with each observation's evidence, applied to a component in proportion to how much
    that component is responsible for the observation's time (a weighted likelihood):

    ``log pi'_k = log pi_k + sum_j h_k(t_j) [log p(y_j | t_j, k) - log p(y_j | t_j)]``.

    For a component that covers ``t_j`` alone (``h_k(t_j) = 1``) the factor is Bayes' ratio
    ``P(k | t_j, y_j) / P(k | t_j)``; for a component far from ``t_j`` (``h_k(t_j) -> 0``) it
    tends to one, so the observation leaves it alone.  See :class:`TimeGMR` for why this still
    averages modes.

:func:`select_gmm_components` chooses the component count on validation via-point tests
(demonstrations held out of training), never on the test set, as
:func:`lfdbook.baselines.promp.sweep_basis_counts` chooses ProMP's basis count.

On the bimodal set of :mod:`lfdbook.data.synthetic` (128 training demos, 50 tests) the
validation-chosen models score a mean MAD of 9e-6 (trajectory GMM, 2 components) and 0.47 (time
GMR, 16 components), against Table 4.1's 0.096 (GMM-GMR) and 0.014 for the plain ProMP of
:mod:`lfdbook.baselines.promp` (30 weights).  The set is two sinusoids plus one constant offset
per demonstration, a two-parameter family that even a single Gaussian spans, and the two via
points pin both parameters; the time-input GMR, a density over points, still averages modes.
"""

from __future__ import annotations

import numpy as np
from gmr import GMM
from gmr.gmm import kmeansplusplus_initialization
from scipy.special import logsumexp

from lfdbook.baselines.base import (
    SizeSweep,
    ViaPointModel,
    check_demos,
    sweep_sizes,
)
from lfdbook.baselines.promp import validation_score
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.validation import check_fraction, check_positive_float, check_positive_int

__all__ = ["TIME_GMR_COUNTS", "TRAJECTORY_GMM_COUNTS", "TimeGMR", "TrajectoryGMM", "fit_gmm",
           "interpolation_matrix", "mean_pairwise_distance", "select_gmm_components"]

#: Candidate component counts of :class:`TrajectoryGMM`: from one Gaussian (a ProMP-like model
#: in trajectory space) to 12, for sets of about a hundred demonstrations and a few modes.  The
#: author's range was 6 to 20; beyond 12 components fewer than ten demonstrations feed each
#: covariance.
TRAJECTORY_GMM_COUNTS = (1, 2, 3, 4, 6, 8, 12)

#: Candidate component counts of :class:`TimeGMR`: a GMM over (t, y) points needs several
#: components per mode to follow a sinusoid, so the range starts higher.
TIME_GMR_COUNTS = (4, 6, 8, 12, 16, 20)

_INIT_PARAMS = ("kmeans++", "random")


# -- shared pieces ----------------------------------------------------------------------------

def interpolation_matrix(grid, t) -> np.ndarray:
    """Rows that linearly interpolate values on the increasing ``grid`` at times ``t``.

    Times outside the grid take the nearest end value (as ``numpy.interp``).

    Returns
    -------
    numpy.ndarray
        ``(len(t), len(grid))``; each row has at most two non-zero weights summing to one.
    """
    grid = np.asarray(grid, float)
    t = np.asarray(t, float).reshape(-1)
    left = np.clip(np.searchsorted(grid, t, side="right") - 1, 0, len(grid) - 2)
    frac = np.clip((t - grid[left]) / (grid[left + 1] - grid[left]), 0.0, 1.0)
    rows = np.arange(len(t))
    out = np.zeros((len(t), len(grid)))
    out[rows, left] = 1.0 - frac
    out[rows, left + 1] += frac
    return out


def mean_pairwise_distance(x) -> np.ndarray:
    """Mean absolute difference over all pairs of rows, per column, in O(N log N).

    gmr's k-means++ start sets each component's variances to the square of this value divided
    by the number of components (``gmr.gmm.covariance_initialization``), but computes it with
    ``pdist`` over all ``N^2 / 2`` pairs, minutes for the ``n_demos * n_steps`` points of
    :class:`TimeGMR`.  For sorted values ``x_(1) <= ... <= x_(N)`` the pairwise sum is
    ``sum_i (2 i - N - 1) x_(i)``.
    """
    x = np.sort(np.asarray(x, float), axis=0)
    n = len(x)
    coef = 2.0 * np.arange(1, n + 1) - n - 1
    return coef @ x / (n * (n - 1) / 2)


def fit_gmm(points: np.ndarray, n_components: int, *, random_state: int, init_params: str,
            reg_covar: float) -> GMM:
    """EM of a ``gmr.GMM`` on ``points``, then ``reg_covar * I`` on every covariance.

    ``init_params="kmeans++"`` is gmr's k-means++ start (same means, same covariances) with the
    covariance scale from :func:`mean_pairwise_distance`; ``"random"`` is gmr's own.
    """
    gmm = GMM(n_components, random_state=random_state)
    if init_params == "kmeans++":
        gmm.means = kmeansplusplus_initialization(points, n_components, gmm.random_state)
        scale = (mean_pairwise_distance(points) / n_components) ** 2
        gmm.covariances = np.tile(np.diag(scale), (n_components, 1, 1))
    # A component that collapses onto too few points has a singular covariance; gmr then
    # squares huge Mahalanobis terms, which overflow to a zero density (what is meant).
    with np.errstate(over="ignore", under="ignore"):
        gmm.from_samples(points, init_params=init_params)
    gmm.covariances = gmm.covariances + reg_covar * np.eye(points.shape[1])
    if not all(np.all(np.isfinite(a)) for a in (gmm.priors, gmm.means, gmm.covariances)):
        raise RuntimeError(f"EM of the {n_components}-component GMM diverged (non-finite "
                           "parameters): use fewer components or a larger reg_covar")
    return gmm


def _check_init(value) -> str:
    if value not in _INIT_PARAMS:
        raise ValueError(f"init_params must be 'kmeans++' or 'random', got {value!r}")
    return value


# -- GMM over whole trajectories --------------------------------------------------------------

class TrajectoryGMM(ViaPointModel):
    """GMM-GMR over whole trajectory vectors (the thesis author's GMM-GMR of Table 4.1).

    See the module docstring for the PCA reduction and the conditioning (thesis Section 4.4.3).

    Parameters
    ----------
    n_components
        Components of the ``gmr.GMM`` (at most the number of demonstrations).
    explained_variance
        Fraction of the trajectory variance the PCA keeps, in (0, 1].
    max_latent_dims
        Upper bound on the PCA dimension ``q`` (default: the number of demonstrations minus one,
        the most a sample covariance can support).
    random_state
        Seed of the ``gmr.GMM`` (its EM start).
    init_params
        ``"kmeans++"`` (default) or ``"random"``: gmr's EM starts.
    reg_covar
        Added to the diagonal of every component covariance after EM.
    min_noise_var
        Floor of the isotropic residual variance ``eps`` (noise-free sets have none).
    """

    candidate_counts = TRAJECTORY_GMM_COUNTS

    def __init__(self, n_components: int = 2, *, explained_variance: float = 0.999,
                 max_latent_dims: int | None = None, random_state: int = 0,
                 init_params: str = "kmeans++", reg_covar: float = 1e-6,
                 min_noise_var: float = 1e-6):
        self.n_components = check_positive_int("n_components", n_components)
        self.explained_variance = check_fraction("explained_variance", explained_variance)
        self.max_latent_dims = (None if max_latent_dims is None
                                else check_positive_int("max_latent_dims", max_latent_dims))
        self.random_state = check_positive_int("random_state", random_state, minimum=0)
        self.init_params = _check_init(init_params)
        self.reg_covar = check_positive_float("reg_covar", reg_covar, allow_zero=True)
        self.min_noise_var = check_positive_float("min_noise_var", min_noise_var)

    def fit(self, demos: Demonstrations) -> TrajectoryGMM:
        """PCA of the flattened demonstrations, then EM on their scores."""
        demos = check_demos(demos)
        n = demos.n_demos
        if n < max(2, self.n_components):
            raise ValueError(f"demos has {n} demonstrations; TrajectoryGMM needs at least 2 and "
                             f"at least n_components={self.n_components}")
        x = demos.Y.reshape(n, -1)                            # entry index = step * d_y + dim
        self.mean_ = x.mean(axis=0)
        _, sv, vt = np.linalg.svd(x - self.mean_, full_matrices=False)
        eig = sv**2 / n
        total = eig.sum()
        cap = min(n - 1, x.shape[1]) if self.max_latent_dims is None else min(
            self.max_latent_dims, n - 1, x.shape[1])
        if total > 0:
            q = int(np.searchsorted(np.cumsum(eig) / total, self.explained_variance - 1e-12)) + 1
        else:
            q = 1
        q = max(1, min(q, cap))
        self.loadings_ = vt[:q].T                              # (T d_y, q)
        discarded = x.shape[1] - q
        self.noise_var_ = max(eig[q:].sum() / discarded if discarded else 0.0, self.min_noise_var)
        scores = (x - self.mean_) @ self.loadings_
        self.gmm_ = fit_gmm(scores, self.n_components, random_state=self.random_state,
                            init_params=self.init_params, reg_covar=self.reg_covar)
        self.scores_ = scores
        self.t_ = demos.t.copy()
        self.n_latent_ = q
        self.d_y_ = demos.d_y
        return self

    def latent_posterior(self, obs_t, obs_y) -> GMM:
        """The mixture over PCA scores ``z`` given the observed points (``gmr.GMM.condition``)."""
        self._check_fitted()
        obs_t, obs_y = self._check_obs(obs_t, obs_y)
        gmm = self.gmm_
        if len(obs_t) == 0:
            return gmm
        q, d = self.n_latent_, self.d_y_
        interp = interpolation_matrix(self.t_, obs_t)                          # (n, T)
        steps = len(self.t_)
        loading = np.einsum("jt,tdq->jdq", interp,
                            self.loadings_.reshape(steps, d, q)).reshape(-1, q)  # (n d, q)
        obs_mean = (interp @ self.mean_.reshape(steps, d)).ravel()              # (n d,)
        n_obs = loading.shape[0]
        s_lt = gmm.covariances @ loading.T                                       # (C, q, n d)
        joint_cov = np.empty((self.n_components, q + n_obs, q + n_obs))
        joint_cov[:, :q, :q] = gmm.covariances
        joint_cov[:, :q, q:] = s_lt
        joint_cov[:, q:, :q] = np.swapaxes(s_lt, 1, 2)
        joint_cov[:, q:, q:] = loading @ s_lt + self.noise_var_ * np.eye(n_obs)
        joint_mean = np.hstack([gmm.means, obs_mean + gmm.means @ loading.T])
        joint = GMM(self.n_components, priors=gmm.priors, means=joint_mean,
                    covariances=joint_cov, random_state=self.random_state)
        posterior = joint.condition(np.arange(q, q + n_obs), obs_y.ravel())
        if not np.all(np.isfinite(posterior.priors)):
            raise ValueError("obs_y is too far from every component for the conditioning to be "
                             "computed (non-finite component weights)")
        return posterior

    def predict(self, obs_t, obs_y, query_t) -> np.ndarray:
        """Conditional mean trajectory at ``query_t``, ``(m, d_y)``.

        See :meth:`lfdbook.baselines.promp.ProMP.predict` for the arguments.
        """
        self._check_fitted()
        query_t = self._check_query(query_t)
        posterior = self.latent_posterior(obs_t, obs_y)
        z = posterior.priors @ posterior.means
        traj = (self.mean_ + self.loadings_ @ z).reshape(len(self.t_), self.d_y_)
        return interpolation_matrix(self.t_, query_t) @ traj


# -- GMR with time as input -------------------------------------------------------------------

class TimeGMR(ViaPointModel):
    """Classic time-input GMR over ``(t, y)`` points, with component reweighting by via points.

    The formulas are in the module docstring (thesis Section 4.4.3, the GMM-GMR family).

    Why it still averages modes: the model is a density over single points, so an observation
    informs only the components responsible for its time; at every other time the regression is
    the ``h_k(t)``-weighted average of the components there, and where components of two modes
    overlap in time both contribute.  And a component that covers parts of two modes (near their
    crossings, or everywhere when the components are few) has a single linear-Gaussian
    ``y | t``, whose mean lies between the modes however the priors are reweighted.

    Parameters
    ----------
    n_components
        Components of the ``gmr.GMM`` over ``(t, y)``.
    random_state, init_params, reg_covar
        As in :class:`TrajectoryGMM`.
    """

    candidate_counts = TIME_GMR_COUNTS

    def __init__(self, n_components: int = 8, *, random_state: int = 0,
                 init_params: str = "kmeans++", reg_covar: float = 1e-6):
        self.n_components = check_positive_int("n_components", n_components)
        self.random_state = check_positive_int("random_state", random_state, minimum=0)
        self.init_params = _check_init(init_params)
        self.reg_covar = check_positive_float("reg_covar", reg_covar, allow_zero=True)

    def fit(self, demos: Demonstrations) -> TimeGMR:
        """EM on the ``n_demos * n_steps`` points ``(t, y)``."""
        demos = check_demos(demos)
        points = np.column_stack([np.tile(demos.t, demos.n_demos),
                                  demos.Y.reshape(-1, demos.d_y)])
        if len(points) < self.n_components:
            raise ValueError(f"demos has {len(points)} points, fewer than "
                             f"n_components={self.n_components}")
        self.gmm_ = fit_gmm(points, self.n_components, random_state=self.random_state,
                            init_params=self.init_params, reg_covar=self.reg_covar)
        self.d_y_ = demos.d_y
        return self

    def component_priors(self, obs_t, obs_y) -> np.ndarray:
        """The component priors ``pi'`` after the via-point update (``(n_components,)``)."""
        self._check_fitted()
        obs_t, obs_y = self._check_obs(obs_t, obs_y)
        gmm = self.gmm_
        log_prior = np.log(np.maximum(gmm.priors, np.finfo(float).tiny))
        if len(obs_t) == 0:
            return np.exp(log_prior - logsumexp(log_prior))
        mu_t, mu_y = gmm.means[:, 0], gmm.means[:, 1:]                       # (C,), (C, d)
        var_t = gmm.covariances[:, 0, 0]
        cov_yt = gmm.covariances[:, 1:, 0]                                   # (C, d)
        cov_yy = gmm.covariances[:, 1:, 1:]                                  # (C, d, d)
        dt = obs_t[:, None] - mu_t[None, :]                                  # (n, C)
        log_pt = -0.5 * (dt**2 / var_t + np.log(2 * np.pi * var_t))
        log_h = log_prior + log_pt
        log_h = log_h - logsumexp(log_h, axis=1, keepdims=True)             # log P(k | t_j)
        cond_mean = mu_y[None] + (cov_yt / var_t[:, None])[None] * dt[:, :, None]  # (n, C, d)
        cond_cov = cov_yy - np.einsum("ci,cj->cij", cov_yt, cov_yt) / var_t[:, None, None]
        chol = np.linalg.cholesky(cond_cov)                                  # (C, d, d)
        resid = obs_y[:, None, :] - cond_mean                                # (n, C, d)
        white = np.linalg.solve(chol[None], resid[..., None])[..., 0]
        log_det = 2 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
        log_py = -0.5 * ((white**2).sum(axis=-1) + log_det + self.d_y_ * np.log(2 * np.pi))
        log_py_mix = logsumexp(log_h + log_py, axis=1, keepdims=True)        # log p(y_j | t_j)
        log_post = log_prior + (np.exp(log_h) * (log_py - log_py_mix)).sum(axis=0)
        return np.exp(log_post - logsumexp(log_post))

    def predict(self, obs_t, obs_y, query_t) -> np.ndarray:
        """GMR mean at ``query_t`` with the via-point priors, ``(m, d_y)``.

        See :meth:`lfdbook.baselines.promp.ProMP.predict` for the arguments.
        """
        self._check_fitted()
        query_t = self._check_query(query_t)
        priors = self.component_priors(obs_t, obs_y)
        gmm = GMM(self.n_components, priors=priors, means=self.gmm_.means,
                  covariances=self.gmm_.covariances, random_state=self.random_state)
        return gmm.predict(np.array([0]), query_t[:, None])


# -- choosing the size on validation tests ----------------------------------------------------

def select_gmm_components(train: Demonstrations, val: Demonstrations, val_tests, counts=None,
                          *, model_class=TrajectoryGMM, tie_rtol: float = 0.01,
                          **model_kwargs) -> SizeSweep:
    """Choose the component count of a GMM baseline by the mean MAD on validation tests.

    ``model_class`` is :class:`TrajectoryGMM` (default) or :class:`TimeGMR`; ``counts`` defaults
    to its ``candidate_counts`` (:data:`TRAJECTORY_GMM_COUNTS`, :data:`TIME_GMR_COUNTS`).  See
    :func:`lfdbook.baselines.promp.sweep_basis_counts` for the protocol and ``tie_rtol``;
    ``model_kwargs`` go to ``model_class``.
    """
    if model_class not in (TrajectoryGMM, TimeGMR):
        raise TypeError(f"model_class must be TrajectoryGMM or TimeGMR, got {model_class!r}")
    if counts is None:
        counts = model_class.candidate_counts
    if isinstance(counts, str) or not hasattr(counts, "__iter__"):
        raise TypeError(f"counts must be a sequence of component counts, got {counts!r}")
    counts = np.array([check_positive_int(f"counts[{i}]", c) for i, c in enumerate(counts)], int)
    if counts.size == 0:
        raise ValueError("counts is empty")
    score = validation_score(val, val_tests, "mad")
    return sweep_sizes(lambda c: model_class(c, **model_kwargs), counts, train, score,
                       tie_rtol=tie_rtol)
