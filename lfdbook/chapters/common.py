"""What the chapters share: Chapter 4's network recipe and scoring, Chapter 5's periodic models.

Chapter modules import each other only through this module.

Chapter 4 (:mod:`lfdbook.chapters.cnep_benchmarks`, ``cnep_from_scratch``, ``baxter_obstacle``,
``expert_count``)
    The thesis' synthetic sizes (:data:`ENCODER_WIDTHS`, :data:`LATENT_DIM`,
    :data:`EXPERT_WIDTHS`), the positional phase (:func:`phase_for`), the CNEP of each Table 4.2
    variant (:func:`make_cnep`, :data:`VARIANT_WEIGHTS`), the width of the parameter-matched
    CNMP (:func:`matched_cnmp_width`), the gate per mode (:func:`mode_gates`) and the via-point
    scores of a network (:func:`score_model`).
Chapter 5 (``pemp_from_scratch``, ``adroit_hammer``, ``ur10_bottle``, ``ur10_real``)
    PEMP and CNMP of the periodic experiments (:func:`make_periodic_model`, :data:`MODEL_SIZES`,
    :data:`PERIODIC_PE_DIM`); the UR10 chapters' training on all seven columns with the
    beta-NLL (:func:`train_periodic`, :data:`UR10_RECIPE`, :data:`UR10_NLL_BETA`), their grid
    over seeds (:func:`train_periodic_grid`), the start-conditioned predictions
    (:func:`start_predictions`) and the test over seeds (:func:`compare_over_seeds`).
"""

from __future__ import annotations

import time

import numpy as np

from lfdbook.data.demonstrations import Demonstrations, Normaliser
from lfdbook.evaluation import protocols
from lfdbook.models.cnep import CNEP, LossWeights
from lfdbook.models.cnp import CNMP
from lfdbook.models.pemp import PEMP
from lfdbook.models.phases import PositionalEncoding, step_index_scale
from lfdbook.models.sizing import n_params, one_layer_width
from lfdbook.seeding import check_seed, seed_everything
from lfdbook.training import cosine_schedule, fit
from lfdbook.validation import check_positive_int

__all__ = ["ENCODER_WIDTHS", "EXPERT_WIDTHS", "LATENT_DIM", "MODEL_SIZES", "PERIODIC_PE_DIM",
           "PE_DIM", "UR10_NLL_BETA", "UR10_RECIPE", "VARIANT_WEIGHTS", "compare_over_seeds",
           "make_cnep", "make_periodic_model", "matched_cnmp_width", "mode_gates", "phase_for",
           "score_model", "start_predictions", "train_periodic", "train_periodic_grid"]

# -- Chapter 4: the synthetic benchmarks' networks ---------------------------------------------
#: Positional-encoding features of every Chapter 4 network (frequencies scaled by 0.2).
PE_DIM = 16
#: Encoder, latent and expert sizes of the thesis' synthetic runs.
ENCODER_WIDTHS = (128,)
LATENT_DIM = 128
EXPERT_WIDTHS = (128,)


#: Loss weights of the Table 4.2 variants, relative to the author's (before rescaling by K).
VARIANT_WEIGHTS = {
    "CNEP": LossWeights(),
    "CNEP-Uni": LossWeights(batch=0.0),
    "CNEP-UnSpec": LossWeights(ind=0.0),
    "CNEP-Rec": LossWeights(batch=0.0, ind=0.0),
}

def phase_for(n_steps: int) -> PositionalEncoding:
    """The positional encoding of Chapter 4's networks (:data:`PE_DIM` features, step-index
    scale of ``n_steps``)."""
    return PositionalEncoding(PE_DIM, step_index_scale(n_steps))


