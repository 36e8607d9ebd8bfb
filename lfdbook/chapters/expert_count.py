"""How many experts does a CNEP need?  Effective-expert measures and usage pruning.

The thesis sets the number of CNEP experts ``K`` by hand and names a dynamically adjustable
``K`` as future work (Sections 4.5 and 6.2).  This module supports a study of the simplest
answer: train a CNEP with more experts than there are modes, measure how many of them the
gate actually uses, and prune the rest.  Notebook ``06d_expert_count`` runs the study.

Data (:func:`mode_split`, :func:`mode_tests`, :func:`heldout_demos`)
    The multimodal sinusoid family of :mod:`lfdbook.data.synthetic` with 2, 3, 4, 5 and 6 modes,
    32 trajectories a mode, split and tested exactly like the Table 4.3 sets of
    :mod:`lfdbook.evaluation.cnep_protocol` (the 2-, 4- and 6-mode sets *are* those sets, with the
    same 50 saved tests).  A fresh, seeded draw of the same family gives held-out trajectories and
    held-out via-point tests on them.

Effective experts (:func:`batch_usage`, :func:`usage_perplexity`, :func:`experts_above`,
:func:`argmax_counts`, :func:`effective_experts`)
    From a gate matrix ``(B, K)``, one row per conditioned trajectory: the *usage* is the mean
    gate (the distribution whose entropy the batch-entropy loss term maximises); its
    perplexity ``exp(H)`` is an effective count that is ``K`` for uniform usage and 1 for a
    single expert; the number of experts whose usage is at least ``tau``; and the *win
    shares*, the fraction of trajectories for which each expert has the largest gate
    probability (the expert that answers under winner-take-all prediction).

Pruning (:func:`prune_experts`, :func:`keep_by_share`, :func:`merge_path`)
    Removing experts from a CNEP keeps its encoder, drops the pruned experts and their gate
    rows, so the softmax over the remaining logits is the old gate restricted to the kept
    experts and renormalised.  The kept experts compute exactly what they computed before, and
    every trajectory whose winner is kept gets the same winner-take-all prediction.  Two rules
    choose what to keep: rule 1 keeps the experts whose win share on validation tests is at
    least ``tau`` (:func:`keep_by_share`); rule 2 then removes, greedily, experts whose removal
    raises the validation error by at most a fraction ``tol`` (:func:`merge_path`,
    :func:`keep_after_merge`), which catches two experts sharing one mode.  ``tau`` and ``tol``
    are tuned on one set (:func:`choose_tau`, :func:`choose_tol`).

Experiments (:func:`train_cnep`, :func:`score`, :func:`run_trainings`)
    Trainings are specified by plain dicts and cached under ``build/cache/expert_count`` by a
    hash of the dict (checkpoints loaded with ``weights_only=True``).
"""

from __future__ import annotations

import functools
import numbers
from pathlib import Path

import numpy as np
import torch

from lfdbook import paths
from lfdbook.data import synthetic
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation import cnep_protocol
from lfdbook.evaluation.cnep_protocol import VAL_FRACTION, CNEPDataset
from lfdbook.evaluation.protocols import ViaPointTest, nearest_demo
from lfdbook.models.cnep import CNEP, LossWeights
from lfdbook.seeding import check_seed
from lfdbook.validation import (
    check_choice,
    check_fraction,
    check_positive_float,
    check_positive_int,
)

#: The mode counts of the study.
MODE_COUNTS = (2, 3, 4, 5, 6)
#: Experts of the over-complete CNEP (more than the largest mode count).
N_EXPERTS = 8
#: Fresh trajectories per mode of the held-out set, and its seed (apart from the data seeds).
HELDOUT_PER_MODE = 10
HELDOUT_SEED = 1000
#: Via-point tests on the held-out trajectories and on the validation split.
N_HELDOUT_TESTS = 60
N_VAL_TESTS = 40
VAL_TEST_SEED = 2

#: Where trained models are cached.
CACHE_DIR = paths.CACHE_DIR / "expert_count"
#: The modules whose source (with everything they import) keys the cache.
SOURCES = ("lfdbook.chapters.expert_count",)


# -- data -----------------------------------------------------------------------------------------
def check_n_modes(n_modes) -> int:
    """A mode count the multimodal family defines (1 to 6)."""
    n = check_positive_int("n_modes", n_modes)
    if n > len(synthetic.MULTIMODAL_MODES):
        raise ValueError(f"n_modes must be at most {len(synthetic.MULTIMODAL_MODES)}, got {n}")
    return n


def set_name(n_modes: int) -> str:
    """``"modes_<n>"``, the data set's name (as in
    :data:`lfdbook.evaluation.cnep_protocol.CNEP_DATASETS`)."""
    return f"modes_{check_n_modes(n_modes)}"


