"""Regression of the local controller's effects (thesis Section 3.3, notebook 03c).

Table 3.2 in clutter: the local CNP trained on few demonstrations walks into people.  A reduced
version of 03c's cluttered study, about 25 s of CPU: the local CNP trained for 1000 iterations
(instead of 6000) on the first D = 50 and D = 300 SFM demonstrations of stream 0 (nested, as in
the notebook), each driving straight at the goal of the first 20 tasks of ``cluttered_50``.

Measured on the book's 2-core machine (one torch thread), collisions of 20, training seeds
0 / 1 / 2 (the fixture below with ``SEED`` changed)::

    D = 50    6 / 12 / 12
    D = 300   2 /  0 /  0

The `full` run (results/table_3_2.json, 50 tests, 6000 iterations) found 17 at D = 50 and none
from D = 250 on.  The test runs seed 0, the seed with the smallest gap, and fails if the small
set stops colliding (fewer than 4 of 20), the larger one starts (more than 3), or the gap
closes below 3.
"""

import pytest
import torch

from lfdbook.nav import local_controller as lc
from lfdbook.nav.learning import sfm_demonstrations
from lfdbook.nav.scenarios import book_suite

SEED = 0
SIZES = (50, 300)
N_ITERS = 1000


@pytest.fixture(scope="module")
def clutter_collisions():
    torch.set_num_threads(1)
    suite = book_suite("cluttered_50.json")[:20]
    out = {}
    for d in SIZES:
        rows = lc.rows_of(sfm_demonstrations(d, seed=0), skip_start=lc.SIM_STARTUP_S)
        model = lc.train_local_cnp(rows, lc.LocalRecipe(n_iters=N_ITERS), seed=SEED)
        episodes, _ = lc.evaluate(lc.LocalCNPController(model), suite)
        out[d] = sum(ep.collision for ep in episodes)
    return out


def test_more_demonstrations_fewer_collisions_in_clutter(clutter_collisions):
    few, many = clutter_collisions[50], clutter_collisions[300]
    print("collisions of 20:", clutter_collisions)
    assert few >= 4, f"trained on 50 demonstrations the local CNP collided only {few}/20"
    assert many <= 3, f"trained on 300 demonstrations it collided {many}/20"
    assert few - many >= 3, clutter_collisions
