"""Regression check for Chapter 5b's learning effects, on the chapter's own data and code.

Full 26-D trainings take minutes, so this check trains on three of the 26 action columns
(arm pitch, arm yaw and wrist swing: the height and the swing) from 20 demonstrations, for
1500 iterations each, and compares the wrist swing's RMSE over the swing phase (in action
units) of the conditioned predictions with the expert's plans on 12 test episodes.

Measured on this machine (seed 0, 1 thread): PEMP with the beta-NLL 0.045, CNMP with the
beta-NLL 0.471, PEMP with the plain NLL 0.402; the swing's own spread is 0.47, so the last two
are nearly flat.  (At 600 iterations the three were 0.32, 0.49 and 0.45: PEMP needs the
iterations.)  The bands fail if PEMP stops beating CNMP by a wide margin or the beta-NLL stops
mattering.
"""

import numpy as np
import pytest
import torch

from lfdbook.chapters import adroit_hammer as ax
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.models.cnp import CNMP
from lfdbook.models.pemp import PEMP
from lfdbook.models.phases import step_index_scale
from lfdbook.seeding import seed_everything
from lfdbook.sim import adroit
from lfdbook.training import cosine_schedule, fit

COLUMNS = [0, 1, 2]
N_ITERS = 1500


def _swing_rmse(kind, nll_beta, train, episodes, env):
    seed_everything(0)
    sizes = dict(d_y=len(COLUMNS), d_gamma=2, encoder_widths=(128, 128), latent_dim=128,
                 decoder_widths=(128, 128), nll_beta=nll_beta)
    model = (PEMP(**sizes, pe_dim=27, pe_scale=step_index_scale(200, ax.PE_FREQ_SCALE))
             if kind == "PEMP" else CNMP(**sizes))
    fit(model, train, None, n_iters=N_ITERS, seed=0, lr_schedule=cosine_schedule(),
        progress=False, **ax.RECIPE)
    t = np.linspace(0, 1, 200)
    plans = np.zeros((len(episodes["context"]), 200, 26))
    for i, c in enumerate(episodes["context"]):
        plans[i][:, COLUMNS] = model.predict(np.zeros(1), train.Y[0, :1], t, context=c).mean
    return ax.swing_rmse(env, plans, episodes)[COLUMNS]


@pytest.fixture(scope="module")
def setting():
    torch.set_num_threads(1)
    env = adroit.make_env()
    demos = adroit.record_demonstrations(5, seed=0, env=env)
    train = Demonstrations(demos.actions[:, :, COLUMNS], context=demos.context)
    return env, train, ax.test_episodes(12, seed=0, env=env)


def test_pemp_learns_the_swing_that_cnmp_and_the_plain_nll_miss(setting):
    env, train, episodes = setting
    pemp = _swing_rmse("PEMP", 1.0, train, episodes, env)
    cnmp = _swing_rmse("CNMP", 1.0, train, episodes, env)
    plain = _swing_rmse("PEMP", 0.0, train, episodes, env)
    print("swing RMSE (pitch, yaw, wrist): PEMP", pemp.round(3), "CNMP", cnmp.round(3),
          "PEMP plain NLL", plain.round(3))
    assert pemp[2] < 0.15
    assert pemp[2] < 0.35 * cnmp[2]
    assert pemp[2] < 0.35 * plain[2]
