"""Significance tests for comparing navigation methods (thesis Sections 3.3.1 and 3.3.4).

The thesis compares closest distances and zone intrusions with a t-test and a z-test at a
confidence level of 0.95 but does not say which variants.  The book uses Welch's t-test (no
equal-variance assumption) for continuous per-episode metrics and a pooled two-proportion z-test
for rates such as success or "episode with an intrusion", and always reports an effect size next
to the p-value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from lfdbook._validation import as_array, check_layout, check_positive_int, numeric_array

__all__ = ["PairedTest", "TwoProportionZTest", "WelchTTest", "paired_wilcoxon",
           "two_proportion_z_test", "welch_t_test"]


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
