"""Regression test of the global-controller comparison (thesis Section 3.3.1, Figure 3.9).

A reduced version of notebook 03b: 300 SFM demonstrations, 600 training iterations per network,
the first 200 scenes of ``random_static_1000.json``.  About 20-30 s of CPU alone.

What the book measured (notebooks/03b_global_controller.py) and this test holds:

* trained with the same Adam recipe, the FFNN keeps a clearly **larger** closest distance to the
  pedestrians than the CNP and intrudes on fewer intimate zones (the reverse of the thesis'
  claim, whose FFNN was trained with plain SGD);
* the CNP, conditioned on the start and the goal, ends its plans far nearer the goal than the
  SGD-trained FFNN of Table B.4, whose plans at this budget stop metres short (so its large
  closest distances here are an artefact of not getting there).

Measured with ``train_cnp`` / ``train_ffnn`` at seed 0 on this machine (torch CPU, 1 thread):
closest distance CNP 0.507 m, FFNN-SGD 1.039 m, FFNN-Adam 0.729 m; goal error CNP 1.156 m,
FFNN-SGD 4.482 m, FFNN-Adam 1.055 m; CNP minus FFNN-Adam closest distance Hedges' g = -0.423
(p = 2.8e-05), share of scenes with an intimate intrusion +0.22 (p = 1.0e-05).  21 s of CPU.
The bands below are about +-0.1 m (+-0.1 in g) around these values.
"""

from __future__ import annotations

import pytest

from lfdbook.nav import global_controller as gc
from lfdbook.nav.scenarios import book_suite


@pytest.fixture(scope="module")
def result():
    demos = gc.global_training_set(300)
    planners = {
        "CNP": gc.GlobalPlanner(gc.train_cnp(demos, n_iters=600, seed=0), "cnp"),
        "FFNN": gc.GlobalPlanner(gc.train_ffnn(demos, n_iters=600, seed=0), "ffnn"),
        "FFNN-Adam": gc.GlobalPlanner(gc.train_ffnn(demos, n_iters=600, seed=0,
                                                    optimizer="adam", cosine=True), "ffnn"),
    }
    suite = book_suite("random_static_1000.json")[:200]
    return gc.figure_3_9(planners, suite, compare=("CNP", "FFNN-Adam"))


def test_adam_ffnn_keeps_more_distance_than_the_cnp(result):
    ps = result["per_scene"]
    assert 0.40 < ps["CNP"]["closest_distance"].mean() < 0.62
    assert 0.62 < ps["FFNN-Adam"]["closest_distance"].mean() < 0.84
    tests = {r["metric"]: r for r in result["tests"]}
    assert tests["closest_distance"]["effect"] < -0.3
    assert tests["closest_distance"]["pvalue"] < 1e-3
    assert tests["any_intimate"]["effect"] > 0.1 and tests["any_intimate"]["pvalue"] < 1e-3
    assert not result["claim"]["holds"]


def test_cnp_reaches_the_goal_the_sgd_ffnn_does_not(result):
    ps = result["per_scene"]
    assert 0.9 < ps["CNP"]["goal_error"].mean() < 1.4
    assert ps["FFNN"]["goal_error"].mean() > 3.5
    assert ps["CNP"]["goal_error"].mean() < 0.5 * ps["FFNN"]["goal_error"].mean()
