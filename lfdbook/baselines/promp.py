"""The contextual ProMP baseline of thesis Section 5.3 (Table 5.1).

Section 5.3 compares PEMP with ProMPs that receive the trajectory frequency as context through a
Gaussian mixture over ``[g, w]`` (the frequency context ``g`` and the ProMP weights ``w`` of
each demonstration), and reports the best of 30 basis counts between 5 and 50.

:class:`ContextualProMP` does this in three steps.

1. Fit.  Each training demonstration gets its ProMP weights by the (ridge) least-squares fit of
   ``movement_primitives.promp.ProMP.weights`` over all its time steps (no subsampling: the fit
   is one ``n_weights x n_weights`` solve per demonstration).  A ``gmr.GMM`` with
   ``n_components`` components is fitted by EM (``GMM.from_samples``) to the rows ``[g, w]``.
   EM starts from the partition of the demonstrations by their context value (see
   ``init_params``): a random start rarely gives one component per frequency, because the
   weights of every frequency are centred on zero (the random phase averages them out) and the
   clusters differ only in their covariance.  Each component covariance then gets
   ``reg_covar * I`` added: a component that holds a single frequency has zero variance in
   ``g``, and without the floor gmr's conditioning would divide by that zero.
2. Context.  ``GMM.condition`` on ``g`` gives a mixture over the weights; by default its
   mixture moments (``to_mvn``: the overall mean and covariance, including the spread between
   the components) are the weight prior, as in the thesis author's code; ``weight_prior=
   "component"`` takes the most probable component instead.  When the components separate the
   frequencies, the two coincide.
3. Observations.  The ProMP with that weight distribution is conditioned on every observed
   point, each with observation noise variance ``obs_var`` (Paraschos et al. 2013, Eqs. 5-6).
   The thesis author's test threw away the ProMP that ``condition_position`` returns, so their
   ProMP never saw the observations; here the conditioning is done and used.  For speed
   :meth:`ContextualProMP.predict` does it in closed form for all points at once,
   ``mu' = mu + S H^T (H S H^T + R)^(-1) (y - H mu)``, which equals the sequence of
   ``condition_position`` calls (:meth:`ContextualProMP.conditioned_promp`, the slow reference
   that the tests compare with).  By default ``obs_var`` is the mean squared residual of the
   per-demonstration weight fits (noise plus what the basis cannot represent), per output
   dimension, so that conditioning does not force the mean through noise it cannot follow.

:func:`select_basis_count` picks the basis count on validation tests; :func:`oracle_best_on`
reports the count that is best *on the test set itself*, the thesis' "best-performing ProMP"
protocol, which is optimistic and labelled as an oracle.
"""

from __future__ import annotations

import numbers
from typing import NamedTuple

import numpy as np
from gmr import GMM
from movement_primitives.promp import ProMP

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.data.periodic import PeriodicTests, score_periodic_tests
from lfdbook.validation import check_positive_float, check_positive_int

__all__ = [
    "DEFAULT_COUNTS", "BasisSweep", "ContextualProMP", "check_obs_var", "condition_weight_gaussian",
    "oracle_best_on", "rbf_basis", "select_basis_count", "sweep_basis_counts",
]

#: The 30 basis counts of thesis Section 5.3: ``np.linspace(5, 50, 30).round()``.
DEFAULT_COUNTS = tuple(int(k) for k in np.linspace(5, 50, 30).round())

#: Widths of movement_primitives' radial basis functions (its default ``overlap``).
_OVERLAP = 0.7

_MIN_OBS_VAR = 1e-6


