"""Chapter 5a experiments: PEMP, CNMP and the contextual ProMP on the periodic sets.

One function per thesis result, shared by notebook ``05a``, ``tests/`` and ``benchmarks/``:

* :func:`periodic_setup` builds a set and its seeded tests (thesis Section 5.3.1);
* :func:`train_periodic` trains one network and scores it on the 1000-test protocol;
* :func:`run_periodic_grid` runs many trainings in parallel one-thread processes;
* :func:`promp_baseline` fits and scores the contextual ProMP three ways;
* :func:`table_5_1` and :func:`figure_5_4` turn the runs into the rows of Table 5.1 and the
  curves and convergence numbers of Figure 5.4.

Two settings differ from the thesis author's, for reasons measured in
``benchmarks/periodic_probe.py`` (6000 iterations, simple set, seed 0, one thread each):

* **Two hidden layers of 256** in the encoder and in the decoder, not one.  With one hidden
  layer the decoder has to build every rhythm from the encoding in a single ReLU layer; PEMP's
  held-out MSE after 6000 iterations is then 0.092 instead of 0.021.
* **Adam at 1e-3**, not 3e-4: at 3e-4 PEMP is at 0.20 after 6000 iterations (0.092 at 1e-3,
  one hidden layer).  The author trained for far longer on a GPU.

Both models get the same sizes, learning rate, sampler and number of iterations; only the
phase input differs (``t`` for CNMP, the 27-dimensional encoding of Eq. 5.1 for PEMP).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from lfdbook.baselines.promp import DEFAULT_COUNTS, ProMP, oracle_best_on, sweep_basis_counts
from lfdbook.chapters.common import make_periodic_model
from lfdbook.data import periodic
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation.stats import compare_methods
from lfdbook.models.sizing import n_params
from lfdbook.results import ResultRow
from lfdbook.seeding import check_seed, seed_everything
from lfdbook.training import fit
from lfdbook.validation import check_positive_int

#: The two synthetic sets of Section 5.3.1.
PERIODIC_SETS = ("simple", "complex")

#: Training recipe: the author's batch and context sizes, Adam at 1e-3 (see the module doc).
PERIODIC_RECIPE = {"batch_size": 20, "n_max": 100, "m_max": 100, "lr": 1e-3}

#: The author's learning rate, kept for the comparison in the notebook.
THESIS_PERIODIC_LR = 3e-4

#: The smaller PEMPs of Figure 5.4's model-size comparison (28 % and 8 % of CNMP's size).
SMALLER_SIZES = ("medium", "small")

#: What each notebook profile runs (``setup``: keyword arguments of :func:`periodic_setup`).
PERIODIC_PROFILES = {
    "smoke": {"setup": {"n_demos": 40, "n_steps": 240, "n_tests": 50, "max_obs": 20},
              "sets": ("simple",), "seeds": (0,), "n_iters": 30, "eval_every": 10,
              "counts": (5, 10, 20)},
    "quick": {"setup": {}, "sets": ("simple",), "seeds": (0,), "n_iters": 2000,
              "eval_every": 250, "counts": DEFAULT_COUNTS[::3]},
    "full": {"setup": {}, "sets": PERIODIC_SETS, "seeds": (0, 1, 2), "n_iters": 6000,
             "eval_every": 500, "counts": DEFAULT_COUNTS},
}

_MAKERS = {"simple": periodic.simple_periodic_set, "complex": periodic.complex_periodic_set}


@dataclass(frozen=True)
class PeriodicSetup:
    """A periodic set split as in the thesis, with seeded tests.

    ``train`` (90 %) trains every model; ``test`` (10 %, 20 of 200) holds the trajectories of
    the ``tests``.  For the ProMP's basis count, ``train`` is split once more into
    ``fit_part`` and ``val`` (10 % of it) with its own ``val_tests``; the chosen count is then
    refitted on all of ``train``.
    """

    name: str
    train: Demonstrations
    test: Demonstrations
    tests: periodic.PeriodicTests
    fit_part: Demonstrations
    val: Demonstrations
    val_tests: periodic.PeriodicTests


def periodic_setup(set_name: str = "simple", *, n_demos: int = 200, n_steps: int = 1200,
                   n_tests: int = 1000, max_obs: int = 100, data_seed: int = 0) -> PeriodicSetup:
    """The ``"simple"`` or ``"complex"`` set of Section 5.3.1 and its 1000 tests.

    The data come from ``numpy.random.default_rng(data_seed)``; the test draws from
    ``default_rng(data_seed + 2)`` and the validation tests from ``default_rng(data_seed + 1)``;
    both splits are seeded with ``data_seed``.  Every test observes 1 to ``max_obs`` points.
    """
    if set_name not in _MAKERS:
        raise ValueError(f"set_name must be one of {PERIODIC_SETS}, got {set_name!r}")
    data_seed = check_seed(data_seed)
    demos = _MAKERS[set_name](n_demos, n_steps, rng=np.random.default_rng(data_seed))
    train, test = demos.split(0.1, seed=data_seed)
    fit_part, val = train.split(0.1, seed=data_seed)
    tests = periodic.periodic_tests(test, n_tests, rng=np.random.default_rng(data_seed + 2),
                                    max_obs=max_obs)
    val_tests = periodic.periodic_tests(val, n_tests, rng=np.random.default_rng(data_seed + 1),
                                        max_obs=max_obs)
    return PeriodicSetup(set_name, train, test, tests, fit_part, val, val_tests)


def network_predictor(model):
    """``predict(obs_t, obs_y, query_t, context)`` of a trained CNMP/PEMP, for the tests."""
    return lambda ot, oy, qt, ctx: model.predict(ot, oy, qt, context=ctx).mean


def _subset_tests(tests: periodic.PeriodicTests, n: int) -> periodic.PeriodicTests:
    n = min(n, len(tests))
    return periodic.PeriodicTests(tests.traj[:n], tests.obs[:n], tests.n_demos, tests.n_steps)


def train_periodic(kind: str, setup: PeriodicSetup, *, n_iters: int, seed: int = 0,
                   size: str = "thesis", log_every: int = 10, eval_every: int | None = None,
                   n_curve_tests: int = 200, example_tests=(), progress: bool = False,
                   **recipe) -> dict:
    """Train one PEMP or CNMP on ``setup.train`` and score it on ``setup.tests``.

    Parameters
    ----------
    kind, size
        See :func:`make_periodic_model`.
    n_iters, seed
        Iterations, and the seed of the initial weights and of the batch sampler.
    log_every
        Training-loss logging interval (the curve of Figure 5.4).
    eval_every, n_curve_tests
        Every ``eval_every`` iterations, also score the first ``n_curve_tests`` tests
        (unobserved-point MSE) for a held-out learning curve; ``None`` for none.
    example_tests
        Indices of tests whose predicted mean trajectories to return (for figures).
    recipe
        Overrides of :data:`PERIODIC_RECIPE`.

    Returns
    -------
    dict
        ``kind, set, size, seed, n_iters, n_params, wall_s`` (training only), the per-test
        ``unobserved`` and ``full`` MSE arrays, the ``history`` of :func:`lfdbook.training.fit`,
        the held-out ``curve`` (``iters``, ``unobserved``), the ``examples`` (one
        ``(n_steps, 1)`` prediction per index of ``example_tests``) and the trained ``model``.
    """
    n_iters = check_positive_int("n_iters", n_iters)
    unknown = set(recipe) - set(PERIODIC_RECIPE)
    if unknown:
        raise ValueError(f"unknown recipe settings {sorted(unknown)}; expected some of "
                         f"{sorted(PERIODIC_RECIPE)}")
    seed_everything(check_seed(seed))
    model = make_periodic_model(kind, size, setup.train.n_steps)
    settings = dict(PERIODIC_RECIPE, **recipe)
    curve_tests = _subset_tests(setup.tests, n_curve_tests)
    curve = {"iters": [], "unobserved": []}
    eval_time = [0.0]

    def evaluate(i, m, history):
        start = time.perf_counter()
        scores = periodic.score_periodic_tests(network_predictor(m), setup.test, curve_tests)
        m.train()
        curve["iters"].append(i)
        curve["unobserved"].append(float(scores.unobserved.mean()))
        eval_time[0] += time.perf_counter() - start
        return False

    start = time.perf_counter()
    history = fit(model, setup.train, None, n_iters=n_iters, seed=seed, log_every=log_every,
                  callback=evaluate if eval_every else None,
                  callback_every=eval_every or n_iters, progress=progress, **settings)
    wall = time.perf_counter() - start - eval_time[0]
    model.eval()
    scores = periodic.score_periodic_tests(network_predictor(model), setup.test, setup.tests)
    examples = []
    for k in example_tests:
        i, obs = setup.tests.traj[k], setup.tests.obs[k]
        examples.append(network_predictor(model)(setup.test.t[obs], setup.test.Y[i][obs],
                                                 setup.test.t, setup.test.context[i]))
    return {"kind": kind, "set": setup.name, "size": size, "seed": seed, "n_iters": n_iters,
            "n_params": n_params(model), "wall_s": wall,
            "unobserved": scores.unobserved, "full": scores.full, "history": history,
            "curve": curve, "examples": examples, "model": model}


def profile_settings(profile: str, seed: int = 0) -> dict:
    """A copy of :data:`PERIODIC_PROFILES` for ``profile`` (ValueError for an unknown one), its
    training seeds shifted by the notebook's ``seed`` (:func:`lfdbook.seeding.shifted_seeds`)."""
    from lfdbook.seeding import shifted_seeds

    if profile not in PERIODIC_PROFILES:
        raise ValueError(f"profile must be one of {sorted(PERIODIC_PROFILES)}, got {profile!r}")
    cfg = dict(PERIODIC_PROFILES[profile])
    cfg["seeds"] = shifted_seeds(cfg["seeds"], seed)
    return cfg


