"""Regression check of Chapter 5a's headline effect: PEMP beats CNMP on periodic data.

A reduced simple set (100 trajectories of 1200 steps, 90 for training; 300 tests with 1 to 100
observed points), the notebook's sizes and recipe (two hidden layers of 256, batch 20,
n_max = m_max = 100, Adam 1e-3), 1500 iterations, PEMP and CNMP in two one-thread processes
(about 90 s).  Measured with exactly this set-up:

    seed   PEMP unobserved MSE   CNMP   ratio   tests PEMP wins
    0      0.137                 0.357  0.38    88 %
    1      0.126                 0.362  0.35    97 %

At seed 0 the smoothed training NLL at the end is 0.16 for PEMP and 0.80 for CNMP.

The bands fail when the positional encoding stops paying off (ratio near 1, or PEMP no longer
better on most tests) or when PEMP stops learning at all.  Fewer steps per trajectory would be
cheaper but weaken the effect (600 steps: ratios 0.61 / 0.87), because the step-index encoding
then has fewer columns in the range of the demonstrated rhythms.
"""

import numpy as np
import pytest

from lfdbook.chapters import pemp_from_scratch as px
from lfdbook.evaluation.stats import compare_methods

SETUP = {"n_demos": 100, "n_steps": 1200, "n_tests": 300}


@pytest.fixture(scope="module")
def runs():
    jobs = [dict(kind=kind, set="simple", n_iters=1500, seed=0, setup=SETUP)
            for kind in ("PEMP", "CNMP")]
    return {r["kind"]: r for r in px.run_periodic_grid(jobs, processes=2)}


def test_pemp_learns_the_reduced_simple_set(runs):
    # predicting the mean (zero) scores about 0.48; CNMP is at about 0.36 here
    assert np.mean(runs["PEMP"]["unobserved"]) < 0.2


def test_pemp_beats_cnmp_on_held_out_points(runs):
    res = compare_methods([runs["PEMP"]["unobserved"]], [runs["CNMP"]["unobserved"]])
    assert res["ratio"] < 0.6, res
    assert res["tests_won"] > 0.75, res
    assert res["wilcoxon_p"] < 1e-6, res


def test_pemp_training_loss_falls_below_cnmps(runs):
    pemp, cnmp = (px.smoothed(runs[k]["history"]["loss"])[-1] for k in ("PEMP", "CNMP"))
    assert pemp < cnmp - 0.3, (pemp, cnmp)