def make_cnep(n_experts: int, n_steps: int, variant: str = "CNEP",
              weights: LossWeights | None = None) -> CNEP:
    """A CNEP of the thesis' synthetic sizes with ``variant``'s loss weights (or ``weights``,
    e.g. coefficients found by a search, instead)."""
    if variant not in VARIANT_WEIGHTS:
        raise ValueError(f"variant must be one of {sorted(VARIANT_WEIGHTS)}, got {variant!r}")
    if weights is not None and not isinstance(weights, LossWeights):
        raise TypeError(f"weights must be a LossWeights or None, got {type(weights).__name__}")
    return CNEP(d_y=1, n_experts=check_positive_int("n_experts", n_experts),
                encoder_widths=ENCODER_WIDTHS, latent_dim=LATENT_DIM,
                decoder_widths=EXPERT_WIDTHS, phase=phase_for(n_steps),
                loss_weights=VARIANT_WEIGHTS[variant] if weights is None else weights)


def matched_cnmp_width(n_experts: int, n_steps: int) -> int:
    """The query-network width of a CNMP with as many parameters as a K-expert CNEP.

    Both share the encoder; a one-hidden-layer query network of width ``h`` on ``D`` inputs
    with two outputs has ``(D + 3) h + 2`` parameters, so ``h`` is the nearest integer to the
    CNEP's gate-plus-experts count minus 2, over ``D + 3``.
    """
    cnep = make_cnep(n_experts, n_steps)
    rest = n_params(cnep.gate) + n_params(cnep.experts)
    return one_layer_width(rest, LATENT_DIM + PE_DIM, 2)


def score_model(model, train, tests, *, mode: str | None = None) -> dict:
    """Per-test ``mad`` and ``mse`` of a network on the via-point ``tests`` (lists)."""
    if mode is None:
        predict = lambda ot, oy, qt: model.predict(ot, oy, qt).mean  # noqa: E731
    else:
        predict = lambda ot, oy, qt: model.predict(ot, oy, qt, mode=mode).mean  # noqa: E731
    res = protocols.evaluate_via_point_tests(predict, train, tests)
    return {"mad": res["mad"].tolist(), "mse": res["mse"].tolist()}


def mode_gates(model: CNEP, demos, *, n_obs: int = 3, seed: int = 11) -> np.ndarray:
    """Mean gate probabilities per mode, given ``n_obs`` random points of each demonstration.

    Returns ``(n_modes, K)``: row ``c`` is the average gate of the demonstrations labelled ``c``.
    """
    rng = np.random.default_rng(seed)
    idx = np.stack([np.sort(rng.choice(demos.n_steps, n_obs, replace=False))
                    for _ in range(demos.n_demos)])
    rows = np.arange(demos.n_demos)[:, None]
    gate = model.predict(demos.t[idx], demos.Y[rows, idx], demos.t[idx[:, :1]]).gate
    labels = demos.labels
    return np.stack([gate[labels == c].mean(axis=0) for c in np.unique(labels)])


# -- Chapter 5: the periodic experiments' networks ----------------------------------------------
#: Network sizes: (encoder hidden widths, latent size, decoder hidden widths).
MODEL_SIZES = {
    "thesis": ((256, 256), 256, (256, 256)),
    "author": ((256,), 256, (256,)),  # the thesis author's code: one hidden layer of 256
    "medium": ((128, 128), 128, (128, 128)),
    "small": ((64, 64), 64, (64, 64)),
}

#: Dimension of the positional encoding (the author's 27, step-index scale 0.2).
PERIODIC_PE_DIM = 27