def periodic_jobs(profile: str, example_tests: dict | None = None, seed: int = 0) -> list[dict]:
    """The trainings of one profile: PEMP and CNMP on every set and seed, plus the smaller PEMPs
    on the simple set (Figure 5.4's model-size comparison); the big ones first.

    ``example_tests`` maps a set name to the test indices whose predictions to keep; ``seed`` is
    the notebook's (see :func:`profile_settings`).
    """
    cfg = profile_settings(profile, seed)
    examples = example_tests or {}
    common = {"n_iters": cfg["n_iters"], "eval_every": cfg["eval_every"],
              "setup": cfg["setup"]}
    jobs = [dict(common, kind=kind, set=name, seed=seed, example_tests=examples.get(name, ()))
            for name in cfg["sets"] for seed in cfg["seeds"] for kind in ("PEMP", "CNMP")]
    jobs += [dict(common, kind="PEMP", size=size, set="simple", seed=seed)
             for size in SMALLER_SIZES for seed in cfg["seeds"]]
    return jobs


def example_test_indices(setup: PeriodicSetup, n_obs=(5, 20)) -> list[int]:
    """One test per cycle count (in order) with ``n_obs[0]``..``n_obs[1]`` observed points."""
    labels = setup.test.labels[setup.tests.traj]
    counts = setup.tests.n_obs
    out = []
    for c in np.unique(setup.test.labels):
        hit = np.flatnonzero((labels == c) & (counts >= n_obs[0]) & (counts <= n_obs[1]))
        if hit.size:
            out.append(int(hit[0]))
    return out


