"""Significance tests for comparing navigation methods (thesis Sections 3.3.1 and 3.3.4).

The thesis compares closest distances and zone intrusions with a t-test and a z-test at a
confidence level of 0.95 but does not say which variants.  The book uses Welch's t-test (no
equal-variance assumption) for continuous per-episode metrics and a pooled two-proportion z-test
for rates such as success or "episode with an intrusion", and always reports an effect size next
to the p-value.  Paired outcomes (two methods on the same scenes or starts) use the Wilcoxon
signed-rank test (:func:`paired_wilcoxon`) or, for yes/no outcomes, the exact McNemar test
(:func:`mcnemar_exact`); a single rate gets a Wilson score interval (:func:`wilson_interval`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from lfdbook.validation import as_array, check_layout, check_positive_int, numeric_array

__all__ = ["McNemarTest", "PairedTest", "TwoProportionZTest", "WelchTTest", "compare_methods",
           "mcnemar_exact", "paired_wilcoxon", "two_proportion_z_test", "welch_t_test",
           "wilson_interval"]


@dataclass(frozen=True)
class WelchTTest:
    """Result of :func:`welch_t_test`.

    Attributes
    ----------
    statistic, pvalue, df : float
        Welch's t statistic, its two-sided p-value and the Welch-Satterthwaite degrees of freedom.
    mean_a, mean_b : float
        Sample means.
    cohen_d : float
        ``(mean_a - mean_b) / s_pooled`` with the pooled sample standard deviation.
    hedges_g : float
        ``cohen_d`` times the small-sample correction ``1 - 3 / (4 (n_a + n_b) - 9)``.
    """

    statistic: float
    pvalue: float
    df: float
    mean_a: float
    mean_b: float
    cohen_d: float
    hedges_g: float

    def significant(self, alpha: float = 0.05) -> bool:
        """Whether ``pvalue < alpha`` (the thesis uses a 0.95 confidence level)."""
        return bool(self.pvalue < alpha)


@dataclass(frozen=True)
class TwoProportionZTest:
    """Result of :func:`two_proportion_z_test`.

    Attributes
    ----------
    z, pvalue : float
        Pooled z statistic and its two-sided p-value (``nan`` when both groups are all successes
        or all failures: the pooled standard error is zero and the test says nothing).
    p_a, p_b : float
        Observed proportions.
    difference : float
        ``p_a - p_b``, the effect size.
    pooled : float
        Pooled proportion ``(x_a + x_b) / (n_a + n_b)``.
    """

    z: float
    pvalue: float
    p_a: float
    p_b: float
    difference: float
    pooled: float

    def significant(self, alpha: float = 0.05) -> bool:
        """Whether ``pvalue < alpha``; False when the p-value is ``nan``."""
        return bool(self.pvalue < alpha)


def welch_t_test(a, b) -> WelchTTest:
    """Welch's two-sample t-test with Cohen's d and Hedges' g (thesis Sections 3.3.1, 3.3.4).

    The statistic and p-value come from ``scipy.stats.ttest_ind(a, b, equal_var=False)``.  The
    effect size uses the pooled standard deviation
    ``s_p = sqrt(((n_a - 1) s_a^2 + (n_b - 1) s_b^2) / (n_a + n_b - 2))``; it is ``nan`` when both
    samples are constant.

    Parameters
    ----------
    a, b : array_like, shape (n,)
        Per-episode values of one metric for the two methods, at least 2 each.

    Returns
    -------
    WelchTTest
    """
    x = as_array("a", a, ndim=1)
    y = as_array("b", b, ndim=1)
    for name, arr in (("a", x), ("b", y)):
        if arr.size < 2:
            raise ValueError(f"{name} needs at least 2 values for a t-test, got {arr.size}")
    res = stats.ttest_ind(x, y, equal_var=False)
    n_a, n_b = x.size, y.size
    pooled_var = ((n_a - 1) * x.var(ddof=1) + (n_b - 1) * y.var(ddof=1)) / (n_a + n_b - 2)
    diff = float(x.mean() - y.mean())
    d = diff / math.sqrt(pooled_var) if pooled_var > 0 else math.nan
    g = d * (1.0 - 3.0 / (4.0 * (n_a + n_b) - 9.0))
    return WelchTTest(statistic=float(res.statistic), pvalue=float(res.pvalue), df=float(res.df),
                      mean_a=float(x.mean()), mean_b=float(y.mean()), cohen_d=d, hedges_g=g)


def two_proportion_z_test(successes_a, n_a, successes_b, n_b) -> TwoProportionZTest:
    """Pooled two-proportion z-test, two-sided (thesis Section 3.3.1).

    With ``p = (x_a + x_b) / (n_a + n_b)`` the statistic is
    ``z = (p_a - p_b) / sqrt(p (1 - p) (1 / n_a + 1 / n_b))`` and the p-value is
    ``2 (1 - Phi(|z|))``.  The normal approximation needs a handful of successes and failures in
    each group; with very small counts prefer ``scipy.stats.fisher_exact``.

    Parameters
    ----------
    successes_a, successes_b : int
        Number of successes, ``0 <= successes <= n``.
    n_a, n_b : int
        Number of trials, ``>= 1``.

    Returns
    -------
    TwoProportionZTest
    """
    x_a = check_positive_int("successes_a", successes_a, minimum=0)
    x_b = check_positive_int("successes_b", successes_b, minimum=0)
    n_a = check_positive_int("n_a", n_a)
    n_b = check_positive_int("n_b", n_b)
    if x_a > n_a:
        raise ValueError(f"successes_a ({x_a}) cannot exceed n_a ({n_a})")
    if x_b > n_b:
        raise ValueError(f"successes_b ({x_b}) cannot exceed n_b ({n_b})")
    p_a, p_b = x_a / n_a, x_b / n_b
    pooled = (x_a + x_b) / (n_a + n_b)
    se = math.sqrt(pooled * (1.0 - pooled) * (1.0 / n_a + 1.0 / n_b))
    if se == 0.0:
        z = pvalue = math.nan
    else:
        z = (p_a - p_b) / se
        pvalue = float(2.0 * stats.norm.sf(abs(z)))
    return TwoProportionZTest(z=z, pvalue=pvalue, p_a=p_a, p_b=p_b, difference=p_a - p_b,
                              pooled=pooled)


@dataclass(frozen=True)
class PairedTest:
    """A two-sided Wilcoxon signed-rank test of paired per-task values (:func:`paired_wilcoxon`).

    ``statistic`` and ``pvalue`` (1.0 when every pair is tied), ``n`` pairs, ``n_nonzero``
    untied pairs, ``mean_diff`` and ``median_diff`` of ``a - b``.
    """

    statistic: float
    pvalue: float
    n: int
    n_nonzero: int
    mean_diff: float
    median_diff: float

    def significant(self, alpha: float = 0.05) -> bool:
        """Whether ``pvalue < alpha``."""
        return bool(self.pvalue < alpha)


def paired_wilcoxon(a, b) -> PairedTest:
    """Wilcoxon signed-rank test of ``a`` against ``b``, paired by position (same tasks).

    Pairs with a NaN (e.g. no time to goal) or an infinity on either side are dropped.  Ties
    (zero differences) are dropped as Wilcoxon's original test does; when nothing is left the
    p-value is 1.0 (no evidence).
    """
    a = numeric_array("a", a).astype(np.float64)
    b = numeric_array("b", b).astype(np.float64)
    check_layout("a", a.shape, ndim=1)
    check_layout("b", b.shape, ndim=1)
    if a.shape != b.shape:
        raise ValueError(f"a and b must pair up (same shape), got {a.shape} and {b.shape}")
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    if d.size == 0:
        raise ValueError("a and b have no finite pair")
    nonzero = int(np.count_nonzero(d))
    if nonzero == 0:
        return PairedTest(0.0, 1.0, int(d.size), 0, 0.0, 0.0)
    res = stats.wilcoxon(d, zero_method="wilcox", alternative="two-sided")
    return PairedTest(float(res.statistic), float(res.pvalue), int(d.size), nonzero,
                      float(d.mean()), float(np.median(d)))


#: The alternatives :func:`mcnemar_exact` accepts (those of ``scipy.stats.binomtest``).
ALTERNATIVES = ("two-sided", "greater", "less")


@dataclass(frozen=True)
class McNemarTest:
    """Result of :func:`mcnemar_exact`.

    Attributes
    ----------
    a_only, b_only : int
        Discordant pairs: the event happened for ``a`` but not ``b``, and the other way round.
    n : int
        Number of pairs (concordant ones included).
    pvalue : float
        Exact p-value of ``a_only`` successes in ``a_only + b_only`` fair coin flips (1.0 when
        no pair is discordant).
    alternative : str
        ``"two-sided"``, ``"greater"`` (``a`` has the event more often) or ``"less"``.
    """

    a_only: int
    b_only: int
    n: int
    pvalue: float
    alternative: str

    @property
    def n_discordant(self) -> int:
        """``a_only + b_only``."""
        return self.a_only + self.b_only

    def significant(self, alpha: float = 0.05) -> bool:
        """Whether ``pvalue < alpha``."""
        return bool(self.pvalue < alpha)


def _paired_booleans(name: str, x) -> np.ndarray:
    arr = np.asarray(x)
    if arr.dtype == bool:
        return arr
    arr = numeric_array(name, x)
    if arr.size and not np.isin(arr, (0, 1)).all():
        raise ValueError(f"{name} must hold booleans (or 0/1), got values {np.unique(arr)[:5]}")
    return arr.astype(bool)


def mcnemar_exact(a, b, alternative: str = "two-sided") -> McNemarTest:
    """Exact McNemar test of paired yes/no outcomes ``a[i]``, ``b[i]`` (the same pair ``i``).

    Only the discordant pairs carry information: under the null hypothesis that the event is
    as likely for ``a`` as for ``b``, each discordant pair is ``a``-only with probability 1/2.
    The p-value is ``scipy.stats.binomtest(a_only, a_only + b_only, 0.5, alternative)``:
    ``"greater"`` tests whether ``a`` has the event more often than ``b``, ``"less"`` whether
    less often.  With no discordant pair the p-value is 1.0 (no evidence).

    The test assumes independent pairs; pairs that share a trained network or a scene are not,
    and the p-value is then conditional on those.

    Parameters
    ----------
    a, b : array_like of bool (or 0/1), shape (n,)
        The outcomes of the two methods, paired by position; ``n >= 1``.
    alternative : {"two-sided", "greater", "less"}

    Returns
    -------
    McNemarTest
    """
    if alternative not in ALTERNATIVES:
        raise ValueError(f"alternative must be one of {ALTERNATIVES}, got {alternative!r}")
    x, y = _paired_booleans("a", a), _paired_booleans("b", b)
    check_layout("a", x.shape, ndim=1)
    check_layout("b", y.shape, ndim=1)
    if x.shape != y.shape:
        raise ValueError(f"a and b must pair up (same shape), got {x.shape} and {y.shape}")
    if x.size == 0:
        raise ValueError("a and b are empty")
    a_only, b_only = int(np.sum(x & ~y)), int(np.sum(~x & y))
    n_disc = a_only + b_only
    p = 1.0 if n_disc == 0 else float(
        stats.binomtest(a_only, n_disc, 0.5, alternative=alternative).pvalue)
    return McNemarTest(a_only, b_only, int(x.size), p, alternative)


def wilson_interval(k, n, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n`` (95 % by default).

    With ``z`` the two-sided normal quantile of ``confidence`` and ``p = k / n`` the interval is
    ``(p + z^2 / 2n ± z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n)``, clipped to [0, 1].
    Unlike the normal (Wald) interval it stays informative at ``k = 0`` or ``k = n``.  It treats
    the ``n`` trials as independent.

    Parameters
    ----------
    k : int
        Number of events, ``0 <= k <= n``.
    n : int
        Number of trials, ``>= 1``.
    confidence : float
        In (0, 1).

    Returns
    -------
    (low, high) : tuple of float
    """
    n = check_positive_int("n", n)
    k = check_positive_int("k", k, minimum=0)
    if k > n:
        raise ValueError(f"k ({k}) cannot exceed n ({n})")
    if isinstance(confidence, bool) or not isinstance(confidence, int | float) or not (
            0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be a number in (0, 1), got {confidence!r}")
    z = float(stats.norm.ppf(0.5 + confidence / 2))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def compare_methods(a, b) -> dict:
    """Is method ``a`` better (lower MSE) than ``b``?  Two tests, both one-sided.

    ``a`` and ``b`` are lists of per-seed arrays of per-test MSE on the same tests (a ProMP
    has one "seed").  Welch's t-test compares the per-seed means (few samples, so weak);
    the Wilcoxon signed-rank test pairs the tests, each averaged over seeds (strong, but it
    treats the 1000 tests as the sample).
    """
    a = [np.asarray(x, float) for x in a]
    b = [np.asarray(x, float) for x in b]
    ma, mb = np.array([x.mean() for x in a]), np.array([x.mean() for x in b])
    out = {"mean_a": float(ma.mean()), "mean_b": float(mb.mean()),
           "ratio": float(ma.mean() / mb.mean())}
    if len(ma) > 1 and len(mb) > 1:
        out["welch_p"] = float(stats.ttest_ind(ma, mb, equal_var=False,
                                               alternative="less").pvalue)
    else:
        out["welch_p"] = None
    pa, pb = np.mean(a, axis=0), np.mean(b, axis=0)
    out["wilcoxon_p"] = float(stats.wilcoxon(pa, pb, alternative="less").pvalue)
    out["tests_won"] = float(np.mean(pa < pb))
    return out