def make_periodic_model(kind: str, size: str = "thesis", n_steps: int = 1200, *, d_y: int = 1,
                        d_gamma: int = 1, freq_scale: float = 0.2, nll_beta: float = 0.0):
    """PEMP (positional encoding of the step index) or CNMP (linear time), both with g.

    The defaults are Section 5.3.1's (one output, the frequency context, the author's 0.2
    scale, the plain NLL); Chapters 5b and 5c change ``d_y``, ``d_gamma``, ``freq_scale`` and
    ``nll_beta`` (:func:`lfdbook.models.cnp.beta_nll`).
    """
    if size not in MODEL_SIZES:
        raise ValueError(f"size must be one of {sorted(MODEL_SIZES)}, got {size!r}")
    enc, latent, dec = MODEL_SIZES[size]
    sizes = dict(d_y=check_positive_int("d_y", d_y), d_gamma=d_gamma, encoder_widths=enc,
                 latent_dim=latent, decoder_widths=dec, nll_beta=nll_beta)
    if kind == "PEMP":
        return PEMP(**sizes, pe_dim=PERIODIC_PE_DIM,
                    pe_scale=step_index_scale(n_steps, freq_scale))
    if kind == "CNMP":
        return CNMP(**sizes)
    raise ValueError(f"kind must be 'PEMP' or 'CNMP', got {kind!r}")


# -- Chapter 5c/5d: the UR10 networks on all seven columns --------------------------------------
#: The loss of both UR10 networks: the beta-NLL of Seitzer et al. (2022) with beta = 1
#: (:func:`lfdbook.models.cnp.beta_nll`).  With the thesis' plain NLL (beta = 0) the (nearly)
#: constant held-joint columns get std at the floor and mean gradients ~ 1/std^2, which swamp
#: the shared weights; the networks then hardly learn wrist 3 (shown in notebook 05c).
UR10_NLL_BETA = 1.0

#: Training recipe of both UR10 networks (Adam at 1e-3, as in
#: :mod:`lfdbook.chapters.pemp_from_scratch`).
UR10_RECIPE = {"batch_size": 16, "n_max": 20, "m_max": 100, "lr": 1e-3}


def train_periodic(kind: str, train: Demonstrations, *, n_iters: int, size: str = "medium",
                   seed: int = 0, log_every: int = 25, progress: bool = False,
                   nll_beta: float = UR10_NLL_BETA, cosine: bool = True, snapshot=None,
                   snapshot_every: int = 0, **recipe) -> dict:
    """Train one PEMP or CNMP (:func:`make_periodic_model`) on the normalised ``train``.

    Returns ``kind, model, history, wall_s, n_params`` and ``snapshots``.  The initial weights
    and the batch sampler are seeded with ``seed``; ``recipe`` overrides :data:`UR10_RECIPE`
    (the batch size is capped at the number of demonstrations); ``cosine`` decays the learning
    rate along :func:`lfdbook.training.cosine_schedule`.  With ``snapshot`` (a function of the
    model) and ``snapshot_every > 0``, ``snapshots`` maps the iteration to ``snapshot(model)``
    every ``snapshot_every`` iterations (the model in eval mode meanwhile): the predictions
    *during* training of the thesis' Figure 5.9.
    """
    if not isinstance(train, Demonstrations):
        raise TypeError(f"train must be Demonstrations, got {type(train).__name__}")
    unknown = set(recipe) - set(UR10_RECIPE)
    if unknown:
        raise ValueError(f"unknown recipe settings {sorted(unknown)}; expected some of "
                         f"{sorted(UR10_RECIPE)}")
    n_iters = check_positive_int("n_iters", n_iters)
    snapshot_every = check_positive_int("snapshot_every", snapshot_every, minimum=0)
    if snapshot is not None and not callable(snapshot):
        raise TypeError(f"snapshot must be a function of the model, got {snapshot!r}")
    seed_everything(check_seed(seed))
    model = make_periodic_model(kind, size, train.n_steps, d_y=train.d_y,
                                d_gamma=max(train.d_gamma, 1), nll_beta=nll_beta)
    settings = dict(UR10_RECIPE, **recipe)
    settings["batch_size"] = min(settings["batch_size"], train.n_demos)
    snapshots = {}

    def take(i, net, _history):
        net.eval()
        snapshots[int(i)] = snapshot(net)
        net.train()
        return False

    use = snapshot is not None and snapshot_every > 0
    start = time.perf_counter()
    history = fit(model, train, None, n_iters=n_iters, seed=seed, log_every=log_every,
                  progress=progress, lr_schedule=cosine_schedule() if cosine else None,
                  callback=take if use else None, callback_every=max(snapshot_every, 1),
                  **settings)
    model.eval()
    return {"kind": kind, "model": model, "history": history,
            "wall_s": time.perf_counter() - start, "n_params": n_params(model),
            "snapshots": snapshots}