def _grid_worker(job: dict) -> dict:
    """One training; returns JSON-friendly results (no model)."""
    job = dict(job)
    setup = periodic_setup(job.pop("set"), **job.pop("setup", {}))
    kind = job.pop("kind")
    run = train_periodic(kind, setup, **job)
    run.pop("model")
    history = run.pop("history")
    run["history"] = {"iters": history.iters, "loss": history.loss, "wall_s": history.wall_s}
    run["unobserved"] = run["unobserved"].tolist()
    run["full"] = run["full"].tolist()
    run["examples"] = [np.asarray(e).tolist() for e in run["examples"]]
    return run


def run_periodic_grid(jobs, processes: int = 2) -> list[dict]:
    """Run :func:`train_periodic` for every job dict in ``processes`` one-thread processes.

    Each job holds ``kind``, ``set`` (a set name), ``n_iters`` and optionally ``seed``,
    ``size``, ``eval_every``, recipe overrides and ``setup`` (keyword arguments of
    :func:`periodic_setup`).  Results come back in the order of ``jobs`` with per-test scores
    and histories as lists.  Small networks spend most of a step in framework overhead, so two
    one-thread trainings side by side take about as long as one (:func:`lfdbook.runner.run_jobs`).
    """
    from lfdbook.runner import run_jobs

    jobs = [dict(j) for j in jobs]
    if not jobs:
        raise ValueError("jobs is empty")
    for j, job in enumerate(jobs):
        missing = {"kind", "set", "n_iters"} - set(job)
        if missing:
            raise ValueError(f"jobs[{j}] lacks {sorted(missing)}")
    processes = check_positive_int("processes", processes)
    return run_jobs(_grid_worker, jobs, processes=processes, desc="trainings", progress=False)


