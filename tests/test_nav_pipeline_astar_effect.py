"""Regression: the pipeline keeps more distance from people than A* + Elastic Bands (Fig. 3.13).

A reduced version of notebook 03e's Figure 3.13, about 21 s of CPU (plus 16 s to simulate the
300 SFM demonstrations when no other test has cached them): the global CNP trained for 600
iterations and the local CNP for 1000 on the first 300 SFM demonstrations, no failure
prediction (in the crowds the full run's RND hardly hands over), and the first 20 tasks of
``crowd_50``, paired with A* + Elastic Bands on the same tasks
(:func:`lfdbook.chapters.pipeline.paired_by_task`).

Measured on the book's 2-core machine (one torch thread) with training seeds 0 / 1 / 2
(the fixture below with ``SEED`` changed):

    seed   pipeline closest distance   A*+EB     difference   paired t-test p
    0      0.836 m                     0.742 m   +0.094 m      0.007
    1      0.818 m                     0.742 m   +0.076 m      0.008
    2      0.784 m                     0.742 m   +0.042 m      0.26

(A* + EB is deterministic.)  At this budget only the distance part of the claim shows: the
personal-zone entries (2.05 / 1.55 / 1.80 against 2.15) and the time in personal zones
(1.99 / 1.63 / 2.17 s against 1.97 s) do not separate from A* + EB; they do in the `full` run
(results/figure_3_13.json: 1.07 against 2.14 entries, 0.61 against 2.29 s).  The test runs
seed 0 and fails if the pipeline's mean margin over A* + EB on the same tasks falls below
0.02 m (half the worst seed's).  The paired t-test is significant for two of the three seeds
only, so it is printed, not asserted.
"""

import pytest
import torch

from lfdbook.chapters import pipeline as px
from lfdbook.nav import global_controller as gc
from lfdbook.nav import local_controller as lc
from lfdbook.nav.baselines import AStarElasticBands
from lfdbook.nav.learning import sfm_demonstrations
from lfdbook.nav.scenarios import book_suite

SEED = 0
#: Bands from the three seeds above: the smallest margin was +0.042 m.
MIN_MARGIN = 0.02


@pytest.fixture(scope="module")
def paired():
    torch.set_num_threads(1)
    planner = gc.GlobalPlanner(gc.train_cnp(gc.global_training_set(300), n_iters=600, seed=SEED),
                               "cnp")
    rows = lc.rows_of(sfm_demonstrations(300, seed=0), skip_start=lc.SIM_STARTUP_S)
    local = lc.train_local_cnp(rows, lc.LocalRecipe(n_iters=1000), seed=SEED)
    suite = book_suite("crowd_50.json")[:20]
    pipeline = px.run_suite(px.pipeline_factory(planner, local), suite)
    baseline = px.run_suite(lambda env: AStarElasticBands(env), suite)
    assert not any(r["collision"] for r in pipeline + baseline)
    return px.paired_by_task([pipeline], baseline)


def test_pipeline_keeps_more_distance_than_astar_elastic_bands(paired):
    d = paired["closest_distance"]
    print(d)
    assert d["n"] == 20
    assert d["mean_a"] > d["mean_b"] + MIN_MARGIN, d
