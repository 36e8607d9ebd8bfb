"""Regression checks of Chapter 5c/5d's claim: PEMP models wrist 3 better than CNMP.

Both tests train CNMP and PEMP exactly as notebooks 05c and 05d do (the chapters' grid
functions on all seven columns, the beta-NLL, Adam at 1e-3 with the cosine decay,
n_max = 20, m_max = 100, medium networks), only shorter and on less data, and score them with
the chapters' held-out wrist-3 error (conditioned on the start point and ``g``).

After such a short training CNMP has not yet left the flat prediction at the mean angle (its
error equals the flat error to within 2 %), while PEMP has already learnt most of the wrist's
rhythm; in the notebooks' ``full`` runs CNMP does leave it (simulation: 0.062 against 0.0020
rad^2) but stays well behind.  The bands fail when PEMP loses its advantage: when its error is
no longer a fraction of CNMP's or no longer below it on (almost) every held-out test.

Seeds below vary the data (the simulated demonstrations' ``data_seed``, the real recordings'
``split_seed``) and the training seed together, as the notebooks' ``SEED`` does; the tests run
seed 0.  The tables in the tests' docstrings were measured on the book's 2-core machine with one
torch thread by running these tests with ``SEED`` changed to 0..4
(``OMP_NUM_THREADS=1 python -m pytest -s -p no:xdist tests/test_ur10_effect.py``; each test
prints :func:`lfdbook.chapters.common.compare_over_seeds`' result): the mean held-out wrist-3
MSE (rad^2) of PEMP and CNMP, their ratio and the held-out tests where PEMP's error is lower.
"""

from __future__ import annotations

import pytest
import torch

from lfdbook.chapters import common

torch.set_num_threads(1)

SEED = 0


def test_pemp_models_wrist3_better_than_cnmp_in_simulation():
    """Simulation (05c): 8 demonstrations of 200 steps (4 train, one held out per cycle
    count c = 3..6), 1200 iterations (the batch is capped at the 4 training demonstrations).

    ======  =======  =======  =====  =========
    seed    PEMP     CNMP     ratio  tests won
    ======  =======  =======  =====  =========
    0       0.0712   0.1686   0.422  4/4
    1       0.0555   0.1611   0.344  4/4
    2       0.0914   0.1690   0.541  4/4
    3       0.0748   0.1603   0.467  4/4
    4       0.0699   0.1645   0.425  4/4
    ======  =======  =======  =====  =========

    (flat prediction 0.159-0.168; PEMP's worst held-out demonstration 0.116, CNMP's best
    0.151.  At 1500 iterations the ratios were 0.23-0.41 but the test took over 20 s of CPU;
    at 1000, seeds 0 and 1 of the training with data seed 0 gave 0.44 and 0.52.)  Band: ratio
    < 0.75 (worst seed 0.541) and PEMP lower on at least 3 of the 4 held-out demonstrations
    (every seed: 4 of 4; with four tests a one-sided Wilcoxon cannot go below p = 0.0625, so
    it is not used here).
    """
    pytest.importorskip("mujoco")
    from lfdbook.chapters import ur10_bottle as ux

    data = ux.ur10_dataset(8, 200, data_seed=SEED)
    grid = ux.train_grid(data, ("CNMP", "PEMP"), [SEED], n_iters=1200, size="medium")
    per_seed = {kind: [ux.heldout_wrist3_mse(ux.heldout_predictions(grid[(SEED, kind)]["model"],
                                                                     data), data)]
                for kind in ("PEMP", "CNMP")}
    res = ux.over_seeds(per_seed)
    print("simulated UR10, held-out wrist-3 MSE:", res)
    assert res["ratio"] < 0.75, res
    assert res["tests_won"] >= 0.75, res


def test_pemp_models_wrist3_better_than_cnmp_on_the_real_recordings():
    """Real UR10 (05d): the 24 recordings' turning phases at 200 steps (16 train, 8 held out,
    two per turn count), 1000 iterations with batches of 8 recordings (the chapter's 16 cost
    twice the time per iteration).

    ======  =======  =======  =====  =========
    seed    PEMP     CNMP     ratio  tests won
    ======  =======  =======  =====  =========
    0       0.0839   0.2701   0.310  8/8
    1       0.0524   0.2714   0.193  8/8
    2       0.0469   0.2704   0.173  8/8
    3       0.0748   0.2705   0.276  8/8
    4       0.0675   0.2707   0.249  8/8
    ======  =======  =======  =====  =========

    (flat prediction 0.270; with 800 iterations the ratios were 0.32-0.42, with 500 and
    batches of 16 0.54-0.73.)  Band: ratio < 0.5 (worst seed 0.310) and the one-sided
    Wilcoxon signed-rank test over the 8 held-out recordings at alpha = 0.05 (8 of 8 won
    gives p = 0.0039, the ``full`` run's value; it fails once PEMP loses on two recordings by
    more than small margins).
    """
    from lfdbook.chapters import ur10_real as ur

    data = ur.real_dataset(200, split_seed=SEED)
    grid = common.train_periodic_grid(data.train, ("CNMP", "PEMP"), [SEED], n_iters=1000,
                                      size="medium", batch_size=8)
    per_seed = {kind: [ur.heldout_errors(ur.network_predictions(grid[(SEED, kind)]["model"],
                                                                data), data)["wrist3"]]
                for kind in ("PEMP", "CNMP")}
    res = common.compare_over_seeds(per_seed)
    print("real UR10, held-out wrist-3 MSE:", res)
    assert res["ratio"] < 0.5, res
    assert res["wilcoxon_p"] < 0.05, res
