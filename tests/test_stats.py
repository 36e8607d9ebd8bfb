"""lfdbook.evaluation.stats: the exact McNemar test and the Wilson interval on hand-computed
cases."""

import math

import numpy as np
import pytest

from lfdbook.evaluation.stats import mcnemar_exact, wilson_interval


def test_wilson_interval_matches_hand_values():
    # k = 0: the lower end is 0 and the upper end is (z^2 / n) / (1 + z^2 / n)
    z2 = 1.959963984540054 ** 2
    lo, hi = wilson_interval(0, 20)
    assert lo == 0.0 and math.isclose(hi, (z2 / 20) / (1 + z2 / 20), rel_tol=1e-12)
    assert math.isclose(hi, 0.16113, abs_tol=1e-5)
    # k = 5 of 20: centre 0.290284, half width 0.178419 (worked out by hand)
    lo, hi = wilson_interval(5, 20)
    assert math.isclose(lo, 0.111866, abs_tol=1e-5) and math.isclose(hi, 0.468701, abs_tol=1e-5)
    # symmetric about 1/2, and k = n mirrors k = 0
    lo, hi = wilson_interval(10, 20)
    assert math.isclose(lo + hi, 1.0, abs_tol=1e-12)
    assert np.allclose(wilson_interval(20, 20), (1 - 0.16113, 1.0), atol=1e-5)
    # a wider confidence gives a wider interval; numpy integers are accepted
    assert wilson_interval(np.int64(5), np.int64(20), confidence=0.99)[0] < 0.111866


def test_mcnemar_exact_matches_binomial_hand_values():
    a, b = np.ones(10, bool), np.zeros(10, bool)
    res = mcnemar_exact(a, b, alternative="greater")
    assert (res.a_only, res.b_only, res.n, res.n_discordant) == (10, 0, 10, 10)
    assert res.pvalue == 0.5 ** 10 and res.significant()
    assert mcnemar_exact(a, b).pvalue == 2 * 0.5 ** 10  # two-sided by default
    assert mcnemar_exact(a, b, alternative="less").pvalue == 1.0
    # 3 a-only, 1 b-only, 2 concordant: two-sided (1 + 4 + 4 + 1) / 16, greater (4 + 1) / 16
    a = [True, True, True, False, True, False]
    b = [False, False, False, True, True, False]
    assert math.isclose(mcnemar_exact(a, b).pvalue, 10 / 16)
    assert math.isclose(mcnemar_exact(a, b, "greater").pvalue, 5 / 16)
    assert mcnemar_exact(b, a, "less").pvalue == mcnemar_exact(a, b, "greater").pvalue
    # no discordant pair: no evidence; 0/1 integers count as booleans
    assert mcnemar_exact([1, 0, 1], [1, 0, 1]).pvalue == 1.0
    assert not mcnemar_exact([1, 0, 1], [1, 0, 1]).significant()


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(TypeError, match="k must be an integer"):
        wilson_interval(2.5, 10)
    with pytest.raises(TypeError, match="k must be an integer"):
        wilson_interval(True, 10)
    with pytest.raises(ValueError, match="cannot exceed"):
        wilson_interval(5, 4)
    with pytest.raises(ValueError, match="n must be at least 1"):
        wilson_interval(0, 0)
    with pytest.raises(ValueError, match="confidence"):
        wilson_interval(1, 4, confidence=1.0)
    with pytest.raises(ValueError, match="pair up"):
        mcnemar_exact([True], [True, False])
    with pytest.raises(ValueError, match="alternative"):
        mcnemar_exact([True], [False], alternative="bigger")
    with pytest.raises(ValueError, match="booleans"):
        mcnemar_exact([0, 2], [1, 1])
    with pytest.raises(ValueError, match="empty"):
        mcnemar_exact([], [])
    with pytest.raises(ValueError, match="dimensions"):
        mcnemar_exact(np.zeros((2, 2), bool), np.zeros((2, 2), bool))
