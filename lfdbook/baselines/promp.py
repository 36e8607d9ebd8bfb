"""ProMP, plain (thesis Table 4.1) and contextual (thesis Section 5.3, Table 5.1).

:class:`ProMP` fits each demonstration ``y_n(t)`` by the weights of movement_primitives' ProMP
basis ``Phi`` (normalised radial basis functions, :func:`rbf_basis`):
``w_n = (Phi^T Phi + lambda I)^+ Phi^T y_n`` per output dimension, exactly what
``movement_primitives.promp.ProMP.weights`` computes.  What it puts over the weights depends on
``contextual``.

Plain (``contextual=False``, Section 4.4.3)
    The weights get the maximum-likelihood Gaussian ``N(mu_w, Sigma_w)`` (sample mean and
    covariance, plus ``reg_covar * I``).  The weights of all demonstrations come from one
    product with the projection ``(Phi^T Phi + lambda I)^+ Phi^T``.  No context or label of a
    demonstration is used.

Contextual (``contextual=True``, Section 5.3)
    The ProMP receives the trajectory frequency as context through a Gaussian mixture over
    ``[g, w]`` (the frequency context ``g`` and the ProMP weights ``w`` of each demonstration).

    1. Fit.  Each demonstration's weights come from ``ProMP.weights`` over all its time steps
       (no subsampling: one solve per demonstration).  A ``gmr.GMM`` with ``n_components``
       components is fitted by EM (``GMM.from_samples``) to the rows ``[g, w]``.  EM starts
       from the partition of the demonstrations by their context value (see ``init_params``):
       a random start rarely gives one component per frequency, because the weights of every
       frequency are centred on zero (the random phase averages them out) and the clusters
       differ only in their covariance.  Each component covariance then gets
       ``reg_covar * I`` added: a component that holds a single frequency has zero variance in
       ``g``, and without the floor gmr's conditioning would divide by that zero.
    2. Context.  ``GMM.condition`` on ``g`` gives a mixture over the weights; by default its
       mixture moments (``to_mvn``: the overall mean and covariance, including the spread
       between the components) are the weight prior, as in the thesis author's code;
       ``weight_prior="component"`` takes the most probable component instead.  When the
       components separate the frequencies, the two coincide.

    The thesis author's test threw away the ProMP that ``condition_position`` returns, so their
    ProMP never saw the observations; here the conditioning is done and used.

Observations (both)
    Observing ``y_j`` at ``t_j`` with noise variance ``obs_var`` is a linear-Gaussian
    observation ``y = H w + eps`` with ``H`` the basis rows at the observed times, so
    conditioning the weight Gaussian on *all* observed points at once is (Paraschos et al.
    2013, Eqs. 5-6)

    ``mu' = mu + Sigma H^T (H Sigma H^T + R)^(-1) (y - H mu)``,
    ``Sigma' = Sigma - Sigma H^T (H Sigma H^T + R)^(-1) H Sigma``

    (:func:`condition_weight_gaussian`), which equals a chain of ``ProMP.condition_position``
    calls (:meth:`ProMP.conditioned_promp`, the slow reference the tests compare with).  The
    prediction is ``Phi(query_t) mu'``.  By default ``obs_var`` is the mean squared residual of
    the per-demonstration weight fits (noise plus what the basis cannot represent), per output
    dimension, so that conditioning does not force the mean through detail it cannot follow.

:func:`sweep_basis_counts` chooses the basis count on validation tests: via-point tests
(:func:`lfdbook.evaluation.protocols.via_point_tests`, Table 4.1) or periodic tests
(:func:`lfdbook.data.periodic.periodic_tests`, Table 5.1).  :func:`oracle_best_on` reports the
count that is best *on the test set itself*, the thesis' "best-performing ProMP" protocol of
Section 5.3, which is optimistic and labelled as an oracle.

On the bimodal set of :mod:`lfdbook.data.synthetic` (128 training demos, 50 tests) the
validation-chosen plain ProMP (30 weights) scores a mean MAD of 0.014, against Table 4.1's 0.312.
The set is two sinusoids plus one constant offset per demonstration, a two-parameter family that
a single Gaussian spans, and the two via points (the end one separates the modes by 1) pin both
parameters: conditioned properly, the ProMP does not average the modes there.  An unconditioned
ProMP does (its mean scores 0.52, the distance from the average of the modes).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np
from gmr import GMM
from movement_primitives import promp as mp_promp

from lfdbook.baselines.base import (
    SizeSweep,
    ViaPointModel,
    check_demos,
    sweep_sizes,
)
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.data.periodic import PeriodicTests, score_periodic_tests
from lfdbook.evaluation.protocols import ViaPointTest, evaluate_via_point_tests
from lfdbook.validation import check_positive_float, check_positive_int

__all__ = ["DEFAULT_COUNTS", "PROMP_BASIS_COUNTS", "ProMP", "check_basis_count",
           "check_basis_counts", "check_obs_var", "condition_weight_gaussian", "oracle_best_on",
           "rbf_basis", "sweep_basis_counts", "validation_score"]

#: The 30 basis counts of thesis Section 5.3: ``np.linspace(5, 50, 30).round()``.
DEFAULT_COUNTS = tuple(int(k) for k in np.linspace(5, 50, 30).round())

#: Candidate basis counts per dimension of Table 4.1: the thesis author's range (8 to 30) in
#: roughly geometric steps, dense where smooth few-cycle trajectories need it.
PROMP_BASIS_COUNTS = (8, 10, 12, 15, 20, 25, 30)

#: Widths of movement_primitives' radial basis functions (its default ``overlap``).
_OVERLAP = 0.7

_MIN_OBS_VAR = 1e-6

#: ``reg_covar`` when none is given: for the single Gaussian of the plain ProMP, and for every
#: GMM component of the contextual one (where it floors a zero variance of the context).
_REG_COVAR = {False: 1e-8, True: 1e-6}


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


def check_basis_count(name: str, value) -> int:
    """A basis count: an integer >= 2, or a float with such a value (``linspace(...).round()``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if not float(value).is_integer():
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    return check_positive_int(name, int(value), minimum=2)


def check_basis_counts(counts) -> np.ndarray:
    """A non-empty sequence of basis counts, as an integer array."""
    if isinstance(counts, str) or not hasattr(counts, "__iter__"):
        raise TypeError(f"counts must be a sequence of basis counts, got {counts!r}")
    out = np.array([check_basis_count(f"counts[{i}]", c) for i, c in enumerate(counts)], int)
    if out.size == 0:
        raise ValueError("counts is empty")
    return out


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


class ProMP(ViaPointModel):
    """ProMP weights with one Gaussian over them, or (contextual) a GMM over ``[g, w]``.

    See the module docstring for the formulas (plain: thesis Section 4.4.3, Table 4.1
    "ProMP"; contextual: Section 5.3, Table 5.1).

    Parameters
    ----------
    n_weights_per_dim
        Basis functions per output dimension (``K``).
    contextual
        ``False`` (default): one Gaussian over the weights, ``predict`` takes no context.
        ``True``: a GMM over ``[g, w]`` conditioned on the context ``g`` that ``fit`` finds in
        ``demos.context`` and ``predict`` takes as its fourth argument.
    n_components
        Contextual only: components of the GMM over ``[g, w]`` (5 in the thesis: one per
        frequency).
    random_state
        Contextual only: seed of the ``gmr.GMM`` (used by the ``"random"`` and ``"kmeans++"``
        starts).
    init_params
        Contextual only: start of EM.  ``"context"`` (default): the sorted distinct context
        values are cut into ``n_components`` contiguous groups (one value per group when there
        are exactly ``n_components`` values, the case here) and each component starts as the
        mean and covariance of its group's rows; if there are fewer distinct values than
        components, the demonstrations sorted by context are cut into equal-sized groups.
        ``"random"`` or ``"kmeans++"``: gmr's own starts.
    weight_prior
        Contextual only: ``"moments"`` (default) or ``"component"``, see the module docstring.
    obs_var
        Observation noise variance of the conditioning on observed points: ``"residual"``
        (default, see the module docstring) or a positive number.
    reg_covar
        Added to the diagonal of the weight covariance (plain) or of every GMM component
        covariance after EM (contextual); ``None``: 1e-8 plain, 1e-6 contextual.
    weights_ridge
        The ``lmbda`` of ``ProMP.weights``.

    Notes
    -----
    Times are used as given (as ``ProMP.condition_position`` with ``t_max = 1``); the
    contextual fit requires demonstration times that end at 1 (``ProMP.weights`` rescales
    times by their maximum), for the plain one the weights equal ``ProMP.weights``' when they
    do.  The plain fit solves the least squares for all demonstrations in one product, the
    contextual fit calls ``ProMP.weights`` per demonstration as the thesis author's code does;
    the two agree to rounding.
    """

    def __init__(self, n_weights_per_dim: int = 15, *, contextual: bool = False,
                 n_components: int = 5, random_state: int = 0, init_params: str = "context",
                 weight_prior: str = "moments", obs_var: float | str = "residual",
                 reg_covar: float | None = None, weights_ridge: float = 1e-12):
        self.n_weights_per_dim = check_basis_count("n_weights_per_dim", n_weights_per_dim)
        if not isinstance(contextual, bool):
            raise TypeError(f"contextual must be True or False, got {contextual!r}")
        self.contextual = contextual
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
        self.reg_covar = (_REG_COVAR[contextual] if reg_covar is None
                          else check_positive_float("reg_covar", reg_covar, allow_zero=True))
        self.weights_ridge = check_positive_float("weights_ridge", weights_ridge,
                                                  allow_zero=True)
        self.gmm_: GMM | None = None

    # -- fitting ---------------------------------------------------------------------------
    def fit(self, demos: Demonstrations) -> ProMP:
        """Fit the weights of every demonstration, then their Gaussian (or GMM over ``[g, w]``).

        For the contextual ProMP ``demos`` must carry a constant context per demonstration,
        ``(n_demos, d_gamma)``, and times that end at 1.
        """
        demos = check_demos(demos)
        if self.contextual:
            return self._fit_contextual(demos)
        k, d_y = self.n_weights_per_dim, demos.d_y
        phi = rbf_basis(k, demos.t)                                           # (T, K)
        projection = np.linalg.pinv(phi.T @ phi + self.weights_ridge * np.eye(k)) @ phi.T
        weights = np.einsum("kt,ntd->ndk", projection, demos.Y)               # dims outer
        self._set_residual_var(demos, phi, weights)
        self.weights_ = weights.reshape(demos.n_demos, d_y * k)
        self.weight_mean_ = self.weights_.mean(axis=0)
        centred = self.weights_ - self.weight_mean_
        cov = centred.T @ centred / demos.n_demos                             # maximum likelihood
        self.weight_cov_ = cov + self.reg_covar * np.eye(d_y * k)
        self.d_y_ = d_y
        return self

    def _set_residual_var(self, demos: Demonstrations, phi: np.ndarray, weights: np.ndarray):
        fitted = np.einsum("tk,ndk->ntd", phi, weights)
        self.residual_var_ = np.maximum(((demos.Y - fitted) ** 2).mean(axis=(0, 1)),
                                        _MIN_OBS_VAR)

    def _fit_contextual(self, demos: Demonstrations) -> ProMP:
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
        promp = mp_promp.ProMP(n_dims=d_y, n_weights_per_dim=k)
        # ProMP.weights rescales its time argument in place; give it a copy each time.
        weights = np.stack([promp.weights(demos.t.copy(), y, lmbda=self.weights_ridge)
                            for y in demos.Y])
        self._set_residual_var(demos, rbf_basis(k, demos.t),
                               weights.reshape(demos.n_demos, d_y, k))
        self.d_gamma_ = demos.d_gamma
        X = np.hstack([demos.context, weights])
        gmm = self._initial_gmm(X, demos.context)
        gmm.from_samples(X, init_params="random" if self.init_params == "context"
                         else self.init_params)
        gmm.covariances = gmm.covariances + self.reg_covar * np.eye(X.shape[1])
        self.gmm_ = gmm
        self.weights_ = weights
        self._prior_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self.d_y_ = d_y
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

    # -- the weight prior ------------------------------------------------------------------
    def weight_distribution(self, context=None) -> tuple[np.ndarray, np.ndarray]:
        """Mean ``(d_y K,)`` and covariance ``(d_y K, d_y K)`` of the weights (given ``g``).

        ``context`` is required by the contextual ProMP and must be ``None`` for the plain one.
        """
        self._check_fitted()
        if not self.contextual:
            if context is not None:
                raise ValueError("context must be None for a ProMP fitted with "
                                 "contextual=False")
            return self.weight_mean_, self.weight_cov_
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

    def promp(self, context=None) -> mp_promp.ProMP:
        """A ``movement_primitives`` ProMP with the fitted weight distribution (given ``g``)."""
        mean, cov = self.weight_distribution(context)
        return mp_promp.ProMP(self.d_y_, self.n_weights_per_dim).from_weight_distribution(
            mean.copy(), cov.copy())

    # -- conditioning on observations ------------------------------------------------------
    def predict(self, obs_t, obs_y, query_t, context=None) -> np.ndarray:
        """Mean trajectory at ``query_t`` given the observed points (and ``g = context``).

        Parameters
        ----------
        obs_t, obs_y
            Observed times ``(n,)`` in [0, 1] and values ``(n, d_y)``; ``n = 0`` gives the
            mean trajectory of the (context-conditioned) ProMP.
        query_t
            Times ``(m,)`` in [0, 1].
        context
            The context ``(d_gamma,)`` of a contextual ProMP; ``None`` for a plain one.

        Returns
        -------
        numpy.ndarray
            ``(m, d_y)``.
        """
        self._check_fitted()
        obs_t, obs_y = self._check_obs(obs_t, obs_y)
        query_t = self._check_query(query_t)
        mean, cov = self.weight_distribution(context)
        k, d = self.n_weights_per_dim, self.d_y_
        mean, _ = condition_weight_gaussian(mean, cov, k, obs_t, obs_y, self._obs_var())
        return rbf_basis(k, query_t) @ mean.reshape(d, k).T

    def conditioned_promp(self, obs_t, obs_y, context=None) -> mp_promp.ProMP:
        """The slow reference: ``ProMP.condition_position`` point by point, keeping each result.

        Its ``mean_trajectory`` on times that end at 1 equals :meth:`predict`; used to check
        the closed form.
        """
        self._check_fitted()
        obs_t, obs_y = self._check_obs(obs_t, obs_y)
        promp = self.promp(context)
        y_cov = np.diag(self._obs_var())
        for t, y in zip(obs_t, obs_y, strict=True):
            promp = promp.condition_position(y, y_cov=y_cov, t=t, t_max=1.0)
        return promp


# -- choosing the basis count -----------------------------------------------------------------

def _check_via_point_tests(val: Demonstrations, tests) -> list[ViaPointTest]:
    check_demos(val)
    tests = list(tests) if not isinstance(tests, str | bytes) else None
    if not tests or not all(isinstance(v, ViaPointTest) for v in tests):
        raise TypeError("val_tests must be a non-empty list of ViaPointTest "
                        "(lfdbook.evaluation.protocols.via_point_tests on the validation set)")
    if max(v.demo for v in tests) >= val.n_demos:
        raise ValueError("val_tests refer to demonstrations that val does not have: draw them "
                         "from the validation set")
    return tests


def validation_score(val: Demonstrations, val_tests, metric: str | None = None):
    """``fitted model -> mean validation error`` on via-point or periodic tests.

    Parameters
    ----------
    val
        The demonstrations the tests were drawn from.
    val_tests
        A list of :class:`~lfdbook.evaluation.protocols.ViaPointTest` (scored by
        :func:`~lfdbook.evaluation.protocols.evaluate_via_point_tests`, ``metric`` ``"mad"``
        (default) or ``"mse"``) or a :class:`~lfdbook.data.periodic.PeriodicTests` (scored by
        :func:`~lfdbook.data.periodic.score_periodic_tests`, ``metric`` ``"full"`` (default,
        whole-trajectory MSE, the Table 5.1 number) or ``"unobserved"``).
    """
    if isinstance(val_tests, PeriodicTests):
        metric = "full" if metric is None else metric
        if metric not in ("full", "unobserved"):
            raise ValueError(f"metric must be 'full' or 'unobserved' for periodic tests, got "
                             f"{metric!r}")
        check_demos(val)
        return lambda model: getattr(score_periodic_tests(model.predict, val, val_tests),
                                     metric).mean()
    metric = "mad" if metric is None else metric
    if metric not in ("mad", "mse"):
        raise ValueError(f"metric must be 'mad' or 'mse' for via-point tests, got {metric!r}")
    tests = _check_via_point_tests(val, val_tests)
    return lambda model: evaluate_via_point_tests(model.predict, val, tests)[metric].mean()


def sweep_basis_counts(train: Demonstrations, val: Demonstrations, val_tests,
                       counts: Sequence[int] | None = None, *, metric: str | None = None,
                       tie_rtol: float = 0.0, contextual: bool | None = None,
                       **model_kwargs) -> SizeSweep:
    """Choose :class:`ProMP`'s basis count by the mean error on validation tests.

    Each count is fitted on ``train`` and scored on ``val_tests``, drawn from ``val``
    (demonstrations held out of ``train``), by :func:`validation_score`.  The first count (list
    them smallest first) whose mean error is within ``tie_rtol`` (relative) of the best is
    chosen (``0``: the first smallest).

    Parameters
    ----------
    train, val, val_tests
        Training set, validation set and tests drawn from it: via-point tests (Table 4.1) or
        periodic tests (Table 5.1).
    counts
        Candidate basis counts; default :data:`PROMP_BASIS_COUNTS` for via-point tests and
        :data:`DEFAULT_COUNTS` for periodic tests.
    metric
        See :func:`validation_score`.
    tie_rtol
        Relative tolerance within which two scores count as equal.
    contextual
        Passed to :class:`ProMP`; default: ``True`` for periodic tests (their predictions take
        the frequency context), ``False`` for via-point tests.
    **model_kwargs
        Further arguments of :class:`ProMP`.

    Returns
    -------
    SizeSweep
        ``best`` count, the ``candidates``, their mean validation ``score`` and the chosen
        ``model`` fitted on ``train``.
    """
    periodic = isinstance(val_tests, PeriodicTests)
    if counts is None:
        counts = DEFAULT_COUNTS if periodic else PROMP_BASIS_COUNTS
    counts = check_basis_counts(counts)
    contextual = periodic if contextual is None else contextual
    score = validation_score(val, val_tests, metric)
    return sweep_sizes(lambda k: ProMP(k, contextual=contextual, **model_kwargs), counts, train,
                       score, tie_rtol=tie_rtol)


def oracle_best_on(train: Demonstrations, test: Demonstrations, tests: PeriodicTests,
                   counts: Sequence[int] = DEFAULT_COUNTS, *, metric: str = "full",
                   **model_kwargs) -> SizeSweep:
    """ORACLE: the basis count of the contextual ProMP that is best on the *test* set itself.

    This is the thesis' protocol ("we present the results of the best-performing ProMP" of
    30, Section 5.3): the count is chosen by looking at the test error, so the reported error
    is optimistic.  Use it only to reproduce that number next to the validation-selected one
    (:func:`sweep_basis_counts` with the test set in place of the validation set).
    """
    return sweep_basis_counts(train, test, tests, counts, metric=metric, **model_kwargs)