def mode_dataset(n_modes: int) -> CNEPDataset:
    """The seeded ``n_modes`` set: the registered Table 4.3 set where there is one, otherwise
    one built the same way (first ``n_modes`` modes, 32 trajectories each, data seed 0)."""
    name = set_name(n_modes)
    if name in cnep_protocol.CNEP_DATASETS:
        return cnep_protocol.CNEP_DATASETS[name]
    n = check_n_modes(n_modes)
    return CNEPDataset(
        name, lambda rng: synthetic.multimodal_sinusoids(n, 32, 200, rng=rng),
        lambda t: synthetic.multimodal_mode_means(t, n_modes=n),
        thesis="beyond the thesis: Table 4.3's family")


def mode_split(n_modes: int) -> tuple[Demonstrations, Demonstrations]:
    """``(train, validation)`` of the ``n_modes`` set, split like
    :func:`~lfdbook.evaluation.cnep_protocol.cnep_dataset` (one fifth of each mode for
    validation)."""
    spec = mode_dataset(n_modes)
    return spec().split(VAL_FRACTION, seed=spec.data_seed)


def heldout_demos(n_modes: int, n_per_mode: int = HELDOUT_PER_MODE) -> Demonstrations:
    """Fresh trajectories of the same family, never used in training or model selection."""
    n = check_n_modes(n_modes)
    rng = np.random.default_rng(HELDOUT_SEED + n)
    return synthetic.multimodal_sinusoids(n, check_positive_int("n_per_mode", n_per_mode), 200,
                                          rng=rng)


def pair_tests(demos: Demonstrations, mode_means, n_tests: int, *,
               rng: np.random.Generator) -> list[ViaPointTest]:
    """Via-point tests drawn as :func:`lfdbook.evaluation.cnep_protocol.make_tests` draws them
    (:func:`lfdbook.evaluation.cnep_protocol.draw_close_mode_tests`), after checking the inputs."""
    if not isinstance(demos, Demonstrations) or demos.labels is None:
        raise TypeError("demos must be labelled lfdbook.data.demonstrations.Demonstrations")
    n_tests = check_positive_int("n_tests", n_tests)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return cnep_protocol.draw_close_mode_tests(demos, np.asarray(mode_means, float), n_tests,
                                               rng=rng)


def mode_tests(n_modes: int, split: str = "train") -> list[ViaPointTest]:
    """The via-point tests of the ``n_modes`` set on one of its parts.

    ``"train"``: the protocol's 50 tests on the training trajectories (for 2, 4 and 6 modes the
    saved Table 4.3 tests; the other counts are drawn identically, test seed 1);
    ``"val"``: :data:`N_VAL_TESTS` on the validation split (seed 2), which the pruning rule
    reads; ``"heldout"``: :data:`N_HELDOUT_TESTS` on :func:`heldout_demos`.
    """
    spec = mode_dataset(n_modes)
    if split == "train":
        if spec.name in cnep_protocol.CNEP_DATASETS:
            return cnep_protocol.tests_for(spec.name)
        demos, n, seed = mode_split(n_modes)[0], cnep_protocol.N_TESTS, spec.test_seed
    elif split == "val":
        demos, n, seed = mode_split(n_modes)[1], N_VAL_TESTS, VAL_TEST_SEED
    elif split == "heldout":
        demos, n, seed = heldout_demos(n_modes), N_HELDOUT_TESTS, HELDOUT_SEED
    else:
        raise ValueError(f"split must be 'train', 'val' or 'heldout', got {split!r}")
    return pair_tests(demos, spec.mode_means(demos.t), n, rng=np.random.default_rng(seed))


def split_demos(n_modes: int, split: str) -> Demonstrations:
    """The trajectories the tests of ``split`` are drawn from (and scored against)."""
    if split == "train":
        return mode_split(n_modes)[0]
    if split == "val":
        return mode_split(n_modes)[1]
    if split == "heldout":
        return heldout_demos(n_modes)
    raise ValueError(f"split must be 'train', 'val' or 'heldout', got {split!r}")


# -- effective number of experts ------------------------------------------------------------------
def _gate_matrix(gate) -> np.ndarray:
    if isinstance(gate, torch.Tensor):
        gate = gate.detach().cpu().numpy()
    try:
        g = np.asarray(gate, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"gate must be a numeric (B, K) array, got {type(gate).__name__}") from None
    if g.ndim != 2 or g.shape[0] == 0 or g.shape[1] == 0:
        raise ValueError(f"gate must be a non-empty (B, K) array, got shape {g.shape}")
    if not np.all(np.isfinite(g)) or g.min() < 0:
        raise ValueError("gate must hold finite non-negative probabilities")
    if not np.allclose(g.sum(axis=1), 1.0, atol=1e-4):
        raise ValueError("every row of gate must sum to 1 (a softmax over experts)")
    return g


