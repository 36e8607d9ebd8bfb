"""The experiments of notebook 04a: CNEP's gate during training and Figures 4.5 and 4.6.

Every function trains small networks with the sizes and recipe of
:mod:`lfdbook.chapters.cnep_benchmarks` (one hidden layer of 128 in the encoder and in each expert,
latent 128, the positional-encoding phase of Eq. 5.1; batch 32, ``n_max = m_max = 10``, Adam 3e-4)
and returns a plain dict of NumPy arrays and floats, so that the notebook plots exactly what the
tests check.

* :func:`gate_trace` (Section 4.2.3.2): the mean gate probability of each mode's validation
  demonstrations, recorded every ``every`` iterations while a CNEP (or one of its loss variants)
  trains on a Chapter 4 data set, plus the entropy terms of the training batches.
* :func:`figure_4_5` (Section 4.4.1): two demonstrations, one above and one below; a CNEP-2
  and a parameter-matched CNMP conditioned on the novel start point midway between theirs.
* :func:`figure_4_6` (Section 4.4.2): four intersecting trajectories; a CNEP-4 and a matched
  CNMP conditioned on a point unique to one trajectory and on points where two cross.

As everywhere in the book's Chapter 4, a CNEP draws one set of context times per batch
(``shared_times=True``, which its gate needs) and a CNMP one per sample (its better setting);
see :mod:`lfdbook.chapters.cnp_from_scratch`.
"""

from __future__ import annotations

import itertools
import time

import numpy as np
import torch

from lfdbook.chapters import common
from lfdbook.data import synthetic
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation import cnep_protocol, protocols
from lfdbook.models.cnep import CNEP
from lfdbook.models.cnp import CNMP
from lfdbook.models.sizing import n_params
from lfdbook.seeding import check_seed, seed_everything
from lfdbook.training import fit
from lfdbook.validation import check_positive_float, check_positive_int

#: The recipe of the gate traces (the author's bimodal one).
RECIPE = {"batch_size": 32, "n_max": 10, "m_max": 10, "lr": 3e-4}
#: Figures 4.5 and 4.6 (2 and 4 demonstrations; the thesis gives no recipe for them): the same
#: batches with a larger learning rate, so that both networks fit the few shapes in CPU seconds.
FIGURE_LR = 1e-3
#: Seed of the fixed observation points behind every gate measurement.
GATE_POINTS_SEED = 11
#: Seed of the routing-accuracy draw (as in :func:`lfdbook.chapters.cnep_benchmarks.train_job`).
ROUTING_SEED = 7


# -- small helpers ---------------------------------------------------------------------------------
def split_score(gates) -> float:
    """How cleanly a gate separates the modes: 1 for one distinct expert per mode.

    ``gates`` is ``(n_modes, K)``, row ``c`` the mean gate of mode ``c``'s trajectories (as
    :func:`lfdbook.chapters.common.mode_gates` returns).  The score is the largest mean of
    ``gates[c, e_c]`` over assignments of *distinct* experts ``e_c`` to the modes: 1 when each
    mode goes with certainty to its own expert, ``1/K``-ish for a uniform gate, and for ``K = 2``
    also 0.5 when both modes go to the same expert (a collapse).  Needs ``n_modes <= K``.
    """
    g = np.asarray(gates, dtype=float)
    if g.ndim != 2 or g.size == 0:
        raise ValueError(f"gates must be a non-empty (n_modes, K) array, got shape {g.shape}")
    if not np.all(np.isfinite(g)) or g.min() < 0:
        raise ValueError("gates must hold finite probabilities")
    n_modes, k = g.shape
    if n_modes > k:
        raise ValueError(f"gates has {n_modes} modes but only {k} experts: no assignment of "
                         "distinct experts exists")
    rows = np.arange(n_modes)
    return float(max(g[rows, list(p)].mean() for p in itertools.permutations(range(k), n_modes)))


def matched_cnmp(n_experts: int, n_steps: int) -> CNMP:
    """A CNMP with the encoder of :func:`lfdbook.chapters.common.make_cnep` and one hidden
    query layer widened to as many parameters as the ``n_experts``-expert CNEP."""
    n_experts = check_positive_int("n_experts", n_experts)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    return CNMP(d_y=1, encoder_widths=common.ENCODER_WIDTHS, latent_dim=common.LATENT_DIM,
                decoder_widths=(common.matched_cnmp_width(n_experts, n_steps),),
                phase=common.phase_for(n_steps))


