"""Regression: failure prediction prevents the local CNP's collisions in clutter (thesis Fig. 3.15).

A reduced version of notebook 03e's Figure 3.15, about 40 s: a local CNP trained for 1500
iterations on 300 SFM demonstrations, an RND trained on their rows (the quick settings), a
straight-line global plan (this test is about the failure prediction, not the planner), and
the first 20 cluttered tests, with the RND only watching ("no FP") and with it handing control
to the SFM.

Measured on the book's 2-core machine with training seeds 0 / 1 / 2: collisions without failure
prediction 13 / 8 / 9 of 20, with RND 0 / 0 / 0; every collision was flagged at least 1 s before
it happened.  The test runs seed 0 and fails if the local CNP stops needing help (fewer than 5
collisions without failure prediction) or the RND stops giving it (more than 1 with it).
"""

from types import SimpleNamespace

import numpy as np
import pytest

from lfdbook.chapters import pipeline as px
from lfdbook.nav import failure, scenarios
from lfdbook.nav import local_controller as lc
from lfdbook.nav.arbiter import Hysteresis
from lfdbook.nav.learning import sfm_demonstrations
from lfdbook.nav.pipeline import NavigationPipeline
from lfdbook.nav.sfm import SFMController


class StraightPlanner:
    def plan(self, start, goal, ped_pos):
        t = np.linspace(0.0, 1.0, 30)[:, None]
        return SimpleNamespace(mean=start + (goal - start) * t)


@pytest.fixture(scope="module")
def figure_3_15_reduced():
    eps = sfm_demonstrations(300, seed=0, cache_dir=None)
    model = lc.train_local_cnp(lc.rows_of(eps, skip_start=lc.SIM_STARTUP_S),
                               lc.LocalRecipe(n_iters=1500), seed=0)
    rows = lc.rows_of(eps).X  # whole runs, as the book's detectors
    rnd = failure.trained_detector("rnd", "quick", rows=rows, cache_dir=None, progress=False)

    def variant(monitor_only):
        def make(env):
            return NavigationPipeline(
                StraightPlanner(), lc.LocalCNPController.for_env(env, model), detector=rnd,
                fallback=SFMController.for_env(env),
                hysteresis=Hysteresis(rnd.threshold, rnd.threshold / 2, 10),
                monitor_only=monitor_only)
        return make

    suite = scenarios.book_suite("cluttered_50.json")[:20]
    return px.figure_3_15({"no FP": variant(True), "RND": variant(False)}, suite)


def test_rnd_failure_prediction_prevents_collisions_in_clutter(figure_3_15_reduced):
    bare = figure_3_15_reduced["no FP"]["summary"]
    safe = figure_3_15_reduced["RND"]["summary"]
    assert bare["collisions"] >= 5, f"the local CNP alone collided only {bare['collisions']}/20"
    assert bare["warned_collisions"] >= bare["collisions"] - 1, (
        "the RND no longer flags the collisions in advance: "
        f"{bare['warned_collisions']} of {bare['collisions']}")
    assert safe["collisions"] <= 1, f"with RND the pipeline collided {safe['collisions']}/20"
    assert safe["collisions"] <= bare["collisions"] - 4
    # the fallback really drove, and control came back (not an SFM run in disguise)
    rows = figure_3_15_reduced["RND"]["rows"]
    frac = np.mean([r["fallback_fraction"] for r in rows])
    assert 0.01 < frac < 0.7, f"fallback share {frac:.2f}"
    assert any(r["switches"] >= 2 for r in rows)
