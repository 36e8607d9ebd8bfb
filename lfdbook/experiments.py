"""Reproduced experiments: one function per claim, returning tidy results.

The notebooks, the tests and the reproduction report all call these functions, so a number in
the book and the check that guards it come from the same code.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from lfdbook import protocols, synthetic
from lfdbook.cnep import CNEP
from lfdbook.cnp import CNMP
from lfdbook.seeding import seed_everything
from lfdbook.training import fit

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


def bimodal_via_point_comparison(
    *,
    n_iters: int,
    seed: int = 0,
    recipe: dict | None = None,
    lr_schedule: Callable[[int, int], float] | None = None,
    kinds=("CNEP", "CNMP"),
    progress: bool = False,
) -> dict[str, dict[str, float]]:
    """Train each model on the bimodal set and score it with the Table 4.1 protocol.

    Returns ``{kind: {"mad", "mse", "routing", "wall_s", "params"}}``: the mean absolute
    deviation and MSE from the nearest training demonstration over the 50 via-point tests, and
    for CNEP the share of held-out trajectories (3 random observations) routed to the expert
    of their mode.
    """
    recipe = {**THESIS_BIMODAL_RECIPE, **(recipe or {})}
    train, val, tests = bimodal_setup()
    out = {}
    for kind in kinds:
        seed_everything(seed)
        model = make_bimodal_model(kind)
        start = time.perf_counter()
        fit(model, train, val, n_iters=n_iters, seed=seed, lr_schedule=lr_schedule,
            val_every=max(n_iters // 20, 1), progress=progress, **recipe)
        wall = time.perf_counter() - start
        res = protocols.evaluate_via_point_tests(
            lambda ot, oy, qt, m=model: m.predict(ot, oy, qt).mean, train, tests)
        row = {"mad": float(res["mad"].mean()), "mse": float(res["mse"].mean()),
               "wall_s": wall, "params": float(sum(p.numel() for p in model.parameters()))}
        if kind == "CNEP":
            row["routing"] = float(protocols.routing_accuracy(
                model, val, n_obs=3, rng=np.random.default_rng(seed + 7))[0])
        out[kind] = row
    return out
