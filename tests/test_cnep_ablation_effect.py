"""Regression of the mechanism behind Table 4.2's CNEP-Uni row: without the batch-entropy term
the gate sends every demonstration to one expert.

Table 4.2's accuracies need the full budget (results/table_4_2.json, 30k iterations: bimodal
CNEP 0.019, CNEP-Uni 0.124), far beyond a test's.  What shows early is why: after 2500
iterations on the bimodal set (the notebook's sizes and recipe, :func:`lfdbook.chapters.
cnep_benchmarks.train_job`, one thread, about 26 s of CPU for the two trainings) CNEP already
uses both experts, while CNEP-Uni (``a2 = 0``) has collapsed onto one.  Neither has learned
the set yet (MAD 0.35-0.83), so the test does not look at accuracy.

Measured on the book's 2-core machine, training seeds 0 / 1 / 2 (``train_job({"method": m,
"dataset": "bimodal", "n_iters": 2500, "seed": s})``), expert usage over the 32 validation
demonstrations and routing accuracy::

    CNEP       usage [17, 15] / [18, 14] / [13, 19]   routing 0.91 / 0.94 / 0.66
    CNEP-Uni   usage [32, 0]  / [0, 32]  / [32, 0]    routing 0.50 / 0.50 / 0.50

The test runs seed 0 and fails if CNEP stops using both experts (fewer than 5 demonstrations
on one), CNEP-Uni stops collapsing (more than 2 on its less used expert), or CNEP's routing is
no longer at least 0.1 above CNEP-Uni's (worst seed: 0.16).
"""

import pytest
import torch

from lfdbook.chapters import cnep_benchmarks as cx

SEED = 0
N_ITERS = 2500


@pytest.fixture(scope="module")
def runs():
    torch.set_num_threads(1)
    return {m: cx.train_job({"method": m, "dataset": "bimodal", "n_iters": N_ITERS,
                             "seed": SEED}) for m in ("CNEP", "CNEP-Uni")}


def test_without_the_batch_entropy_the_gate_collapses_onto_one_expert(runs):
    cnep, uni = runs["CNEP"], runs["CNEP-Uni"]
    print("usage", cnep["usage"], uni["usage"], "routing", cnep["routing"], uni["routing"])
    assert min(cnep["usage"]) >= 5, cnep["usage"]
    assert min(uni["usage"]) <= 2, uni["usage"]
    assert cnep["routing"] >= uni["routing"] + 0.1, (cnep["routing"], uni["routing"])