def _usage_vector(usage) -> np.ndarray:
    try:
        u = np.asarray(usage, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"usage must be a numeric (K,) array, got {type(usage).__name__}") \
            from None
    if u.ndim != 1 or u.size == 0:
        raise ValueError(f"usage must be a non-empty (K,) array, got shape {u.shape}")
    if not np.all(np.isfinite(u)) or u.min() < 0 or not np.isclose(u.sum(), 1.0, atol=1e-4):
        raise ValueError("usage must be non-negative and sum to 1")
    return u


def batch_usage(gate) -> np.ndarray:
    """The mean gate over a batch of conditioned trajectories: ``(B, K) -> (K,)``."""
    return _gate_matrix(gate).mean(axis=0)


def usage_perplexity(usage) -> float:
    """``exp(H(usage))``: ``K`` for uniform usage, 1 for one expert (``0 log 0 = 0``)."""
    u = _usage_vector(usage)
    nz = u[u > 0]
    return float(np.exp(-(nz * np.log(nz)).sum()))


def experts_above(usage, tau: float) -> int:
    """How many experts have usage (or win share) of at least ``tau``."""
    return int((_usage_vector(usage) >= check_fraction("tau", tau)).sum())


def argmax_counts(gate) -> np.ndarray:
    """For each expert, on how many trajectories it has the largest gate probability."""
    g = _gate_matrix(gate)
    return np.bincount(g.argmax(axis=1), minlength=g.shape[1])


def win_shares(gate) -> np.ndarray:
    """:func:`argmax_counts` as fractions of the batch."""
    counts = argmax_counts(gate)
    return counts / counts.sum()


def effective_experts(gate, tau: float) -> dict:
    """Every effective-expert measure of one gate matrix ``(B, K)``.

    ``usage`` (mean gate), ``usage_perplexity``, ``usage_above`` (experts with usage >= tau),
    ``win_shares``, ``win_perplexity``, ``winners`` (experts winning at least one trajectory)
    and ``winners_above`` (win share >= tau), plus the mean per-trajectory gate entropy
    ``ind_entropy`` (0 when every trajectory is assigned with certainty).
    """
    g = _gate_matrix(gate)
    tau = check_fraction("tau", tau)
    usage, shares = g.mean(axis=0), win_shares(g)
    with np.errstate(divide="ignore", invalid="ignore"):
        ind = -np.where(g > 0, g * np.log(g), 0.0).sum(axis=1).mean()
    return {"usage": usage, "usage_perplexity": usage_perplexity(usage),
            "usage_above": experts_above(usage, tau), "win_shares": shares,
            "win_perplexity": usage_perplexity(shares),
            "winners": int((shares > 0).sum()), "winners_above": experts_above(shares, tau),
            "ind_entropy": float(ind)}


# -- pruning --------------------------------------------------------------------------------------
def keep_by_share(shares, tau: float) -> np.ndarray:
    """The experts whose share (win share or usage) is at least ``tau``, in order.

    If none reaches ``tau``, the single largest is kept, so that a model always remains.
    """
    s = _usage_vector(shares)
    keep = np.flatnonzero(s >= check_fraction("tau", tau))
    return keep if len(keep) else np.array([int(s.argmax())])


def _check_keep(keep, n_experts: int) -> list[int]:
    if isinstance(keep, numbers.Integral) or isinstance(keep, str | bytes):
        raise TypeError("keep must be a sequence of expert indices")
    try:
        items = list(keep)
    except TypeError:
        raise TypeError(f"keep must be a sequence of expert indices, got {keep!r}") from None
    out = []
    for k in items:
        if isinstance(k, bool) or not isinstance(k, numbers.Integral):
            raise TypeError(f"keep must hold integers, got {k!r}")
        if not 0 <= int(k) < n_experts:
            raise ValueError(f"keep holds {int(k)}, outside 0..{n_experts - 1}")
        out.append(int(k))
    if not out:
        raise ValueError("keep is empty: keep at least one expert")
    if len(set(out)) != len(out):
        raise ValueError(f"keep repeats an expert: {out}")
    return sorted(out)


def prune_experts(model: CNEP, keep) -> CNEP:
    """A new CNEP with only the experts ``keep`` (and their gate rows) of ``model``.

    The encoder and the kept experts are copied unchanged; the gate's softmax over the kept
    logits is the old gate restricted to ``keep`` and renormalised.  The copy's loss weights
    are the base weights rescaled for its own number of experts (for fine-tuning).
    """
    from lfdbook.models.registry import build_model

    if not isinstance(model, CNEP):
        raise TypeError(f"model must be a CNEP, got {type(model).__name__}")
    keep = _check_keep(keep, model.n_experts)
    config = dict(model.config(), n_experts=len(keep))
    pruned = build_model(config)
    idx = torch.tensor(keep)
    state = {}
    for name, value in model.state_dict().items():
        if name.startswith("gate."):
            value = value[idx]
        elif name.startswith("experts."):
            value = value[idx]
        state[name] = value.clone()
    pruned.load_state_dict(state)
    return pruned.train(model.training)