# -- the contextual ProMP ---------------------------------------------------------------------

def promp_baseline(setup: PeriodicSetup, counts=DEFAULT_COUNTS) -> dict:
    """The contextual ProMP of Section 5.3, scored three ways on ``setup.tests``.

    * ``"ProMP"``: basis count chosen on the validation tests, refitted on all of ``train``,
      conditioned on ``g`` and on the observed points (the honest baseline);
    * ``"ProMP (oracle count)"``: the count that is best on the test set itself, the thesis'
      "best of 30" (optimistic), also conditioned on the observations;
    * ``"ProMP (frequency only)"``: the validation-selected ProMP conditioned on ``g`` alone,
      which is what the author's test measured (the observations were dropped).

    Returns a dict of ``{name: {"count", "unobserved", "full"}}`` plus the two sweeps.
    """
    start = time.perf_counter()
    sweep = sweep_basis_counts(setup.fit_part, setup.val, setup.val_tests, counts)
    oracle = oracle_best_on(setup.train, setup.test, setup.tests, counts)
    chosen = ProMP(sweep.best, contextual=True).fit(setup.train)
    best = ProMP(oracle.best, contextual=True).fit(setup.train)

    def context_only(ot, oy, qt, ctx):
        return chosen.predict(ot[:0], oy[:0], qt, ctx)

    out = {}
    for name, count, predict in (("ProMP", sweep.best, chosen.predict),
                                 ("ProMP (oracle count)", oracle.best, best.predict),
                                 ("ProMP (frequency only)", sweep.best, context_only)):
        scores = periodic.score_periodic_tests(predict, setup.test, setup.tests)
        out[name] = {"count": int(count), "unobserved": scores.unobserved,
                     "full": scores.full}
    out["sweeps"] = {"validation": sweep, "oracle": oracle}
    out["wall_s"] = time.perf_counter() - start
    return out


# -- Table 5.1 and Figure 5.4 -----------------------------------------------------------------

def _runs_of(runs, kind, set_name, size="thesis"):
    return [r for r in runs if r["kind"] == kind and r["set"] == set_name and r["size"] == size]


def table_5_1(runs, promps: dict) -> dict:
    """Table 5.1 from the network ``runs`` and ``promps = {set_name: promp_baseline(...)}``.

    Returns ``{"rows": [ResultRow], "table": [dict], "tests": {set: {...}}}``: one row per
    (method, set, metric) with mean ± std over seeds (metric ``whole_trajectory_error`` is the
    whole-trajectory MSE of the thesis' table, ``unobserved_mse`` the MSE on the points not
    observed), a tidy table, and the significance tests of PEMP against CNMP and ProMP on the
    unobserved points.
    """
    rows, table, tests = [], [], {}
    for set_name, promp in promps.items():
        methods = {}
        for kind in ("PEMP", "CNMP"):
            group = _runs_of(runs, kind, set_name)
            if group:
                methods[kind] = group
        for name in ("ProMP", "ProMP (oracle count)", "ProMP (frequency only)"):
            methods[name] = [promp[name]]
        for name, group in methods.items():
            entry = {"method": name, "set": set_name, "n": len(group)}
            for metric, field in (("whole_trajectory_error", "full"),
                                  ("unobserved_mse", "unobserved")):
                # the thesis' "±": the spread over the tests of the seed-averaged errors
                test_std = float(np.mean([r[field] for r in group], axis=0).std())
                row = ResultRow.over_seeds(name, set_name, metric,
                                           [np.mean(r[field]) for r in group],
                                           test_std=test_std)
                rows.append(row)
                entry[metric] = row.mean
                entry[metric + "_std"] = row.std
                entry[metric + "_test_std"] = test_std
            table.append(entry)
        if "PEMP" in methods:
            pemp = [r["unobserved"] for r in methods["PEMP"]]
            tests[set_name] = {
                other: compare_methods(pemp, [r["unobserved"] for r in methods[other]])
                for other in ("CNMP", "ProMP", "ProMP (frequency only)") if other in methods}
    return {"rows": rows, "table": table, "tests": tests}


