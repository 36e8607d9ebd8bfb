"""What the chapters share: Chapter 4's network recipe and scoring, Chapter 5's periodic models.

Chapter modules import each other only through this module.

Chapter 4 (:mod:`lfdbook.chapters.cnep_benchmarks`, ``cnep_from_scratch``, ``baxter_obstacle``,
``expert_count``)
    The thesis' synthetic sizes (:data:`ENCODER_WIDTHS`, :data:`LATENT_DIM`,
    :data:`EXPERT_WIDTHS`), the positional phase (:func:`phase_for`), the CNEP of each Table 4.2
    variant (:func:`make_cnep`, :data:`VARIANT_WEIGHTS`), the width of the parameter-matched
    CNMP (:func:`matched_cnmp_width`), the gate per mode (:func:`mode_gates`) and the via-point
    scores of a network (:func:`score_model`).
Chapter 5 (``pemp_from_scratch``, ``adroit_hammer``, ``ur10_bottle``)
    PEMP and CNMP of the periodic experiments (:func:`make_periodic_model`, :data:`MODEL_SIZES`,
    :data:`PERIODIC_PE_DIM`).
"""

from __future__ import annotations

import numpy as np

from lfdbook.evaluation import protocols
from lfdbook.models.cnep import CNEP, LossWeights
from lfdbook.models.cnp import CNMP
from lfdbook.models.pemp import PEMP
from lfdbook.models.phases import PositionalEncoding, step_index_scale
from lfdbook.models.sizing import n_params, one_layer_width
from lfdbook.validation import check_positive_int

__all__ = ["ENCODER_WIDTHS", "EXPERT_WIDTHS", "LATENT_DIM", "MODEL_SIZES", "PERIODIC_PE_DIM",
           "PE_DIM", "VARIANT_WEIGHTS", "make_cnep", "make_periodic_model", "matched_cnmp_width",
           "mode_gates", "phase_for", "score_model"]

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
