"""Regression check of Chapter 4's headline effect: CNEP beats a parameter-matched CNMP on the
bimodal via-point protocol of Table 4.1.

A reduced version of notebook 04b's bimodal column: one seed, 15k instead of 30k iterations,
CNEP-2 and the matched CNMP trained by :func:`lfdbook.chapters.cnep_benchmarks.run_grid` exactly as
the notebook trains them (thesis sizes, the author's recipe, positional-encoding phase, best
validation weights kept), in two one-thread processes (about a minute).

Measured on this 2-core machine (the same jobs at 15k iterations with seeds 0, 1, 2): CNEP MAD
0.023 / 0.030 / 0.034 with routing 1.00 for every seed, CNMP 0.203 / 0.281 / 0.169, so
CNEP / CNMP = 0.11 to 0.20.  Seed 1 is used here.  The bands fail if CNEP stops routing the two
modes to different experts, loses its accuracy, or loses its advantage over CNMP.
"""

import numpy as np
import pytest

from lfdbook.chapters import cnep_benchmarks as cx

N_ITERS = 15000
SEED = 1
#: Bands from the measurements above: CNEP's worst seed is 0.034, its worst ratio 0.20.
CNEP_MAX = 0.05
RATIO_MAX = 0.35
#: CNEP's error is below CNMP's on at least this fraction of the 50 tests (seed 1: all 50).
WON_MIN = 0.8


@pytest.fixture(scope="module")
def runs():
    jobs = [{"method": m, "dataset": "bimodal", "n_iters": N_ITERS, "seed": SEED}
            for m in ("CNEP", "CNMP")]
    return {r["method"]: r for r in cx.run_grid(jobs, processes=2, cache_dir=None,
                                                 progress=False)}


def test_cnep_routes_the_two_modes_to_different_experts(runs):
    assert runs["CNEP"]["routing"] >= 0.95
    assert min(runs["CNEP"]["usage"]) > 0


def test_cnep_beats_a_parameter_matched_cnmp_on_the_via_point_protocol(runs):
    cnep, cnmp = np.mean(runs["CNEP"]["mad"]), np.mean(runs["CNMP"]["mad"])
    assert abs(runs["CNEP"]["n_params"] - runs["CNMP"]["n_params"]) < 200
    assert cnep < CNEP_MAX, cnep
    assert cnep <= RATIO_MAX * cnmp, (cnep, cnmp)
    # and on most tests, not only on average
    won = np.mean(np.array(runs["CNEP"]["mad"]) < np.array(runs["CNMP"]["mad"]))
    assert won >= WON_MIN, won