@torch.no_grad()
def cnep_candidates(model: CNEP, obs_t, obs_y, query_t) -> dict:
    """Every expert's prediction for one context, with the gate and the winner-take-all pick.

    Returns ``experts`` (K, M) and ``experts_std`` (K, M), ``gate`` (K,), ``expert`` (the argmax)
    and ``mean``/``std`` (M,) of the chosen expert, as NumPy arrays.
    """
    if not isinstance(model, CNEP):
        raise TypeError(f"model must be a CNEP, got {type(model).__name__}")
    was_training = model.training
    model.eval()
    try:
        inputs = model.prepare(obs_t, obs_y, query_t)
        if not inputs.single:
            raise ValueError("cnep_candidates takes one context: obs_y must be (N, 1)")
        mean, std, gate = model(*inputs[:-1])
    finally:
        model.train(was_training)
    gate = gate[0].double().numpy()
    experts = mean[0, :, :, 0].double().numpy()
    stds = std[0, :, :, 0].double().numpy()
    k = int(gate.argmax())
    return {"experts": experts, "experts_std": stds, "gate": gate, "expert": k,
            "mean": experts[k], "std": stds[k]}


def _deviations(pred: np.ndarray, demos: np.ndarray, candidates) -> dict:
    """Mean absolute deviation of ``pred`` (M,) from every demo (n, M) and from the average of
    the ``candidates`` (the trajectories through the conditioning point)."""
    to_demo = np.abs(demos - pred[None]).mean(axis=1)
    average = demos[list(candidates)].mean(axis=0)
    return {"to_demos": to_demo, "nearest": int(to_demo.argmin()),
            "to_nearest": float(to_demo.min()),
            "to_average": float(np.abs(pred - average).mean())}


def _check_budget(n_iters, seed, lr=FIGURE_LR) -> tuple[int, int, float]:
    return (check_positive_int("n_iters", n_iters), check_seed(seed),
            check_positive_float("lr", lr))