def rbf_basis(n_weights: int, t) -> np.ndarray:
    """The normalised radial basis of ``movement_primitives.promp.ProMP`` at times ``t``.

    ``n_weights`` Gaussians with centres evenly spaced over [0, 1] and variance
    ``h = -1 / (8 n_weights^2 ln 0.7)``, normalised to sum to one at every time.  Unlike
    ``ProMP``'s sequence version, ``t`` is used as given (not rescaled by its maximum), as in
    ``ProMP.condition_position`` with ``t_max = 1``.

    Returns
    -------
    numpy.ndarray
        ``(len(t), n_weights)``.
    """
    n_weights = check_positive_int("n_weights", n_weights)
    t = np.asarray(t, float).reshape(-1)
    centres = np.linspace(0.0, 1.0, n_weights)
    h = -1.0 / (8.0 * n_weights**2 * np.log(_OVERLAP))
    act = np.exp(-((t[:, None] - centres[None, :]) ** 2) / (2.0 * h))
    return act / act.sum(axis=1, keepdims=True)


def _check_count(name: str, value) -> int:
    """A basis count: an integer, or a float with an integer value (``linspace(...).round()``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if not float(value).is_integer():
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    return check_positive_int(name, int(value), minimum=2)


def check_obs_var(obs_var) -> float | str:
    """An observation-noise setting: ``"residual"`` or a positive number."""
    if isinstance(obs_var, str):
        if obs_var != "residual":
            raise ValueError(f"obs_var must be 'residual' or a positive number, got "
                             f"{obs_var!r}")
        return obs_var
    return check_positive_float("obs_var", obs_var)


def condition_weight_gaussian(mean, cov, n_weights_per_dim: int, obs_t, obs_y,
                              obs_var) -> tuple[np.ndarray, np.ndarray]:
    """Condition a ProMP weight Gaussian on all observed points at once (Paraschos et al. 2013).

    Parameters
    ----------
    mean, cov
        Weight mean ``(d_y K,)`` and covariance ``(d_y K, d_y K)``, output dimensions outer (the
        layout of ``movement_primitives.promp.ProMP``).
    n_weights_per_dim
        ``K``.
    obs_t, obs_y
        Observed times ``(n,)`` in [0, 1] and values ``(n, d_y)``.
    obs_var
        Observation noise variance per output dimension ``(d_y,)``.

    Returns
    -------
    tuple of numpy.ndarray
        The conditioned mean and covariance (unchanged when ``n = 0``).
    """
    mean = np.asarray(mean, float)
    cov = np.asarray(cov, float)
    obs_t = np.asarray(obs_t, float).reshape(-1)
    if len(obs_t) == 0:
        return mean, cov
    obs_y = np.asarray(obs_y, float).reshape(len(obs_t), -1)
    d_y = obs_y.shape[1]
    h = np.kron(np.eye(d_y), rbf_basis(n_weights_per_dim, obs_t))      # (d n, d K)
    noise = np.repeat(np.asarray(obs_var, float).reshape(d_y), len(obs_t))  # dims outer
    s_ht = cov @ h.T
    gram = h @ s_ht + np.diag(noise)
    gain = np.linalg.solve(gram, s_ht.T).T                                # S H^T G^-1
    new_mean = mean + gain @ (obs_y.T.ravel() - h @ mean)
    new_cov = cov - gain @ s_ht.T
    return new_mean, 0.5 * (new_cov + new_cov.T)


class ContextualProMP:
    """ProMP weights, a GMM over ``[g, w]``, conditioning on ``g`` and on observations.

    Parameters
    ----------
    n_weights_per_dim
        Basis functions per output dimension.
    n_components
        Components of the GMM over ``[g, w]`` (5 in the thesis: one per frequency).
    random_state
        Seed of the ``gmr.GMM`` (used by the ``"random"`` and ``"kmeans++"`` starts).
    init_params
        Start of EM.  ``"context"`` (default): the sorted distinct context values are cut into
        ``n_components`` contiguous groups (one value per group when there are exactly
        ``n_components`` values, the case here) and each component starts as the mean and
        covariance of its group's rows; if there are fewer distinct values than components,
        the demonstrations sorted by context are cut into equal-sized groups.  ``"random"`` or
        ``"kmeans++"``: gmr's own starts.
    weight_prior
        ``"moments"`` (default) or ``"component"``, see the module docstring (step 2).
    obs_var
        Observation noise variance for the conditioning on observed points: ``"residual"``
        (default, see the module docstring) or a positive number.
    reg_covar
        Added to the diagonal of every GMM component covariance after EM.
    weights_ridge
        The ``lmbda`` of ``ProMP.weights``.
    """

    def __init__(self, n_weights_per_dim: int, n_components: int = 5, random_state: int = 0, *,
                 init_params: str = "context", weight_prior: str = "moments",
                 obs_var: float | str = "residual", reg_covar: float = 1e-6,
                 weights_ridge: float = 1e-12):
        self.n_weights_per_dim = _check_count("n_weights_per_dim", n_weights_per_dim)
        self.n_components = check_positive_int("n_components", n_components)
        if isinstance(random_state, bool) or not isinstance(random_state, numbers.Integral):
            raise TypeError(f"random_state must be an integer, got {random_state!r}")
        self.random_state = int(random_state)
        if init_params not in ("context", "random", "kmeans++"):
            raise ValueError("init_params must be 'context', 'random' or 'kmeans++', got "
                             f"{init_params!r}")
        self.init_params = init_params
        if weight_prior not in ("moments", "component"):
            raise ValueError(f"weight_prior must be 'moments' or 'component', got "
                             f"{weight_prior!r}")
        self.weight_prior = weight_prior
        self.obs_var = check_obs_var(obs_var)
        self.reg_covar = check_positive_float("reg_covar", reg_covar, allow_zero=True)
        self.weights_ridge = check_positive_float("weights_ridge", weights_ridge,
                                                  allow_zero=True)
        self.gmm_: GMM | None = None

    # -- fitting ---------------------------------------------------------------------------
    def fit(self, demos: Demonstrations) -> ContextualProMP:
        """Fit the per-demonstration weights and the GMM over ``[g, w]`` (thesis Section 5.3).

        ``demos`` must carry a constant context per demonstration, ``(n_demos, d_gamma)``.
        """
        if not isinstance(demos, Demonstrations):
            raise TypeError(f"demos must be a Demonstrations, got {type(demos).__name__}")
        if demos.context is None or demos.context.ndim != 2:
            raise ValueError("demos must have a constant context per demonstration, shape "
                             "(n_demos, d_gamma), to condition the GMM on")
        if not np.isclose(demos.t[-1], 1.0):
            # ProMP.weights rescales times by their maximum; predict() does not.
            raise ValueError(f"demos.t must end at 1 (normalised time), got {demos.t[-1]:.4g}")
        if demos.n_demos < self.n_components:
            raise ValueError(f"demos has {demos.n_demos} demonstrations, fewer than "
                             f"n_components={self.n_components}")
        k, d_y = self.n_weights_per_dim, demos.d_y
        promp = ProMP(n_dims=d_y, n_weights_per_dim=k)
        # ProMP.weights rescales its time argument in place; give it a copy each time.
        weights = np.stack([promp.weights(demos.t.copy(), y, lmbda=self.weights_ridge)
                            for y in demos.Y])
        phi = rbf_basis(k, demos.t)
        fitted = np.einsum("tk,ndk->ntd", phi, weights.reshape(demos.n_demos, d_y, k))
        self.residual_var_ = np.maximum(((demos.Y - fitted) ** 2).mean(axis=(0, 1)),
                                        _MIN_OBS_VAR)
        self.d_y_, self.d_gamma_ = d_y, demos.d_gamma
        X = np.hstack([demos.context, weights])
        gmm = self._initial_gmm(X, demos.context)
        gmm.from_samples(X, init_params="random" if self.init_params == "context"
                         else self.init_params)
        gmm.covariances = gmm.covariances + self.reg_covar * np.eye(X.shape[1])
        self.gmm_ = gmm
        self.weights_ = weights
        self._prior_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        return self

    def _initial_gmm(self, X: np.ndarray, context: np.ndarray) -> GMM:
        if self.init_params != "context":
            return GMM(self.n_components, random_state=self.random_state)
        # Group by distinct context rows, ordered lexicographically.
        values, inverse = np.unique(context, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        if len(values) >= self.n_components:
            value_groups = np.array_split(np.arange(len(values)), self.n_components)
            groups = [np.flatnonzero(np.isin(inverse, g)) for g in value_groups]
        else:
            order = np.lexsort(context.T[::-1])
            groups = np.array_split(order, self.n_components)
        means = np.stack([X[g].mean(axis=0) for g in groups])
        covs = np.stack([np.atleast_2d(np.cov(X[g].T, bias=True)) if len(g) > 1
                         else np.zeros((X.shape[1], X.shape[1])) for g in groups])
        covs = covs + self.reg_covar * np.eye(X.shape[1])
        priors = np.array([len(g) for g in groups], float) / len(X)
        return GMM(self.n_components, priors=priors, means=means, covariances=covs,
                   random_state=self.random_state)

    def _check_fitted(self):
        if self.gmm_ is None:
            raise RuntimeError("call fit(demos) before predicting")

    # -- the weight prior given the context ------------------------------------------------
    def weight_distribution(self, context) -> tuple[np.ndarray, np.ndarray]:
        """Mean ``(d_y K,)`` and covariance ``(d_y K, d_y K)`` of the weights given ``g``."""
        self._check_fitted()
        g = np.asarray(context, float).reshape(-1)
        if g.shape != (self.d_gamma_,) or not np.all(np.isfinite(g)):
            raise ValueError(f"context must be {self.d_gamma_} finite numbers, got "
                             f"{np.shape(context)}")
        key = g.tobytes()
        if key not in self._prior_cache:
            cond = self.gmm_.condition(np.arange(self.d_gamma_), g)
            if self.weight_prior == "moments":
                mvn = cond.to_mvn()
                mean, cov = mvn.mean, mvn.covariance
            else:
                best = int(np.argmax(cond.priors))
                mean, cov = cond.means[best], cond.covariances[best]
            self._prior_cache[key] = (mean, 0.5 * (cov + cov.T))
        return self._prior_cache[key]

    def _obs_var(self) -> np.ndarray:
        if self.obs_var == "residual":
            return self.residual_var_
        return np.full(self.d_y_, self.obs_var)

    def promp(self, context) -> ProMP:
        """A ``movement_primitives`` ProMP with the weight distribution given ``context``."""
        mean, cov = self.weight_distribution(context)
        return ProMP(self.d_y_, self.n_weights_per_dim).from_weight_distribution(mean, cov)

    # -- conditioning on observations ------------------------------------------------------
    def _check_obs(self, obs_t, obs_y, query_t):
        obs_t = np.asarray(obs_t, float)
        obs_y = np.asarray(obs_y, float)
        query_t = np.asarray(query_t, float)
        if obs_t.ndim != 1:
            raise ValueError(f"obs_t must be one-dimensional, got shape {obs_t.shape}")
        if query_t.ndim != 1:
            raise ValueError(f"query_t must be one-dimensional, got shape {query_t.shape}")
        if obs_y.ndim == 1 and self.d_y_ == 1:
            obs_y = obs_y[:, None]
        if obs_y.shape != (len(obs_t), self.d_y_):
            raise ValueError(f"obs_y must have shape ({len(obs_t)}, {self.d_y_}), got "
                             f"{obs_y.shape}")
        for name, a in (("obs_t", obs_t), ("obs_y", obs_y), ("query_t", query_t)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} contains NaN or infinite values")
        for name, a in (("obs_t", obs_t), ("query_t", query_t)):
            if a.size and (a.min() < 0 or a.max() > 1):
                raise ValueError(f"{name} must lie in [0, 1] (normalised time)")
        return obs_t, obs_y, query_t

    def predict(self, obs_t, obs_y, query_t, context) -> np.ndarray:
        """Mean trajectory at ``query_t`` given ``g = context`` and the observed points.

        Parameters
        ----------
        obs_t, obs_y
            Observed times ``(n,)`` in [0, 1] and values ``(n, d_y)``; ``n = 0`` gives the
            mean trajectory of the context-conditioned ProMP.
        query_t
            Times ``(m,)`` in [0, 1].
        context
            The frequency context ``(d_gamma,)``.

        Returns
        -------
        numpy.ndarray
            ``(m, d_y)``.
        """
        self._check_fitted()
        obs_t, obs_y, query_t = self._check_obs(obs_t, obs_y, query_t)
        mean, cov = self.weight_distribution(context)
        k, d = self.n_weights_per_dim, self.d_y_
        mean, _ = condition_weight_gaussian(mean, cov, k, obs_t, obs_y, self._obs_var())
        return rbf_basis(k, query_t) @ mean.reshape(d, k).T

    def conditioned_promp(self, obs_t, obs_y, context) -> ProMP:
        """The slow reference: ``ProMP.condition_position`` point by point, keeping each result.

        Equals :meth:`predict` (its ``mean_trajectory`` on times that end at 1); used to check
        the closed form.
        """
        self._check_fitted()
        obs_t, obs_y, _ = self._check_obs(obs_t, obs_y, np.zeros(0))
        promp = self.promp(context)
        y_cov = np.diag(self._obs_var())
        for t, y in zip(obs_t, obs_y, strict=True):
            promp = promp.condition_position(y, y_cov=y_cov, t=t, t_max=1.0)
        return promp


# -- choosing the basis count -----------------------------------------------------------------

class BasisSweep(NamedTuple):
    """The chosen basis count and the mean test MSE of every candidate count."""

    count: int
    counts: np.ndarray
    mse: np.ndarray


def _check_counts(counts) -> np.ndarray:
    if isinstance(counts, str) or not hasattr(counts, "__iter__"):
        raise TypeError(f"counts must be a sequence of basis counts, got {counts!r}")
    out = np.array([_check_count(f"counts[{i}]", c) for i, c in enumerate(counts)], int)
    if out.size == 0:
        raise ValueError("counts is empty")
    return out


def sweep_basis_counts(train: Demonstrations, demos: Demonstrations, tests: PeriodicTests,
                       counts=DEFAULT_COUNTS, *, metric: str = "full",
                       **model_kwargs) -> BasisSweep:
    """Fit one :class:`ContextualProMP` per count on ``train`` and score it on ``tests``.

    ``metric`` is ``"full"`` (whole-trajectory MSE, the Table 5.1 number) or ``"unobserved"``;
    the mean over the tests is reported per count, and ``count`` is the first count with the
    smallest mean.  ``model_kwargs`` go to :class:`ContextualProMP`.
    """
    if metric not in ("full", "unobserved"):
        raise ValueError(f"metric must be 'full' or 'unobserved', got {metric!r}")
    counts = _check_counts(counts)
    mse = np.empty(len(counts))
    for j, k in enumerate(counts):
        model = ContextualProMP(int(k), **model_kwargs).fit(train)
        scores = score_periodic_tests(model.predict, demos, tests)
        mse[j] = getattr(scores, metric).mean()
    return BasisSweep(int(counts[int(np.argmin(mse))]), counts, mse)


def select_basis_count(train: Demonstrations, val: Demonstrations, val_tests: PeriodicTests,
                       counts=DEFAULT_COUNTS, *, metric: str = "full",
                       **model_kwargs) -> BasisSweep:
    """Choose the basis count on *validation* tests (the honest protocol).

    Fit on ``train``, score on ``val_tests`` drawn from ``val`` (demonstrations held out of
    ``train`` but not the test set); then refit the chosen count on all training data and
    report its test error.  See :func:`sweep_basis_counts` for the arguments.
    """
    return sweep_basis_counts(train, val, val_tests, counts, metric=metric, **model_kwargs)


def oracle_best_on(train: Demonstrations, test: Demonstrations, tests: PeriodicTests,
                   counts=DEFAULT_COUNTS, *, metric: str = "full",
                   **model_kwargs) -> BasisSweep:
    """ORACLE: the basis count that is best on the *test* set itself.

    This is the thesis' protocol ("we present the results of the best-performing ProMP" of
    30, Section 5.3): the count is chosen by looking at the test error, so the reported error
    is optimistic.  Use it only to reproduce that number next to the validation-selected one.
    """
    return sweep_basis_counts(train, test, tests, counts, metric=metric, **model_kwargs)