# -- prediction and scores ------------------------------------------------------------------------
@torch.no_grad()
def conditioned_outputs(model: CNEP, tests: list[ViaPointTest], query_t) -> tuple:
    """Winner-take-all means ``(B, T)`` and gates ``(B, K)`` of ``model`` on ``tests``.

    All tests must have the same number of conditioning points (the protocol's: two), so that
    they are predicted as one batch.
    """
    if not isinstance(model, CNEP):
        raise TypeError(f"model must be a CNEP, got {type(model).__name__}")
    if not tests or not all(isinstance(s, ViaPointTest) for s in tests):
        raise TypeError("tests must be a non-empty list of "
                        "lfdbook.evaluation.protocols.ViaPointTest")
    if len({len(s.obs_t) for s in tests}) != 1:
        raise ValueError("all tests must have the same number of conditioning points")
    obs_t = np.stack([s.obs_t for s in tests])
    obs_y = np.stack([s.obs_y for s in tests])
    q = np.broadcast_to(np.asarray(query_t, float), (len(tests), len(query_t)))
    pred = model.predict(obs_t, obs_y, q)
    return pred.mean[..., 0], pred.gate


def score(model: CNEP, demos: Demonstrations, tests: list[ViaPointTest]) -> dict:
    """Per-test ``mad`` and ``mse`` against the nearest of ``demos`` (the Table 4.3 protocol,
    :func:`~lfdbook.evaluation.protocols.evaluate_via_point_tests`), batched, plus the ``gate``
    matrix."""
    if not isinstance(demos, Demonstrations) or demos.d_y != 1:
        raise TypeError("demos must be one-dimensional lfdbook.data.demonstrations.Demonstrations")
    mean, gate = conditioned_outputs(model, tests, demos.t)
    nearest = np.array([nearest_demo(demos, s.obs_t, s.obs_y) for s in tests])
    err = mean - demos.Y[nearest, :, 0]
    return {"mad": np.abs(err).mean(axis=1), "mse": (err**2).mean(axis=1), "gate": gate}


SPLITS = ("train", "val", "heldout")


def evaluate(model: CNEP, n_modes: int) -> dict[str, dict]:
    """:func:`score` of ``model`` on the tests of every split of the ``n_modes`` set:
    ``"train"`` (the protocol's tests, scored against the training trajectories), ``"val"``
    (what the pruning rule reads) and ``"heldout"`` (fresh trajectories)."""
    return {split: score(model, split_demos(n_modes, split), mode_tests(n_modes, split))
            for split in SPLITS}


#: Candidate thresholds for the win-share rule.
TAU_GRID = tuple(round(0.01 * i, 2) for i in range(1, 31))


def recovered_k(shares, tau: float) -> int:
    """The number of experts the rule keeps: ``len(keep_by_share(shares, tau))``."""
    return len(keep_by_share(shares, tau))


