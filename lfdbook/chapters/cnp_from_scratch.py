"""Shared experiment set-ups, so that notebooks, tests and benchmarks use the same data.

For now: the thesis' bimodal set with its 50 via-point tests, the parameter-matched models, and
:func:`run_bimodal`, which trains one of them and scores it with the Table 4.1 protocol (used by
notebook 02, ``benchmarks/`` and ``tests/test_cnep_effect.py``).  The chapter issues add one
function per thesis table or figure here, returning tidy results for the notebooks and the report.

Two findings shape the defaults (evidence: ``benchmarks/bimodal_phase_study.py`` and notebook 02):

* With the thesis' **linear time** input, neither CNEP nor CNMP at the thesis' sizes learns the
  bimodal set within CPU minutes (via-point error 0.6-0.8 after 20k-45k iterations; the author
  ran millions of iterations on a GPU).  The **positional-encoding phase** of PEMP (Eq. 5.1)
  learns it in seconds, so the quick comparisons use it for *both* models.
* CNEP's gate has a bad local optimum when every trajectory in a batch gets its own context
  times and size: it can balance the experts by *context size* instead of by mode, and the
  2-point via-point contexts then all go to one expert.  Drawing one set of times per batch
  (``shared_times=True``) leaves only the values to split on; the gate then routes by mode.
"""

from __future__ import annotations

import time

import numpy as np

from lfdbook.data import synthetic
from lfdbook.evaluation import protocols
from lfdbook.models.cnep import CNEP
from lfdbook.models.cnp import CNMP
from lfdbook.models.phases import PositionalEncoding, step_index_scale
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


#: Dimension of the positional-encoding phase used on the bimodal set (step-index scale 0.2).
BIMODAL_PE_DIM = 16


def bimodal_phase(phase: str):
    """``"linear"`` (the thesis' time input) or ``"positional"`` (Eq. 5.1 over the 200 steps)."""
    if phase == "linear":
        return None
    if phase == "positional":
        return PositionalEncoding(BIMODAL_PE_DIM, step_index_scale(200))
    raise ValueError(f"phase must be 'linear' or 'positional', got {phase!r}")


def make_bimodal_model(kind: str, n_experts: int = 2, phase: str = "linear"):
    """The thesis' bimodal sizes: CNEP with one hidden layer of 128 in the encoder and in each
    expert (50,950 parameters for K = 2, the author's "~51k"), or a CNMP widened to match
    (one hidden layer of 258 in the query network: 50,954).  With ``phase="positional"`` both
    take 16 encoding features instead of ``t`` (56,710 and 56,744 parameters)."""
    if kind == "CNEP":
        return CNEP(d_y=1, n_experts=n_experts, encoder_widths=(128,), latent_dim=128,
                    decoder_widths=(128,), phase=bimodal_phase(phase))
    if kind == "CNMP":
        return CNMP(d_y=1, encoder_widths=(128,), latent_dim=128, decoder_widths=(258,),
                    phase=bimodal_phase(phase))
    raise ValueError(f"kind must be 'CNEP' or 'CNMP', got {kind!r}")


def score_bimodal(model, train, val, tests, *, routing_seed: int = 7) -> dict:
    """Table 4.1 protocol scores of a trained model (and, for CNEP, its routing accuracy)."""
    res = protocols.evaluate_via_point_tests(
        lambda ot, oy, qt: model.predict(ot, oy, qt).mean, train, tests)
    out = {"mad": float(res["mad"].mean()), "mse": float(res["mse"].mean()),
           "mad_per_test": res["mad"]}
    if isinstance(model, CNEP):
        out["routing"] = protocols.routing_accuracy(
            model, val, n_obs=3, rng=np.random.default_rng(routing_seed))[0]
    return out


def run_bimodal(kind: str, *, n_iters: int, seed: int = 0, phase: str = "positional",
                shared_times: bool | None = None, progress: bool = False, **recipe) -> dict:
    """Train one bimodal model with the thesis recipe (overridable) and score it.

    ``shared_times`` defaults to True for CNEP (the gate needs it, see the module doc) and False
    for CNMP (its faster setting: 0.04 instead of 0.12 after 15k iterations here), so each
    model gets its better sampler.  Returns the scores of :func:`score_bimodal` plus ``model``,
    ``wall_s`` (training time) and the settings.
    """
    if shared_times is None:
        shared_times = kind == "CNEP"
    train, val, tests = bimodal_setup()
    seed_everything(seed)
    model = make_bimodal_model(kind, phase=phase)
    settings = dict(THESIS_BIMODAL_RECIPE, **recipe)
    start = time.perf_counter()
    fit(model, train, None, n_iters=n_iters, seed=seed, shared_times=shared_times,
        progress=progress, **settings)
    wall = time.perf_counter() - start
    return {"kind": kind, "phase": phase, "seed": seed, "n_iters": n_iters,
            "shared_times": shared_times, "wall_s": wall, "model": model,
            **score_bimodal(model, train, val, tests)}


def _run_bimodal_scores(args) -> dict:
    """Worker for :func:`compare_bimodal`: one training, scores only."""
    kind, n_iters, seed, phase = args
    run = run_bimodal(kind, n_iters=n_iters, seed=seed, phase=phase)
    run.pop("model")
    run["mad_per_test"] = run["mad_per_test"].tolist()
    return run


def compare_bimodal(n_iters: int, seeds=(0, 1, 2), *, kinds=("CNEP", "CNMP"),
                    phase: str = "positional", processes: int = 2) -> list[dict]:
    """Train every (kind, seed) pair with :func:`run_bimodal` and return their scores.

    The runs go to ``processes`` worker processes with one thread each: at the thesis' batch
    size a step is mostly framework overhead, so two one-thread trainings side by side finish in
    about the time of one two-thread training (:func:`lfdbook.runner.run_jobs`).
    """
    from lfdbook.runner import run_jobs

    jobs = [(kind, n_iters, seed, phase) for seed in seeds for kind in kinds]
    return run_jobs(_run_bimodal_scores, jobs, processes=max(1, processes), desc="trainings",
                    progress=False)