def _train_pair(demos: Demonstrations, n_experts: int, n_iters: int, seed: int,
                lr: float) -> dict:
    """A CNEP with ``n_experts`` and its matched CNMP, each trained from ``seed`` on ``demos``.

    The demonstrations are also the validation set: with one demonstration per shape there is
    nothing to hold out, and the best weights are those that reproduce the shapes best.
    """
    out = {}
    for kind in ("CNEP", "CNMP"):
        seed_everything(seed)
        model = (common.make_cnep(n_experts, demos.n_steps) if kind == "CNEP"
                 else matched_cnmp(n_experts, demos.n_steps))
        start = time.perf_counter()
        history = fit(model, demos, demos, n_iters=n_iters, seed=seed,
                      shared_times=kind == "CNEP", progress=False,
                      val_every=max(1, min(500, n_iters // 4)), **dict(RECIPE, lr=lr))
        out[kind] = {"model": model.eval(), "wall_s": time.perf_counter() - start,
                     "n_params": n_params(model), "best_val_mse": history.best_val_mse}
    return out


# -- the gate while training (Section 4.2.3.2) -----------------------------------------------------
def gate_trace(variant: str = "CNEP", n_iters: int = 4000, seed: int = 0, every: int = 100, *,
               dataset: str = "bimodal", n_experts: int = 2, keep_model: bool = False) -> dict:
    """Train a CNEP ``variant`` and record its gate per mode every ``every`` iterations.

    Thesis Section 4.2.3.2 (the gate and the three loss terms) and Table 4.2 (the variants).
    The gate is measured on the validation split of ``dataset``
    (:func:`lfdbook.evaluation.cnep_protocol.cnep_dataset`): each demonstration is conditioned on
    the same 3 random points every time (:func:`lfdbook.chapters.common.mode_gates`).

    Parameters
    ----------
    variant
        ``"CNEP"`` (all three terms), ``"CNEP-Uni"``, ``"CNEP-UnSpec"`` or ``"CNEP-Rec"``
        (reconstruction only); see :data:`lfdbook.chapters.common.VARIANT_WEIGHTS`.
    n_iters, seed
        Training iterations; the seed of the initial weights and of the batch sampler.
    every
        Record the gate every ``every`` iterations (at most ``n_iters``).
    dataset, n_experts
        A data set of :data:`lfdbook.evaluation.cnep_protocol.CNEP_DATASETS` and the number of
        experts (at least the number of modes, so that :func:`split_score` is defined).
    keep_model
        Also return the trained network under ``"model"``.

    Returns
    -------
    dict
        ``iters`` (T,), ``gates`` (T, n_modes, K) and ``split`` (T,) during training;
        ``loss_iters`` (L,) with the training batches' ``rec``, ``batch_entropy`` and
        ``ind_entropy`` (L,); after training (best validation weights restored):
        ``final_gates`` (n_modes, K), ``final_split``, ``routing`` (argmax expert against the
        mode label, 3 random points per validation demonstration), ``usage`` (K,) (share of
        validation demonstrations per expert), ``mad`` (mean via-point error on the data set's
        50 saved tests, Section 4.4.3), ``wall_s`` (training time), ``n_params`` and the
        arguments.
    """
    if variant not in common.VARIANT_WEIGHTS:
        raise ValueError(f"variant must be one of {sorted(common.VARIANT_WEIGHTS)}, "
                         f"got {variant!r}")
    n_iters, seed, _ = _check_budget(n_iters, seed)
    every = check_positive_int("every", every)
    if every > n_iters:
        raise ValueError(f"every ({every}) must not exceed n_iters ({n_iters}): the trace "
                         "would be empty")
    cnep_protocol.dataset_spec(dataset)
    n_experts = check_positive_int("n_experts", n_experts)
    train, val = cnep_protocol.cnep_dataset(dataset)
    n_modes = len(np.unique(val.labels))
    if n_experts < n_modes:
        raise ValueError(f"n_experts ({n_experts}) must be at least the {n_modes} modes of "
                         f"{dataset!r}")

    seed_everything(seed)
    model = common.make_cnep(n_experts, train.n_steps, variant)
    iters, gates = [], []

    def record(i, m, history):
        iters.append(i)
        gates.append(common.mode_gates(m, val, seed=GATE_POINTS_SEED))
        m.train()
        return False

    start = time.perf_counter()
    history = fit(model, train, val, n_iters=n_iters, seed=seed, shared_times=True,
                  progress=False, callback=record, callback_every=every,
                  val_every=max(1, min(500, n_iters // 4)), **RECIPE)
    wall = time.perf_counter() - start
    model.eval()
    final = common.mode_gates(model, val, seed=GATE_POINTS_SEED)
    routing, experts = protocols.routing_accuracy(model, val, n_obs=3,
                                                  rng=np.random.default_rng(ROUTING_SEED))
    tests = cnep_protocol.tests_for(dataset)
    mad = float(np.mean(common.score_model(model, train, tests)["mad"]))
    gates_arr = np.asarray(gates, dtype=float)
    out = {
        "variant": variant, "dataset": dataset, "n_experts": n_experts, "n_iters": n_iters,
        "seed": seed, "every": every,
        "iters": np.asarray(iters, dtype=int), "gates": gates_arr,
        "split": np.array([split_score(g) for g in gates_arr]),
        "loss_iters": np.asarray(history.iters, dtype=int),
        **{k: np.asarray(history.parts[k], dtype=float)
           for k in ("rec", "batch_entropy", "ind_entropy")},
        "final_gates": final, "final_split": split_score(final),
        "routing": float(routing),
        "usage": np.bincount(experts, minlength=n_experts) / len(experts),
        "mad": mad, "wall_s": wall, "n_params": n_params(model),
    }
    if keep_model:
        out["model"] = model
    return out


# -- Figure 4.5: two demonstrations and a novel start (Section 4.4.1) ------------------------------
def figure_4_5(n_iters: int = 3000, seed: int = 0, *, lr: float = FIGURE_LR,
               keep_models: bool = False) -> dict:
    """Two demonstrations, a novel start point: CNEP follows one, CNMP their average.

    Thesis Section 4.4.1, Figure 4.5.  A CNEP with 2 experts and a CNMP with the same encoder
    and a query network widened to the same parameter count (:func:`matched_cnmp`) train on
    :func:`lfdbook.data.synthetic.two_demo_bimodal` (``+-(0.25 (1 - t) + sin pi t)``, 200 steps; the
    two demonstrations are also the validation set).  Both are then conditioned on the one
    point ``(t, y) = (0, 0)``, midway between the demonstrations' starts ``+-0.25``, and on each
    demonstration's own start as a sanity check.

    Parameters
    ----------
    n_iters, seed
        Iterations of each training; the seed of both (initial weights and sampler).
    lr
        Adam's learning rate for both (default :data:`FIGURE_LR`).
    keep_models
        Also return the trained networks under ``"models"``.

    Returns
    -------
    dict
        ``t`` (M,), ``demos`` (2, M), ``average`` (M,) (the demonstrations' mean, y = 0);
        for the novel start: ``cnep_mean``, ``cnep_std``, ``cnmp_mean``, ``cnmp_std`` (M,),
        ``cnep_experts`` (2, M) (every expert's candidate), ``cnep_gate`` (2,), ``cnep_expert``;
        the mean absolute deviations ``cnep_to_nearest``, ``cnep_to_average``,
        ``cnmp_to_nearest``, ``cnmp_to_average`` and ``demo_to_average`` (how far apart the
        two answers are), ``cnep_nearest`` (the demonstration CNEP follows); for each
        demonstration's own start, ``own_start_cnep`` and ``own_start_cnmp`` (2,) (deviation
        from that demonstration); ``n_params``, ``wall_s`` (dicts by model) and the arguments.
    """
    n_iters, seed, lr = _check_budget(n_iters, seed, lr)
    demos = synthetic.two_demo_bimodal(200)
    pair = _train_pair(demos, 2, n_iters, seed, lr)
    cnep, cnmp = pair["CNEP"]["model"], pair["CNMP"]["model"]
    t, shapes = demos.t, demos.Y[:, :, 0]
    obs_t, obs_y = np.array([0.0]), np.array([[0.0]])
    cand = cnep_candidates(cnep, obs_t, obs_y, t)
    p_cnmp = cnmp.predict(obs_t, obs_y, t)
    d_cnep = _deviations(cand["mean"], shapes, (0, 1))
    d_cnmp = _deviations(p_cnmp.mean[:, 0], shapes, (0, 1))
    own_cnep, own_cnmp = [], []
    for i in range(2):
        ot, oy = t[:1], demos.Y[i, :1]
        own_cnep.append(float(np.abs(cnep.predict(ot, oy, t).mean[:, 0] - shapes[i]).mean()))
        own_cnmp.append(float(np.abs(cnmp.predict(ot, oy, t).mean[:, 0] - shapes[i]).mean()))
    out = {
        "n_iters": n_iters, "seed": seed, "t": t, "demos": shapes,
        "average": shapes.mean(axis=0), "obs_t": obs_t, "obs_y": obs_y[:, 0],
        "cnep_mean": cand["mean"], "cnep_std": cand["std"], "cnep_experts": cand["experts"],
        "cnep_gate": cand["gate"], "cnep_expert": cand["expert"],
        "cnmp_mean": p_cnmp.mean[:, 0], "cnmp_std": p_cnmp.std[:, 0],
        "cnep_to_nearest": d_cnep["to_nearest"], "cnep_to_average": d_cnep["to_average"],
        "cnep_nearest": d_cnep["nearest"],
        "cnmp_to_nearest": d_cnmp["to_nearest"], "cnmp_to_average": d_cnmp["to_average"],
        "demo_to_average": float(np.abs(shapes[0] - shapes.mean(axis=0)).mean()),
        "own_start_cnep": np.array(own_cnep), "own_start_cnmp": np.array(own_cnmp),
        "n_params": {k: v["n_params"] for k, v in pair.items()},
        "wall_s": {k: v["wall_s"] for k, v in pair.items()},
    }
    if keep_models:
        out["models"] = {k: v["model"] for k, v in pair.items()}
    return out


# -- Figure 4.6: four intersecting trajectories (Section 4.4.2) ------------------------------------
def intersection_contexts(demos: Demonstrations) -> list[dict]:
    """The conditioning points of Figure 4.6 on
    :func:`lfdbook.data.synthetic.intersecting_trajectories`.

    One point unique to a trajectory (the start of the rising ramp, ``(0, -1)``) and one at
    each of two crossings: the ramps at ``t ~ 0.5`` and the waves at ``t ~ 0.25`` (the step
    nearest, at the midpoint of the two crossing trajectories' values there).  Each entry has
    ``name``, ``obs_t`` (1,), ``obs_y`` (1,) and ``through``, the trajectories through the point.
    """
    if not isinstance(demos, Demonstrations) or demos.n_demos != 4 or demos.d_y != 1:
        raise ValueError("demos must be the four intersecting trajectories "
                         "(lfdbook.data.synthetic.intersecting_trajectories with n_per_mode=1)")
    y = demos.Y[:, :, 0]
    out = [{"name": "unique: start of the rising ramp", "obs_t": demos.t[:1],
            "obs_y": y[0, :1], "through": (0,)}]
    for name, t_cross, pair in (("crossing of the two ramps", 0.5, (0, 1)),
                                ("crossing of the two waves", 0.25, (2, 3))):
        k = int(np.abs(demos.t - t_cross).argmin())
        out.append({"name": name, "obs_t": demos.t[k:k + 1],
                    "obs_y": np.array([y[list(pair), k].mean()]), "through": pair})
    return out


def figure_4_6(n_iters: int = 4000, seed: int = 0, *, lr: float = FIGURE_LR,
               keep_models: bool = False) -> dict:
    """Four intersecting trajectories: at a crossing CNMP averages, CNEP picks one.

    Thesis Section 4.4.2, Figure 4.6.  A CNEP with 4 experts and a parameter-matched CNMP
    (:func:`matched_cnmp`) train on :func:`lfdbook.data.synthetic.intersecting_trajectories` (two
    ramps ``+-(2t - 1)`` and two waves ``+-0.6 cos 2 pi t``, once each, 200 steps; also the
    validation set), then are conditioned on each point of :func:`intersection_contexts`.

    Parameters
    ----------
    n_iters, seed
        Iterations of each training; the seed of both.
    lr
        Adam's learning rate for both (default :data:`FIGURE_LR`).
    keep_models
        Also return the trained networks under ``"models"``.

    Returns
    -------
    dict
        ``t`` (M,), ``demos`` (4, M), ``contexts`` (list of dicts as
        :func:`intersection_contexts`, each extended with ``cnep_mean``, ``cnmp_mean`` (M,),
        ``cnep_experts`` (4, M), ``cnep_gate`` (4,), ``cnep_expert``, and for each model
        ``<model>_to_nearest`` (mean absolute deviation from the nearest trajectory),
        ``<model>_to_average`` (from the average of the trajectories through the point) and
        ``<model>_nearest``); ``train_gates`` (4, 4) (row i: the gate given 3 random points of
        trajectory i, averaged over 20 draws), ``train_split`` (:func:`split_score` of it),
        ``n_params``, ``wall_s`` and the arguments.
    """
    n_iters, seed, lr = _check_budget(n_iters, seed, lr)
    demos = synthetic.intersecting_trajectories(1, 200, rng=np.random.default_rng(seed))
    pair = _train_pair(demos, 4, n_iters, seed, lr)
    cnep, cnmp = pair["CNEP"]["model"], pair["CNMP"]["model"]
    t, shapes = demos.t, demos.Y[:, :, 0]
    contexts = []
    for ctx in intersection_contexts(demos):
        cand = cnep_candidates(cnep, ctx["obs_t"], ctx["obs_y"][:, None], t)
        p_cnmp = cnmp.predict(ctx["obs_t"], ctx["obs_y"][:, None], t).mean[:, 0]
        row = dict(ctx, cnep_mean=cand["mean"], cnep_experts=cand["experts"],
                   cnep_gate=cand["gate"], cnep_expert=cand["expert"], cnmp_mean=p_cnmp)
        for name, pred in (("cnep", cand["mean"]), ("cnmp", p_cnmp)):
            d = _deviations(pred, shapes, ctx["through"])
            row[f"{name}_to_nearest"] = d["to_nearest"]
            row[f"{name}_to_average"] = d["to_average"]
            row[f"{name}_nearest"] = d["nearest"]
        contexts.append(row)
    # how the trained gate routes the four trajectories, from 20 draws of 3 points each
    repeated = Demonstrations(np.repeat(demos.Y, 20, axis=0), t,
                              labels=np.repeat(np.arange(4), 20))
    train_gates = common.mode_gates(cnep, repeated, seed=GATE_POINTS_SEED)
    out = {"n_iters": n_iters, "seed": seed, "t": t, "demos": shapes, "contexts": contexts,
           "train_gates": train_gates, "train_split": split_score(train_gates),
           "n_params": {k: v["n_params"] for k, v in pair.items()},
           "wall_s": {k: v["wall_s"] for k, v in pair.items()}}
    if keep_models:
        out["models"] = {k: v["model"] for k, v in pair.items()}
    return out