def choose_tau(shares_list, n_modes: int, grid=TAU_GRID) -> tuple[float, np.ndarray]:
    """The threshold that best recovers ``n_modes`` from a tuning set's share vectors.

    For each ``tau`` in ``grid`` the mean absolute error ``|recovered_k - n_modes|`` over the
    share vectors (e.g. one per seed); the chosen ``tau`` is the median of the thresholds with
    the smallest error (the middle of the best range, away from its edges).  Returns it and
    the errors per threshold.
    """
    n = check_n_modes(n_modes)
    shares_list = [_usage_vector(s) for s in shares_list]
    if not shares_list:
        raise ValueError("shares_list is empty")
    grid = np.array([check_fraction("tau", t) for t in grid])
    if grid.size == 0:
        raise ValueError("grid is empty")
    err = np.array([np.mean([abs(recovered_k(s, t) - n) for s in shares_list]) for t in grid])
    best = np.sort(grid[np.isclose(err, err.min())])
    return float(best[(len(best) - 1) // 2]), err


def merge_path(model: CNEP, keep, demos: Demonstrations,
               tests: list[ViaPointTest]) -> list[tuple[int, float]]:
    """Greedy backward elimination of the experts ``keep`` on validation tests.

    Starting from ``prune_experts(model, keep)``, repeatedly remove the expert whose removal
    gives the lowest MAD on ``tests`` (its trajectories go to their next-best expert), down to
    one expert.  Returns the removals in order, each with the MAD's increase relative to the
    starting model's, ``(mad - mad_0) / mad_0``; :func:`keep_after_merge` cuts the path at a
    tolerance.  An expert that merely duplicates another one costs nothing to remove.
    """
    keep = _check_keep(keep, model.n_experts)
    base = score(prune_experts(model, keep), demos, tests)["mad"].mean()
    path = []
    while len(keep) > 1:
        trials = [(score(prune_experts(model, [j for j in keep if j != k]), demos,
                         tests)["mad"].mean(), k) for k in keep]
        mad, k = min(trials)
        path.append((int(k), float((mad - base) / base)))
        keep = [j for j in keep if j != k]
    return path


def keep_after_merge(keep, path, tol: float) -> list[int]:
    """The experts left after following ``path`` while each increase is at most ``tol``."""
    keep = sorted(int(k) for k in keep)
    tol = check_positive_float("tol", tol, allow_zero=True)
    for k, rise in path:
        if rise > tol:
            break
        if k not in keep:
            raise ValueError(f"path removes expert {k}, which is not in keep {keep}")
        keep.remove(k)
    return keep


#: Candidate tolerances (relative validation-MAD increase) of the merge step.
TOL_GRID = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)


def choose_tol(keeps, paths, n_modes: int, grid=TOL_GRID) -> tuple[float, np.ndarray]:
    """The merge tolerance that best recovers ``n_modes`` (as :func:`choose_tau`)."""
    n = check_n_modes(n_modes)
    if not paths or len(keeps) != len(paths):
        raise ValueError("keeps and paths must be non-empty and of the same length")
    grid = np.array([check_positive_float("tol", t, allow_zero=True) for t in grid])
    err = np.array([np.mean([abs(len(keep_after_merge(k, p, t)) - n)
                             for k, p in zip(keeps, paths, strict=True)]) for t in grid])
    best = np.sort(grid[np.isclose(err, err.min())])
    return float(best[(len(best) - 1) // 2]), err


def _wilcoxon_or_one(x: np.ndarray, y: np.ndarray) -> float:
    """Two-sided Wilcoxon p of paired ``x`` and ``y``; 1.0 when they are identical (pruning
    that changed no prediction leaves nothing to rank)."""
    from scipy import stats

    return (1.0 if np.allclose(x, y, rtol=0, atol=1e-12)
            else float(stats.wilcoxon(x, y, alternative="two-sided").pvalue))


def paired_comparison(errors_a, errors_b, n_of, modes) -> dict:
    """Compare two methods' held-out errors, run by run and test by test.

    Parameters
    ----------
    errors_a, errors_b : array_like, shape (R, T)
        Per training run (a set and a seed) the error of each of its ``T`` held-out tests, the
        runs in the same order for both methods.
    n_of : array_like of int, shape (R,)
        The mode count of each run's set.
    modes : sequence of int
        The mode counts, in the order their tests are pooled.

    Returns
    -------
    dict
        ``mean_a``, ``mean_b`` and ``ratio`` (over the tests, each the mean over the seeds of
        its set), ``p`` (Wilcoxon over the ``n`` per-run means) and ``runs_worse`` (runs where
        ``a`` is worse), ``p_tests`` (Wilcoxon over the ``n_tests`` tests) and the shares of
        tests where ``a`` is lower (``a_better``) and higher (``a_worse``).  A p-value is 1.0
        when both sides are identical.

    Raises
    ------
    ValueError
        If the error arrays are not 2-D of the same shape or ``n_of`` does not name one mode
        count per run.
    """
    a = np.asarray(errors_a, dtype=float)
    b = np.asarray(errors_b, dtype=float)
    n_of = np.asarray(n_of)
    if a.ndim != 2 or a.shape != b.shape:
        raise ValueError(f"errors_a and errors_b must be (runs, tests) arrays of one shape, got "
                         f"{a.shape} and {b.shape}")
    if n_of.shape != (len(a),):
        raise ValueError(f"n_of must hold one mode count per run ({len(a)}), got shape "
                         f"{n_of.shape}")
    pa = np.concatenate([a[n_of == n].mean(axis=0) for n in modes])
    pb = np.concatenate([b[n_of == n].mean(axis=0) for n in modes])
    ra, rb = a.mean(axis=1), b.mean(axis=1)  # one mean per training run (set, seed)
    return {"mean_a": float(pa.mean()), "mean_b": float(pb.mean()),
            "ratio": float(pa.mean() / pb.mean()), "p": _wilcoxon_or_one(ra, rb), "n": len(ra),
            "runs_worse": int(np.sum(ra > rb)), "p_tests": _wilcoxon_or_one(pa, pb),
            "n_tests": len(pa), "a_better": float(np.mean(pa < pb)),
            "a_worse": float(np.mean(pa > pb))}


def run_measures(specs, evaluations, split: str = "heldout", tau: float = 0.1) -> list[dict]:
    """:func:`effective_experts` of every training run's gate on one test split.

    Parameters
    ----------
    specs : sequence of dict
        The training specs (:func:`check_spec`), one per run.
    evaluations : sequence of dict
        :func:`evaluate` of each run, in the same order.
    split : str
        The test split (a key of :data:`SPLITS`).
    tau : float
        The threshold of the ``*_above`` counts.

    Returns
    -------
    list of dict
        Per run ``{"n_modes", "seed", **effective_experts(...)}``.

    Raises
    ------
    ValueError
        If ``specs`` and ``evaluations`` differ in length, or ``split`` is unknown.
    """
    if len(specs) != len(evaluations):
        raise ValueError(f"specs and evaluations must pair up, got {len(specs)} and "
                         f"{len(evaluations)}")
    check_choice("split", split, list(SPLITS))
    return [{"n_modes": s["n_modes"], "seed": s["seed"],
             **effective_experts(e[split]["gate"], tau)}
            for s, e in zip(specs, evaluations, strict=True)]


def recovered_lines(keeps, n_of, seeds, modes, label: str) -> list[str]:
    """The recovered expert count of every run as a text table (rows: mode counts, columns:
    seeds).

    Parameters
    ----------
    keeps : sequence of sequence of int
        The experts each run keeps.
    n_of : sequence of int
        The mode count of each run's set, in the same order.
    seeds, modes : sequence of int
        The column and row labels.
    label : str
        Named in the header (which rule recovered the counts).

    Returns
    -------
    list of str

    Raises
    ------
    ValueError
        If ``keeps`` and ``n_of`` differ in length.
    """
    if len(keeps) != len(n_of):
        raise ValueError(f"keeps and n_of must pair up, got {len(keeps)} and {len(n_of)}")
    lines = [f"{'modes':>5} " + " ".join(f"seed {s}" for s in seeds)
             + f"   (recovered K, {label})"]
    for n in modes:
        got = [len(k) for k, m in zip(keeps, n_of, strict=True) if m == n]
        lines.append(f"{n:5d} " + " ".join(f"{k:6d}" for k in got))
    return lines


def verdict(comparison: dict, alpha: float = 0.05) -> str:
    """One comparison of :func:`paired_comparison` in words: ``"no significant difference"``
    when its run-level p is at least ``alpha``, else ``"worse"`` or ``"better"``, with the MAD
    ratio and p."""
    detail = f"(MAD ratio {comparison['ratio']:.2f}, p = {comparison['p']:.2g})"
    if comparison["p"] >= alpha:
        return f"no significant difference {detail}"
    return f"{'worse' if comparison['ratio'] > 1 else 'better'} {detail}"


# -- trainings ------------------------------------------------------------------------------------
#: The training recipe of every network here (the Table 4.3 one with a faster schedule).
RECIPE = {"batch_size": 32, "n_max": 10, "m_max": 10, "lr": 1e-3}
TRAIN_KEYS = ("n_modes", "n_experts", "seed", "n_iters", "batch_scale")
FINETUNE_KEYS = ("keep", "finetune_iters")


def check_spec(spec) -> dict:
    """Validate a training spec: ``n_modes``, ``n_experts``, ``seed``, ``n_iters``,
    ``batch_scale`` (factor on the author's batch-entropy weight) and, for a fine-tune of a
    pruned model, ``keep`` and ``finetune_iters``."""
    if not isinstance(spec, dict):
        raise TypeError(f"spec must be a dict, got {type(spec).__name__}")
    missing = set(TRAIN_KEYS) - set(spec)
    unknown = set(spec) - set(TRAIN_KEYS) - set(FINETUNE_KEYS)
    if missing or unknown:
        raise ValueError(f"spec lacks {sorted(missing)} / has unknown keys {sorted(unknown)}")
    out = {"n_modes": check_n_modes(spec["n_modes"]),
           "n_experts": check_positive_int("spec['n_experts']", spec["n_experts"]),
           "seed": check_seed(spec["seed"]),
           "n_iters": check_positive_int("spec['n_iters']", spec["n_iters"]),
           "batch_scale": check_positive_float("spec['batch_scale']", spec["batch_scale"],
                                               allow_zero=True)}
    if ("keep" in spec) != ("finetune_iters" in spec):
        raise ValueError("a fine-tune spec needs both 'keep' and 'finetune_iters'")
    if "keep" in spec:
        out["keep"] = _check_keep(spec["keep"], out["n_experts"])
        out["finetune_iters"] = check_positive_int("spec['finetune_iters']",
                                                   spec["finetune_iters"], minimum=0)
    return out


@functools.lru_cache(maxsize=1)
def _data_fingerprints() -> dict[str, str]:
    """The bytes' digest of every training set as generated (:func:`lfdbook.cache.data_digest`;
    changes with the generator or its seed)."""
    from lfdbook.cache import data_digest

    out = {}
    for n in MODE_COUNTS:
        demos = mode_dataset(n)()
        out[str(n)] = data_digest(demos.Y, demos.t)
    return out


FINETUNE_LR_FACTOR = 0.1
FINETUNE_SEED_OFFSET = 1000


def training_settings() -> dict:
    """Everything besides a spec that decides the trained weights; part of every cache key.

    The recipe and schedule, the network sizes and phase, the loss weights and the data
    (family, validation fraction), so that changing any of them retrains instead of silently
    loading an old checkpoint.
    """
    from lfdbook.chapters import common

    w = LossWeights()
    return {"recipe": RECIPE, "schedule": "cosine(0.05)", "encoder": list(common.ENCODER_WIDTHS),
            "latent": common.LATENT_DIM, "experts": list(common.EXPERT_WIDTHS),
            "phase": common.phase_for(200).config(), "loss": [w.rec, w.batch, w.ind],
            "val_fraction": VAL_FRACTION,
            "data": _data_fingerprints(),
            "finetune": {"lr_factor": FINETUNE_LR_FACTOR, "seed_offset": FINETUNE_SEED_OFFSET,
                         "val_every": "n_iters // 4"}}


def spec_id(spec: dict) -> str:
    """A stable text that tells specs apart (the canonical JSON of the checked spec)."""
    from lfdbook.cache import canonical_json

    return canonical_json(check_spec(spec), name="spec")


def cache_entry(spec: dict) -> tuple[str, dict]:
    """The readable name and the key parts of a spec's cache entry: the spec and
    :func:`training_settings` (:func:`lfdbook.cache.train_or_load` adds the source digest of
    :data:`SOURCES`)."""
    spec = check_spec(spec)
    ft = f"_pruned{len(spec['keep'])}_ft{spec['finetune_iters']}" if "keep" in spec else ""
    name = (f"modes{spec['n_modes']}_K{spec['n_experts']}_b{spec['batch_scale']:g}_"
            f"s{spec['seed']}_{spec['n_iters']}{ft}")
    return name, {"spec": spec, "settings": training_settings()}


def make_cnep(n_experts: int, batch_scale: float = 1.0) -> CNEP:
    """A CNEP of the Table 4.3 sizes, the batch-entropy weight scaled by ``batch_scale``."""
    from lfdbook.chapters import common

    weights = LossWeights(batch=LossWeights().batch * check_positive_float(
        "batch_scale", batch_scale, allow_zero=True))
    return CNEP(d_y=1, n_experts=check_positive_int("n_experts", n_experts),
                encoder_widths=common.ENCODER_WIDTHS, latent_dim=common.LATENT_DIM,
                decoder_widths=common.EXPERT_WIDTHS, phase=common.phase_for(200),
                loss_weights=weights)


def _fit(model: CNEP, n_modes: int, n_iters: int, seed: int) -> CNEP:
    from lfdbook.training import cosine_schedule, fit

    train, val = mode_split(n_modes)
    fit(model, train, val, n_iters=n_iters, seed=seed, shared_times=True, progress=False,
        lr_schedule=cosine_schedule(), **RECIPE)
    return model.eval()


def train_cnep(spec: dict, *, cache_dir: str | Path | None = CACHE_DIR) -> CNEP:
    """The trained (or, with ``keep``, pruned and fine-tuned) CNEP of ``spec``, cached.

    Training: weights seeded by ``seed``, :data:`RECIPE` with a cosine learning-rate decay,
    the best weights on the validation split kept.  A fine-tune prunes the trained model of the
    same spec to ``keep`` (:func:`prune_experts`) and trains it ``finetune_iters`` more
    iterations (:func:`finetune`).
    """
    from lfdbook.training import cached_model

    spec = check_spec(spec)

    def train():
        if "keep" in spec:
            base = train_cnep({k: spec[k] for k in TRAIN_KEYS}, cache_dir=cache_dir)
            return finetune(prune_experts(base, spec["keep"]), spec["n_modes"],
                            spec["finetune_iters"], spec["seed"])
        torch.manual_seed(spec["seed"])
        return _fit(make_cnep(spec["n_experts"], spec["batch_scale"]), spec["n_modes"],
                    spec["n_iters"], spec["seed"])

    return cached_model(*cache_entry(spec), train, sources=SOURCES, cache_dir=cache_dir)


def finetune(model: CNEP, n_modes: int, n_iters: int, seed: int) -> CNEP:
    """Train a pruned CNEP ``n_iters`` more iterations (0: unchanged) at a tenth of
    :data:`RECIPE`'s learning rate, the best validation weights kept."""
    from lfdbook.training import fit

    if n_iters == 0:
        return model.eval()
    train, val = mode_split(n_modes)
    recipe = dict(RECIPE, lr=RECIPE["lr"] * FINETUNE_LR_FACTOR)
    fit(model, train, val, n_iters=n_iters, seed=seed + FINETUNE_SEED_OFFSET, shared_times=True,
        progress=False, val_every=max(1, n_iters // 4), **recipe)
    return model.eval()


def _worker(job) -> None:
    spec, cache_dir = job
    train_cnep(spec, cache_dir=cache_dir)


def run_trainings(specs, *, processes: int = 2, cache_dir: str | Path | None = CACHE_DIR,
                  progress: bool = False) -> list[CNEP]:
    """:func:`train_cnep` for every spec, in one-thread worker processes; models in order.

    Trainings that are not cached yet run in the workers (:func:`lfdbook.runner.run_jobs`; they
    land in the cache); the models are then loaded from it.  Without a cache everything runs in
    this process.  ``progress`` shows a bar over the trainings.
    """
    from lfdbook.cache import is_cached
    from lfdbook.runner import run_jobs

    specs = [check_spec(s) for s in specs]
    if not specs:
        raise ValueError("specs is empty")
    processes = check_positive_int("processes", processes)
    if cache_dir is None:
        return [train_cnep(s, cache_dir=None) for s in specs]
    todo = list({spec_id(s): s for s in specs
                 if not is_cached(*cache_entry(s), sources=SOURCES,
                                  cache_dir=cache_dir)}.values())
    # a fine-tune needs its base model: train every base first
    bases = [s for s in todo if "keep" not in s]
    tunes = [s for s in todo if "keep" in s]
    for desc, group in (("trainings", bases), ("fine-tunes", tunes)):
        if group:
            run_jobs(_worker, [(s, str(cache_dir)) for s in group], processes=processes,
                     desc=desc, progress=progress)
    return [train_cnep(s, cache_dir=cache_dir) for s in specs]


# -- profiles -------------------------------------------------------------------------------------
#: Budgets per profile.  ``quick`` trains what ``full`` trains for seed 0 (so the cache is
#: shared), with the batch-entropy variant on two sets instead of three; ``smoke`` only runs
#: every step.
PROFILES = {
    "smoke": {"n_iters": 30, "seeds": (0,), "mode_counts": (2, 3), "variant_counts": (2,),
              "finetune_iters": 10, "processes": 1},
    "quick": {"n_iters": 5000, "seeds": (0,), "mode_counts": MODE_COUNTS,
              "variant_counts": (2, 4), "finetune_iters": 500, "processes": 2},
    "full": {"n_iters": 5000, "seeds": (0, 1, 2), "mode_counts": MODE_COUNTS,
             "variant_counts": (2, 4, 6), "finetune_iters": 500, "processes": 2},
}
#: The batch-entropy factor of the variant (0: the term is switched off, Table 4.2's CNEP-Uni).
VARIANT_BATCH_SCALE = 0.0


def profile_settings(profile: str, seed: int = 0) -> dict:
    """A copy of :data:`PROFILES` for ``profile`` (ValueError for an unknown one), its training
    seeds shifted by the notebook's ``seed`` (:func:`lfdbook.seeding.shifted_seeds`)."""
    from lfdbook.profiles import get_profile
    from lfdbook.seeding import shifted_seeds

    cfg = dict(PROFILES[get_profile(profile).name])
    cfg["seeds"] = shifted_seeds(cfg["seeds"], seed)
    return cfg


def profile_specs(profile: str, seed: int = 0) -> dict[str, list[dict]]:
    """The trainings of ``profile`` by role: ``"over"`` (K = :data:`N_EXPERTS`), ``"oracle"``
    (K = the true mode count) and ``"variant"`` (K = 8 without the batch-entropy term)."""
    p = profile_settings(profile, seed)
    out: dict[str, list[dict]] = {"over": [], "oracle": [], "variant": []}
    for seed in p["seeds"]:
        for n in p["mode_counts"]:
            base = {"n_modes": n, "seed": seed, "n_iters": p["n_iters"], "batch_scale": 1.0}
            out["over"].append(dict(base, n_experts=N_EXPERTS))
            out["oracle"].append(dict(base, n_experts=n))
            if n in p["variant_counts"]:
                out["variant"].append(dict(base, n_experts=N_EXPERTS,
                                           batch_scale=VARIANT_BATCH_SCALE))
    return out


def main(argv=None) -> int:
    """``python -m lfdbook.chapters.expert_count --profile full``: run (or resume) every
    training."""
    import argparse
    import time

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--processes", type=int, default=2)
    args = parser.parse_args(argv)
    groups = profile_specs(args.profile)
    # seed by seed, so that the quick profile's trainings (seed 0) are done first
    specs = sorted((s for g in groups.values() for s in g), key=lambda s: s["seed"])
    start = time.perf_counter()
    print(f"{len(specs)} trainings ({args.profile}); cache {CACHE_DIR}", flush=True)
    run_trainings(specs, processes=args.processes, progress=True)
    print(f"done in {time.perf_counter() - start:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
