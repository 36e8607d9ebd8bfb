"""Shared experiment set-ups, so that notebooks, tests and benchmarks use the same data.

For now: the thesis' bimodal set with its 50 via-point tests and the parameter-matched models
(used by ``benchmarks/`` and ``tests/test_protocols.py``).  The chapter issues add one function
per thesis table or figure here, returning tidy results for the notebooks and the report.
"""

from __future__ import annotations

import numpy as np

from lfdbook import protocols, synthetic
from lfdbook.cnep import CNEP
from lfdbook.cnp import CNMP

#: The thesis' training recipe for the bimodal set (Section 4.4.3; author's code).
THESIS_BIMODAL_RECIPE = {"batch_size": 32, "n_max": 10, "m_max": 10, "lr": 3e-4}


def bimodal_setup(data_seed: int = 0, test_seed: int = 1, n_tests: int = 50):
    """The bimodal set (160 trajectories, 128 train / 32 validation) and its 50 via-point tests."""
    demos = synthetic.bimodal_sinusoids(80, 200, rng=np.random.default_rng(data_seed))
    train, val = demos.split(0.2, seed=data_seed)
    tests = protocols.via_point_tests(train, synthetic.bimodal_mode_means(train.t), n_tests,
                                      rng=np.random.default_rng(test_seed))
    return train, val, tests


def make_bimodal_model(kind: str, n_experts: int = 2):
    """The thesis' bimodal sizes: CNEP with one hidden layer of 128 in the encoder and in each
    expert (50,950 parameters for K = 2, the author's "~51k"), or a CNMP widened to match."""
    if kind == "CNEP":
        return CNEP(d_y=1, n_experts=n_experts, encoder_widths=(128,), latent_dim=128,
                    decoder_widths=(128,))
    if kind == "CNMP":
        # one hidden layer of 258 in the query network: 50,954 parameters, as many as CNEP-2
        return CNMP(d_y=1, encoder_widths=(128,), latent_dim=128, decoder_widths=(258,))
    raise ValueError(f"kind must be 'CNEP' or 'CNMP', got {kind!r}")