def smoothed(values, window: int = 25) -> np.ndarray:
    """Trailing moving average (the first points average what is there so far)."""
    values = np.asarray(values, float)
    if values.size == 0:
        return values
    window = check_positive_int("window", window)
    c = np.cumsum(np.insert(values, 0, 0.0))
    idx = np.arange(1, values.size + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def iterations_to_reach(iters, loss, level: float, window: int = 25) -> int | None:
    """First logged iteration at which the smoothed ``loss`` is at or below ``level``."""
    s = smoothed(loss, window)
    hit = np.flatnonzero(s <= level)
    return int(np.asarray(iters)[hit[0]]) if hit.size else None


def rounded(obj, digits: int = 5):
    """``obj`` (nested dicts/lists of numbers) with floats rounded to ``digits`` significant
    digits, for compact JSON."""
    if isinstance(obj, float):
        return float(f"{obj:.{digits}g}")
    if isinstance(obj, dict):
        return {k: rounded(v, digits) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [rounded(v, digits) for v in obj]
    return obj


def figure_5_4(runs, set_name: str = "simple", window: int = 25) -> dict:
    """Training curves and convergence numbers of Figure 5.4 on ``set_name``.

    For every seed of CNMP (thesis size), the *final loss* is the smoothed loss at its last
    logged iteration; ``pemp_iters_to_cnmp_final`` is the iteration at which the PEMP of the
    same seed first reaches it (``None`` if never), and ``fraction`` that iteration over
    CNMP's total.  The same is done for the smaller PEMPs when they were run.
    """
    out = {"set": set_name, "window": window, "curves": [], "convergence": []}
    for r in runs:
        if r["set"] != set_name:
            continue
        h = r["history"]
        out["curves"].append({"kind": r["kind"], "size": r["size"], "seed": r["seed"],
                              "n_params": r["n_params"], "iters": list(h["iters"]),
                              "wall_s": list(h["wall_s"]),
                              "loss": smoothed(h["loss"], window).tolist(),
                              "heldout_iters": list(r["curve"]["iters"]),
                              "heldout_unobserved": list(r["curve"]["unobserved"])})
    for cnmp in _runs_of(runs, "CNMP", set_name):
        h = cnmp["history"]
        final = float(smoothed(h["loss"], window)[-1])
        for size in ("thesis", *SMALLER_SIZES):
            for pemp in _runs_of(runs, "PEMP", set_name, size):
                if pemp["seed"] != cnmp["seed"]:
                    continue
                ph = pemp["history"]
                reach = iterations_to_reach(ph["iters"], ph["loss"], final, window)
                k = None if reach is None else int(np.searchsorted(ph["iters"], reach))
                out["convergence"].append({
                    "seed": cnmp["seed"], "pemp_size": size, "cnmp_final_loss": final,
                    "cnmp_iters": int(h["iters"][-1]), "pemp_iters_to_cnmp_final": reach,
                    "fraction": None if reach is None else reach / h["iters"][-1],
                    "pemp_seconds_to_cnmp_final": None if reach is None
                    else float(ph["wall_s"][k]),
                    "cnmp_seconds": float(h["wall_s"][-1]),
                    "pemp_params": pemp["n_params"], "cnmp_params": cnmp["n_params"]})
    return out