def _periodic_job(job: tuple) -> dict:
    """One training of :func:`train_periodic_grid` (top level, so that it pickles)."""
    kind, train, seed, kwargs = job
    return train_periodic(kind, train, seed=seed, **kwargs)


def train_periodic_grid(train: Demonstrations, kinds, seeds, *, processes: int = 1,
                        **kwargs) -> dict:
    """:func:`train_periodic` for every kind and seed through :func:`lfdbook.runner.run_jobs`.

    Returns ``{(seed, kind): run}``; ``kwargs`` go to :func:`train_periodic` (``n_iters`` is
    required).  ``processes=1`` (default) trains in this process, one job after the other.
    """
    from lfdbook.runner import run_jobs

    kinds = [str(k) for k in kinds]
    seeds = [check_seed(s) for s in seeds]
    if not kinds or not seeds:
        raise ValueError("kinds and seeds must be non-empty")
    jobs = [(k, train, s, kwargs) for s in seeds for k in kinds]
    runs = run_jobs(_periodic_job, jobs, processes=processes, desc="trainings", progress=False)
    return {(job[2], job[0]): run for job, run in zip(jobs, runs, strict=True)}


def start_predictions(model, test: Demonstrations, normaliser: Normaliser,
                      obs_steps=(0,)) -> np.ndarray:
    """Predicted mean trajectories ``(n_test, n_steps, d_y)`` in physical units.

    Each demonstration of ``test`` (physical units) is observed at the step indices
    ``obs_steps`` (default: only its start point, normalised with ``normaliser``) and its
    context; the model is queried at every step and predicts every column.
    """
    if not isinstance(test, Demonstrations):
        raise TypeError(f"test must be Demonstrations, got {type(test).__name__}")
    steps = np.asarray(obs_steps, int)
    if steps.ndim != 1 or steps.size == 0:
        raise ValueError("obs_steps must be a non-empty list of step indices")
    if steps.min() < 0 or steps.max() >= test.n_steps:
        raise ValueError(f"obs_steps must lie in 0..{test.n_steps - 1}")
    if getattr(model, "d_y", None) != test.d_y:
        raise ValueError(f"model must output the {test.d_y} columns of the data set, got "
                         f"{getattr(model, 'd_y', None)}")
    y = normaliser.transform(test.Y[:, steps])
    b = test.n_demos
    pred = model.predict(np.tile(test.t[steps], (b, 1)), y, np.tile(test.t, (b, 1)),
                         context=test.context)
    return normaliser.inverse(pred.mean)


def compare_over_seeds(per_seed: dict, a: str = "PEMP", b: str = "CNMP") -> dict:
    """Is ``a``'s held-out error lower than ``b``'s over the training seeds?

    ``per_seed`` maps a method to a list (one entry per seed; a ProMP has one) of per-test
    errors on the same held-out tests.  Returns
    :func:`lfdbook.evaluation.stats.compare_methods` (one-sided Welch's t-test on the per-seed
    means, ``None`` unless both have two seeds or more; one-sided Wilcoxon signed-rank test
    over the tests averaged over seeds) plus ``per_seed``, each method's per-seed means.
    """
    from lfdbook.evaluation.stats import compare_methods

    for kind in (a, b):
        if kind not in per_seed or not per_seed[kind]:
            raise ValueError(f"per_seed needs per-test errors of {kind!r}")
    out = compare_methods(per_seed[a], per_seed[b])
    out["per_seed"] = {k: [float(np.mean(x)) for x in v] for k, v in per_seed.items()}
    return out
