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


# -- Table 3.1 ---------------------------------------------------------------------------------
# The three local controllers on the 25 walks of ``table_3_1.json``, about 27 s of CPU: the
# simulation CNP trained for 1000 iterations (instead of 6000) on the first 300 SFM
# demonstrations, the SCAND-like CNP for 1000 on the notebook's 30 clips x 12 rotations.
# Measured on the book's 2-core machine (one torch thread), training seeds 0 / 1 / 2:
#
#     time to goal [s], over each controller's successful runs (successes of 25)
#         SFM              29.3 / 29.3 / 29.3   (25 / 25 / 25)
#         CNP-sim          47.1 / 51.2 / 45.4   (25 /  3 / 25)
#         CNP-SCAND-like   34.1 / 32.9 / 33.7   (14 / 19 / 19)
#     personal-zone entries per run: CNP-sim 0.00 / 0.00 / 0.04, CNP-SCAND-like 0.80 / 0.76 / 0.68
#
# At this budget the simulation CNP of seed 1 wanders and reaches only 3 goals, so its success
# is not asserted.  Bands: CNP-sim at least 8 s slower than the SFM (worst seed: 16.1 s),
# CNP-SCAND-like at least 2 s (worst: 3.6 s), the SCAND-like CNP at least 0.3 more
# personal-zone entries per run than the simulation CNP (worst: 0.64).  The test runs seed 0.
#
# The `full` run (results/table_3_1.json): SFM 29.3 s, CNP-sim 34.8 s, CNP-SCAND-like 33.7 s;
# PZIC 0, 0, 0.72.  What holds of the thesis' pattern, and what this test checks: both learned
# controllers take longer than the SFM, and the SCAND-like one enters more personal zones.  (Its
# thesis ATG of twice the simulation CNP's does not hold, in the `full` run either.)

@pytest.fixture(scope="module")
def table_3_1_reduced():
    from lfdbook.nav.sfm import SFMController
    from lfdbook.nav.world import SocialNavEnv

    torch.set_num_threads(1)
    recipe = lc.LocalRecipe(n_iters=N_ITERS)
    sim = lc.train_local_cnp(lc.rows_of(sfm_demonstrations(300, seed=0),
                                        skip_start=lc.SIM_STARTUP_S), recipe, seed=SEED)
    scand = lc.train_local_cnp(lc.local_training_set("scand", "quick", seed=0), recipe, seed=SEED)
    env = SocialNavEnv()
    controllers = {"SFM": SFMController.for_env(env), "CNP-sim": lc.LocalCNPController(sim),
                   "CNP-SCAND-like": lc.LocalCNPController(scand)}
    return lc.table_3_1(controllers, book_suite("table_3_1.json"), env=env)


def test_learned_local_controllers_are_slower_and_scand_like_intrudes_more(table_3_1_reduced):
    s = table_3_1_reduced.summaries
    atg = {k: v["time_to_goal"].mean for k, v in s.items()}
    pzic = {k: v["pzic"].mean for k, v in s.items()}
    print("ATG", atg, "PZIC", pzic)
    assert s["SFM"].n_success == 25 and s["CNP-sim"].n_success >= 1, s
    assert atg["CNP-sim"] > atg["SFM"] + 8.0, atg
    assert atg["CNP-SCAND-like"] > atg["SFM"] + 2.0, atg
    assert pzic["CNP-SCAND-like"] > pzic["CNP-sim"] + 0.3, pzic
