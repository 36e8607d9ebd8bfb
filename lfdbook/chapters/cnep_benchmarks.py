"""The experiments of Chapter 4's synthetic benchmarks: Tables 4.1-4.3 and Figures 4.5-4.7.

Every function here is used by notebooks ``04a``/``04b``, by ``tests/`` and by the reproduction
report, so all of them see the same data, models, budgets and scores.

Protocol (Section 4.4.3, :mod:`lfdbook.evaluation.cnep_protocol`)
    Six seeded data sets with 50 saved via-point tests each.  A model is conditioned on a test's
    two points (an intermediate one where two modes come close, and the end point) and scored
    against the training demonstration nearest to them: ``mad`` (mean absolute deviation, the
    number the thesis' tables report under the name "MSE") and ``mse`` (mean squared error to
    that demonstration).  Sizes (ProMP basis count, GMM components) are chosen on tests drawn
    the same way on the held-out validation split, never on the test set.

Neural models (:func:`make_model`, :func:`train_job`)
    The thesis' sizes: one hidden layer of 128 in the encoder and in each expert, latent 128;
    ``K = 2`` experts on the unimodal and bimodal sets and ``K = 4`` on the multimodal one (the
    author's ~51k and ~85k parameters).  The CNMP baseline has the same encoder and one hidden
    layer in its query network widened until it has as many parameters as the CNEP it is
    compared with (:func:`matched_cnmp_width`).  Every network takes the positional-encoding
    phase of Eq. 5.1 instead of the raw time (16 features): with raw time neither model learns
    these sets within a CPU budget (:mod:`lfdbook.chapters.cnp_from_scratch`).  Recipe: the author's
    (batch 32, ``n_max = m_max = 10``, Adam 3e-4; unimodal batch 6, ``n_max = m_max = 6``, Adam
    1e-4), the best weights by validation error kept, one set of context times per batch for CNEP
    (its gate needs it) and per sample for CNMP (its better setting).

Variants (Table 4.2)
    ``CNEP-Uni`` drops the batch-entropy term (``a2 = 0``), ``CNEP-UnSpec`` the individual one
    (``a3 = 0``), ``CNEP-Rec`` both.  ``CNEP-MoE`` is *the same trained CNEP* read out as the
    gate-weighted mixture of its experts instead of the winner-take-all expert: the training
    loss does not depend on the read-out, so scoring one network both ways is a paired
    comparison of the two read-outs alone.

Grid runs (:func:`run_grid`)
    Every training is a job dict; jobs run in one-thread worker processes (two side by side
    finish in about the time of one two-thread run) and each result is cached on disk under a
    hash of its job, so an interrupted ``full`` run resumes where it stopped and the notebooks,
    ``python -m lfdbook.chapters.cnep_benchmarks`` and the tests share finished trainings.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lfdbook import paths
from lfdbook.chapters.common import (
    ENCODER_WIDTHS,
    LATENT_DIM,
    VARIANT_WEIGHTS,
    make_cnep,
    matched_cnmp_width,
    mode_gates,
    phase_for,
    score_model,
)
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation import cnep_protocol, protocols
from lfdbook.evaluation.stats import compare_methods
from lfdbook.models.cnep import AUTHOR_COEFFICIENTS, CNEP, LossWeights
from lfdbook.models.cnp import CNMP
from lfdbook.models.sizing import n_params
from lfdbook.profiles import get_profile
from lfdbook.seeding import check_seed, seed_everything
from lfdbook.training import fit
from lfdbook.validation import check_instance, check_positive_int

#: The author's recipes (Section 4.4.3 and the public code).
RECIPES = {
    "unimodal": {"batch_size": 6, "n_max": 6, "m_max": 6, "lr": 1e-4},
    "default": {"batch_size": 32, "n_max": 10, "m_max": 10, "lr": 3e-4},
}
#: Experts of "CNEP" per data set in Tables 4.1 and 4.2 (Table 4.3 sets K explicitly).
DEFAULT_EXPERTS = {"unimodal": 2, "bimodal": 2, "multimodal": 4,
                   "modes_2": 2, "modes_4": 4, "modes_6": 6}

NEURAL_METHODS = ("CNMP", *VARIANT_WEIGHTS)
#: Methods :func:`train_job` trains (Stable MP is a seeded neural baseline, too).
TRAINED_METHODS = (*NEURAL_METHODS, "Stable MP")
#: Stable MP's iterations per profile do not follow the CNEP budget (its defaults: 3000).
STABLE_MP_ITERS = 3000
#: Tests whose predictions every training keeps (Figure 4.7's example rows).
N_EXAMPLES = 3

#: Where :func:`run_grid` caches finished trainings.
CACHE_DIR = paths.CACHE_DIR / "cnep"
#: The modules whose source (with everything they import) keys a cached result.
SOURCES = ("lfdbook.chapters.cnep_benchmarks",)


def recipe_for(dataset: str) -> dict:
    """The training recipe for ``dataset`` (a copy)."""
    cnep_protocol.dataset_spec(dataset)
    return dict(RECIPES["unimodal" if dataset == "unimodal" else "default"])


def make_model(method: str, dataset: str, n_experts: int | None = None,
               weights: tuple[float, float, float] | None = None):
    """The network of ``method`` (one of :data:`NEURAL_METHODS`) for ``dataset``.

    ``n_experts`` defaults to :data:`DEFAULT_EXPERTS`; for CNMP it is the CNEP whose parameter
    count the CNMP matches.  ``weights``: a CNEP's three loss coefficients ``(a1, a2, a3)`` of
    Eq. 4.2 instead of the author's (the coefficient search).
    """
    spec = cnep_protocol.dataset_spec(dataset)
    n_steps = spec().n_steps
    k = DEFAULT_EXPERTS[dataset] if n_experts is None else check_positive_int(
        "n_experts", n_experts)
    if method == "CNMP":
        return CNMP(d_y=1, encoder_widths=ENCODER_WIDTHS, latent_dim=LATENT_DIM,
                    decoder_widths=(matched_cnmp_width(k, n_steps),), phase=phase_for(n_steps))
    if method in VARIANT_WEIGHTS:
        return make_cnep(k, n_steps, method,
                         None if weights is None else LossWeights(*map(float, weights)))
    raise ValueError(f"method must be one of {list(NEURAL_METHODS)}, got {method!r}")


# -- one training ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class JobData:
    """What one job trains, validates and is scored on, resolved once from its data set's name
    (:func:`job_data`); the cache key and the training both read it."""

    train: Demonstrations
    val: Demonstrations
    tests: list
    recipe: dict


def job_data(job: dict) -> JobData:
    """The training and validation splits, the saved tests and the recipe of ``job``."""
    job = check_job(job)
    train, val = cnep_protocol.cnep_dataset(job["dataset"])
    return JobData(train, val, cnep_protocol.tests_for(job["dataset"]),
                   recipe_for(job["dataset"]))


def train_job(job: dict, *, progress: bool = False, keep_model: bool = False,
              gate_every: int = 0, data: JobData | None = None) -> dict:
    """Train and score one network described by ``job``.

    ``job``: ``method`` (:data:`NEURAL_METHODS`), ``dataset``, ``n_iters``, ``seed`` and
    optionally ``n_experts`` and ``weights`` (a CNEP's loss coefficients; such a job is also
    scored on the validation via-point tests, ``val_mad``, which is what the coefficient search
    reads).  Returns the job's keys plus ``n_params``, ``wall_s`` (training
    only), per-test ``mad``/``mse`` (and ``moe_mad``/``moe_mse``, ``routing`` and ``usage`` for
    a CNEP), the loss ``history`` and, with ``gate_every``, ``gate_trace``: the mean gate
    probabilities of each mode's validation demonstrations every ``gate_every`` iterations.
    ``data``: the job's :func:`job_data`, when the caller has it already.
    """
    job = check_job(job)
    data = job_data(job) if data is None else data
    if not isinstance(data, JobData):
        raise TypeError(f"data must be a JobData, got {type(data).__name__}")
    train, val, tests = data.train, data.val, data.tests
    if job["method"] == "Stable MP":
        return _train_stable_mp(job, train, tests, progress=progress, keep_model=keep_model)
    seed_everything(job["seed"])
    model = make_model(job["method"], job["dataset"], job.get("n_experts"), job.get("weights"))
    is_cnep = isinstance(model, CNEP)
    trace = {"iters": [], "gate": []}
    gate_rng_seed = 11

    def record_gate(i, m, history):
        trace["iters"].append(i)
        trace["gate"].append(mode_gates(m, val, seed=gate_rng_seed).tolist())
        m.train()
        return False

    start = time.perf_counter()
    history = fit(model, train, val, n_iters=job["n_iters"], seed=job["seed"],
                  shared_times=is_cnep, progress=progress,
                  callback=record_gate if (gate_every and is_cnep) else None,
                  callback_every=gate_every or 100, **data.recipe)
    wall = time.perf_counter() - start
    model.eval()
    out = dict(job, n_params=n_params(model), wall_s=wall, **score_model(model, train, tests))
    out["examples"] = [np.asarray(model.predict(t.obs_t, t.obs_y, train.t).mean)[:, 0].tolist()
                       for t in tests[:N_EXAMPLES]]
    if "weights" in job:
        out["val_mad"] = score_model(model, train, validation_tests(job["dataset"]))["mad"]
    if is_cnep:
        moe = score_model(model, train, tests, mode="moe")
        out["moe_mad"], out["moe_mse"] = moe["mad"], moe["mse"]
        acc, experts = protocols.routing_accuracy(model, val, n_obs=3,
                                                   rng=np.random.default_rng(7))
        out["routing"] = float(acc)
        out["usage"] = np.bincount(experts, minlength=model.n_experts).tolist()
    out["history"] = {"iters": list(history.iters), "loss": list(history.loss),
                      "val_iters": list(history.val_iters), "val_mse": list(history.val_mse)}
    if gate_every and is_cnep:
        out["gate_trace"] = trace
    if keep_model:
        out["model"] = model
    return out


def _train_stable_mp(job, train, tests, *, progress, keep_model) -> dict:
    from lfdbook.baselines.stable_mp import StableMP

    model = StableMP().fit(train, n_iters=job["n_iters"], seed=job["seed"], progress=progress)
    # every test's rollouts in one batch (StableMP.predict_many), handed to the protocol in
    # the order it asks for them
    preds = model.predict_many([(t.obs_t, t.obs_y) for t in tests], train.t)
    ordered = iter(preds)
    res = protocols.evaluate_via_point_tests(lambda *_: next(ordered), train, tests)
    out = dict(job, n_params=n_params(model.net_), wall_s=float(model.history_["wall_s"]),
               mad=res["mad"].tolist(), mse=res["mse"].tolist(),
               examples=[p[:, 0].tolist() for p in preds[:N_EXAMPLES]])
    if keep_model:
        out["model"] = model
    return out


def check_job(job) -> dict:
    """Validate a job dict (TypeError / ValueError naming the bad key)."""
    if not isinstance(job, dict):
        raise TypeError(f"a job must be a dict, got {type(job).__name__}")
    missing = {"method", "dataset", "n_iters", "seed"} - set(job)
    if missing:
        raise ValueError(f"job lacks {sorted(missing)}: {job}")
    unknown = set(job) - {"method", "dataset", "n_iters", "seed", "n_experts", "weights"}
    if unknown:
        raise ValueError(f"job has unknown keys {sorted(unknown)}")
    if job["method"] not in TRAINED_METHODS:
        raise ValueError(f"job['method'] must be one of {list(TRAINED_METHODS)}, "
                         f"got {job['method']!r}")
    cnep_protocol.dataset_spec(job["dataset"])
    out = dict(job, n_iters=check_positive_int("job['n_iters']", job["n_iters"]),
               seed=check_seed(job["seed"]))
    if "n_experts" in job:
        out["n_experts"] = check_positive_int("job['n_experts']", job["n_experts"])
    if "weights" in job:
        w = job["weights"]
        if job["method"] != "CNEP":
            raise ValueError(f"job['weights'] is for method 'CNEP', got {job['method']!r}")
        if isinstance(w, (str, bytes)) or not hasattr(w, "__len__") or len(w) != 3:
            raise ValueError(f"job['weights'] must be three loss coefficients, got {w!r}")
        lw = LossWeights(*map(float, w))  # (ValueError for a negative one)
        out["weights"] = [lw.rec, lw.batch, lw.ind]
    return out


def budget_curve(job: dict, every: int) -> dict:
    """Train ``job`` and score it on the saved tests every ``every`` iterations.

    The scores are those of the weights at that iteration (no best-model restore), so the
    curve shows how the via-point error of a method develops with the training budget.
    Returns ``{"job", "iters", "mad", "mse", "wall_s"}`` (MAD and MSE are test means).
    """
    import torch

    job = check_job(job)
    if job["method"] == "Stable MP":
        raise ValueError("budget_curve trains the networks of NEURAL_METHODS, not Stable MP")
    every = check_positive_int("every", every)
    torch.set_num_threads(1)
    data = job_data(job)
    train, tests = data.train, data.tests
    seed_everything(job["seed"])
    model = make_model(job["method"], job["dataset"], job.get("n_experts"))
    curve = {"iters": [], "mad": [], "mse": []}

    def evaluate(i, m, history):
        scores = score_model(m, train, tests)
        m.train()
        curve["iters"].append(i)
        curve["mad"].append(float(np.mean(scores["mad"])))
        curve["mse"].append(float(np.mean(scores["mse"])))
        return False

    start = time.perf_counter()
    fit(model, train, None, n_iters=job["n_iters"], seed=job["seed"],
        shared_times=isinstance(model, CNEP), progress=False, callback=evaluate,
        callback_every=every, restore_best=False, **data.recipe)
    return {"job": job, **curve, "wall_s": time.perf_counter() - start}


def _curve_worker(args) -> dict:
    return budget_curve(*args)


def budget_curves(jobs, every: int, processes: int = 2) -> list[dict]:
    """:func:`budget_curve` for several jobs in one-thread worker processes
    (:func:`lfdbook.runner.run_jobs`)."""
    from lfdbook.runner import run_jobs

    jobs = [check_job(j) for j in jobs]
    if not jobs:
        raise ValueError("jobs is empty")
    return run_jobs(_curve_worker, [(j, every) for j in jobs], processes=max(1, processes),
                    desc="budget curves", progress=False)


# -- many trainings -------------------------------------------------------------------------------
def job_name(job: dict) -> str:
    """A readable prefix of a job's cache entry (dataset, method, K, seed, iterations)."""
    job = check_job(job)
    k = f"K{job['n_experts']}_" if "n_experts" in job else ""
    w = "w" + "-".join(f"{v:.4g}" for v in job["weights"]) + "_" if "weights" in job else ""
    return f"{job['dataset']}_{job['method']}_{k}{w}s{job['seed']}_{job['n_iters']}"


def job_cache_key(job: dict, data: JobData | None = None) -> dict:
    """Everything that decides a job's result besides the source: the job, the network's config
    (none for Stable MP, whose settings are in its source), the recipe and the digest of the
    bytes of the training and validation sets and the saved tests (``data``: the job's
    :func:`job_data`, resolved here when not given)."""
    import torch

    from lfdbook.cache import data_digest

    job = check_job(job)
    data = job_data(job) if data is None else data
    config = None
    if job["method"] != "Stable MP":
        with torch.random.fork_rng(devices=[]):  # building a network draws from the RNG
            config = make_model(job["method"], job["dataset"], job.get("n_experts"),
                                job.get("weights")).config()
    return {"job": job, "config": config, "recipe": data.recipe,
            "data": data_digest([(d.Y, d.t, d.labels) for d in (data.train, data.val)],
                                data.tests)}


def _save_json(folder: Path, result: dict) -> None:
    (folder / "result.json").write_text(json.dumps(result))


def _load_json(folder: Path) -> dict:
    return json.loads((folder / "result.json").read_text())


def cached_train_job(job: dict, cache_dir: str | Path | None = CACHE_DIR) -> dict:
    """:func:`train_job`, its result kept in ``cache_dir`` (``None``: not kept).

    The result is read back only when the job, the network's config, the recipe, the data
    and the source of this module (and of everything it imports) are unchanged
    (:func:`job_cache_key`, :func:`lfdbook.cache.train_or_load`).
    """
    from lfdbook.cache import train_or_load

    job = check_job(job)
    data = job_data(job)  # resolved once: the key and the training read the same arrays
    return train_or_load(job_name(job), job_cache_key(job, data),
                         lambda: train_job(job, data=data),
                         save=_save_json, load=_load_json, sources=SOURCES,
                         cache_dir=cache_dir)


def _worker(args) -> dict:
    job, cache_dir = args
    return cached_train_job(job, cache_dir)


def run_grid(jobs, *, processes: int = 2, cache_dir: str | Path | None = CACHE_DIR,
             progress: bool = True) -> list[dict]:
    """Run :func:`train_job` for every job in ``processes`` one-thread worker processes
    (:func:`lfdbook.runner.run_jobs`).

    Results come back in the order of ``jobs``.  With ``cache_dir`` (default
    :data:`CACHE_DIR`; ``None`` disables it) each result is kept (:func:`cached_train_job`) and
    read back instead of retrained next time.
    """
    from lfdbook.runner import run_jobs

    jobs = [check_job(j) for j in jobs]
    if not jobs:
        raise ValueError("jobs is empty")
    processes = check_positive_int("processes", processes)
    args = [(j, None if cache_dir is None else str(cache_dir)) for j in jobs]
    return run_jobs(_worker, args, processes=processes, desc="trainings", progress=progress)


# -- the classical baselines ---------------------------------------------------------------------
#: Validation via-point tests per data set for choosing baseline sizes.
N_VAL_TESTS = 20
#: Random initialisations of the GMM baselines (the best on validation is kept).
CLASSICAL_METHODS = ("ProMP", "GMM-GMR", "GMR (time input)")


def validation_tests(dataset: str, n_tests: int = N_VAL_TESTS):
    """Via-point tests drawn like the test set's, on the validation split (seed 2)."""
    return cnep_protocol.make_tests(dataset, n_tests, seed=2, split="val")


#: Candidate sizes of the ``"small"`` sweep (the smoke profile); ``"full"`` uses the defaults.
SMALL_SWEEP = {"ProMP": (8, 15, 30), "GMM-GMR": (1, 2, 4), "GMR (time input)": (4, 8)}


def classical_baselines(dataset: str, *, methods=CLASSICAL_METHODS,
                        sweep: str = "full") -> dict[str, dict]:
    """ProMP, the author's GMM-GMR (a GMM over whole trajectories) and time-input GMR.

    Each model's size (basis count, components) is chosen on :func:`validation_tests` among
    the defaults of :mod:`lfdbook.baselines.promp` and :mod:`lfdbook.baselines.gmm_gmr`
    (``sweep="full"``) or the few sizes of
    :data:`SMALL_SWEEP` (``"small"``, for the smoke profile), then
    the chosen model (fitted on the training split) is scored on the saved test set.  These
    fits are deterministic, so each method has one "run".  Returns ``{method: run}`` with
    ``mad``/``mse`` per test, ``examples``, ``size``, the sweep's ``candidates`` and ``val_mad``,
    and ``wall_s``.
    """
    from lfdbook.baselines import gmm_gmr as mb
    from lfdbook.baselines.promp import sweep_basis_counts

    unknown = set(methods) - set(CLASSICAL_METHODS)
    if unknown:
        raise ValueError(f"methods must be among {CLASSICAL_METHODS}, got {sorted(unknown)}")
    if sweep not in ("full", "small"):
        raise ValueError(f"sweep must be 'full' or 'small', got {sweep!r}")
    train, val = cnep_protocol.cnep_dataset(dataset)
    tests = cnep_protocol.tests_for(dataset)
    val_tests = validation_tests(dataset)
    small = sweep == "small"
    sweeps = {
        "ProMP": lambda: sweep_basis_counts(
            train, val, val_tests, SMALL_SWEEP["ProMP"] if small else None, tie_rtol=0.01),
        "GMM-GMR": lambda: mb.select_gmm_components(
            train, val, val_tests, SMALL_SWEEP["GMM-GMR"] if small else None),
        "GMR (time input)": lambda: mb.select_gmm_components(
            train, val, val_tests, SMALL_SWEEP["GMR (time input)"] if small else None,
            model_class=mb.TimeGMR),
    }
    out = {}
    for method in methods:
        start = time.perf_counter()
        sweep = sweeps[method]()
        res = protocols.evaluate_via_point_tests(sweep.model.predict, train, tests)
        out[method] = {
            "method": method, "dataset": dataset, "seed": 0, "size": int(sweep.best),
            "candidates": np.asarray(sweep.candidates).tolist(),
            "val_mad": np.asarray(sweep.score).tolist(),
            "mad": res["mad"].tolist(), "mse": res["mse"].tolist(),
            "examples": [np.asarray(sweep.model.predict(t.obs_t, t.obs_y, train.t))[:, 0]
                         .tolist() for t in tests[:N_EXAMPLES]],
            "wall_s": time.perf_counter() - start}
    return out


# -- tables ---------------------------------------------------------------------------------------
def select_runs(runs, method: str, dataset: str, n_experts: int | None = None) -> list[dict]:
    """The runs of ``method`` on ``dataset`` (with ``n_experts`` experts, default K)."""
    if n_experts is None:
        n_experts = DEFAULT_EXPERTS.get(dataset)
    out = []
    for r in runs:
        if r["method"] != method or r["dataset"] != dataset:
            continue
        if method.startswith("CNEP") and r.get("n_experts", DEFAULT_EXPERTS[dataset]) != n_experts:
            continue
        out.append(r)
    return out


def _moe_view(runs) -> list[dict]:
    return [dict(r, mad=r["moe_mad"], mse=r["moe_mse"]) for r in runs]


def _summarise(methods: dict[str, list[dict]], column: str, rows: list, table: list) -> None:
    from lfdbook.results import ResultRow

    for name, group in methods.items():
        if not group:
            continue
        entry = {"method": name, "dataset": column, "n": len(group)}
        for metric, field in (("nearest_demo_mad", "mad"), ("nearest_demo_mse", "mse")):
            # the thesis' "±": the spread over the 50 tests (of the seed-averaged errors)
            test_std = float(np.mean([r[field] for r in group], axis=0).std())
            row = ResultRow.over_seeds(name, column, metric, [np.mean(r[field]) for r in group],
                                       test_std=test_std)
            rows.append(row)
            entry[field] = row.mean
            entry[field + "_std"] = row.std
            entry[field + "_test_std"] = test_std
        table.append(entry)


def _compare(methods, best: str, others) -> dict:
    if not methods.get(best):
        return {}
    a = [r["mad"] for r in methods[best]]
    return {o: compare_methods(a, [r["mad"] for r in methods[o]])
            for o in others if methods.get(o)}


def table_4_1(runs, classical: dict[str, dict]) -> dict:
    """Table 4.1 from the trained ``runs`` and ``classical = {dataset: classical_baselines()}``.

    Returns ``{"rows": [ResultRow], "table": [dict], "tests": {dataset: {other: {...}}}}``:
    mean ± std over seeds of the per-seed mean MAD (``nearest_demo_mad``, the thesis' number)
    and MSE, a tidy table (with the spread over tests, the thesis' ±), and one-sided tests of
    CNEP against every other method (:func:`lfdbook.evaluation.stats.compare_methods` on
    MAD).
    """
    rows, table, tests = [], [], {}
    for d in TABLE_4_1_SETS:
        methods = {m: [classical[d][m]] for m in CLASSICAL_METHODS if m in classical.get(d, {})}
        for m in ("CNMP", "Stable MP", "CNEP"):
            methods[m] = select_runs(runs, m, d)
        _summarise(methods, d, rows, table)
        tests[d] = _compare(methods, "CNEP", [m for m in methods if m != "CNEP"])
    return {"rows": rows, "table": table, "tests": tests}


def table_4_2(runs) -> dict:
    """Table 4.2: the loss ablations and the mixture read-out against CNEP (see table_4_1)."""
    rows, table, tests = [], [], {}
    for d in TABLE_4_1_SETS:
        methods = {m: select_runs(runs, m, d) for m in ("CNEP-Uni", "CNEP-UnSpec", "CNEP-Rec")}
        methods["CNEP-MoE"] = _moe_view(select_runs(runs, "CNEP", d))
        methods["CNEP"] = select_runs(runs, "CNEP", d)
        _summarise(methods, d, rows, table)
        tests[d] = _compare(methods, "CNEP", [m for m in methods if m != "CNEP"])
    return {"rows": rows, "table": table, "tests": tests}


def table_4_3(runs) -> dict:
    """Table 4.3: CNEP with 2, 4 and 8 experts on 2, 4 and 6 modes; tests of 4 and 8 vs 2."""
    rows, table, tests = [], [], {}
    for column, d in TABLE_4_3_SETS.items():
        methods = {f"CNEP-{k}": select_runs(runs, "CNEP", d, k) for k in TABLE_4_3_EXPERTS}
        _summarise(methods, column, rows, table)
        tests[column] = {f"CNEP-{k} vs CNEP-2": _compare(methods, f"CNEP-{k}", ["CNEP-2"])
                         .get("CNEP-2") for k in (4, 8) if methods.get(f"CNEP-{k}")}
    return {"rows": rows, "table": table, "tests": tests}


#: What :func:`table_lines`, :func:`comparison_lines` and :func:`table_mad` read.
_TABLE_KIND = "a table from table_4_1, table_4_2 or table_4_3 (a dict)"


def table_lines(result: dict, title: str) -> list[str]:
    """The rows of a table (:func:`table_4_1`, :func:`table_4_2`, :func:`table_4_3`) as text.

    Parameters
    ----------
    result : dict
        The table.
    title : str
        The first line.

    Returns
    -------
    list of str
        The title, a header and one line per (method, set): MAD ± std over seeds, the spread
        over tests (the thesis' ±), MSE ± std over seeds and the number of seeds.

    Raises
    ------
    TypeError
        If ``result`` is not such a table.
    """
    lines = [title, f"{'method':17s} {'set':11s} {'MAD':>16s} {'± over tests':>13s} "
                    f"{'MSE':>19s} {'n':>3s}"]
    for e in check_instance("result", result, dict, _TABLE_KIND)["table"]:
        lines.append(f"{e['method']:17s} {e['dataset']:11s} {e['mad']:8.4f} ± "
                     f"{e['mad_std']:.4f} {e['mad_test_std']:13.4f} {e['mse']:10.5f} ± "
                     f"{e['mse_std']:.5f} {e['n']:3d}")
    return lines


def comparison_lines(result: dict, best: str) -> list[str]:
    """The tests of a table as text, one line per comparison.

    Parameters
    ----------
    result : dict
        The table (:func:`table_4_1`, :func:`table_4_2`, :func:`table_4_3`).
    best : str
        The method the others are compared with (the label is ``"<best> vs <other>"`` unless
        the table's key already names both).

    Returns
    -------
    list of str
        MAD ratio, share of tests won, Wilcoxon p and Welch p over seeds (``n/a`` when there
        is one seed); empty when the table has no tests.

    Raises
    ------
    TypeError
        If ``result`` is not such a table.
    """
    lines = []
    for column, versus in check_instance("result", result, dict, _TABLE_KIND)["tests"].items():
        for other, res in versus.items():
            if res is None:
                continue
            welch = "n/a" if res["welch_p"] is None else f"{res['welch_p']:.2g}"
            label = other if " vs " in other else f"{best} vs {other}"
            lines.append(f"{column:11s} {label:25s}: MAD ratio {res['ratio']:6.3f}, "
                         f"better on {100 * res['tests_won']:3.0f} % of tests, Wilcoxon p "
                         f"{res['wilcoxon_p']:.2g}, Welch over seeds p {welch}")
    return lines


def table_mad(result: dict, method: str, column: str) -> float | None:
    """The mean MAD of ``method`` on ``column`` in a table, or ``None`` when it has no such
    row."""
    for e in check_instance("result", result, dict, _TABLE_KIND)["table"]:
        if e["method"] == method and e["dataset"] == column:
            return e["mad"]
    return None


# -- profiles and the jobs of each table -----------------------------------------------------------
#: Budgets per profile: network iterations, Stable MP iterations, seeds, and whether the tables
#: use every data set.  ``full`` is what ``results/`` holds.  ``quick`` runs every step in a
#: few minutes, at a budget where the networks have not learned the sets yet (4000 iterations:
#: bimodal CNEP 0.56, CNMP 0.35); the effects need ``full`` (the regression test shows the
#: bimodal one at 15k).  ``smoke`` only runs every cell.
CNEP_PROFILES = {
    "smoke": {"n_iters": 50, "stable_iters": 20, "seeds": (0,), "processes": 2,
              "sets_4_2": ("multimodal",), "sets_4_3": ("6_modes",), "sweep": "small"},
    "quick": {"n_iters": 4000, "stable_iters": 800, "seeds": (0,), "processes": 2,
              "sets_4_2": ("multimodal",), "sets_4_3": ("6_modes",), "sweep": "small"},
    "full": {"n_iters": 30000, "stable_iters": STABLE_MP_ITERS, "seeds": (0, 1, 2),
             "processes": 2, "sets_4_2": ("unimodal", "bimodal", "multimodal"),
             "sets_4_3": ("2_modes", "4_modes", "6_modes"), "sweep": "full"},
}
TABLE_4_1_SETS = ("unimodal", "bimodal", "multimodal")
#: Table 4.3's columns: its 4-mode set is the multimodal set of Tables 4.1/4.2 (same data and
#: tests), so those trainings are shared.
TABLE_4_3_SETS = {"2_modes": "modes_2", "4_modes": "multimodal", "6_modes": "modes_6"}
TABLE_4_3_EXPERTS = (2, 4, 8)


def profile_settings(profile: str, seed: int = 0) -> dict:
    """A copy of :data:`CNEP_PROFILES` for ``profile`` (ValueError for an unknown one), its
    training seeds shifted by the notebook's ``seed`` (:func:`lfdbook.seeding.shifted_seeds`)."""
    from lfdbook.seeding import shifted_seeds

    cfg = dict(CNEP_PROFILES[get_profile(profile).name])
    cfg["seeds"] = shifted_seeds(cfg["seeds"], seed)
    return cfg


def table_jobs(table: str, profile: str, seed: int = 0) -> list[dict]:
    """The trainings behind ``table`` (``"4.1"``, ``"4.2"`` or ``"4.3"``) under ``profile``, for
    the notebook's ``seed`` (see :func:`profile_settings`)."""
    p = profile_settings(profile, seed)
    jobs = []
    for seed in p["seeds"]:
        if table == "4.1":
            for d in TABLE_4_1_SETS:
                for m in ("CNEP", "CNMP"):
                    jobs.append({"method": m, "dataset": d, "n_iters": p["n_iters"],
                                 "seed": seed})
                jobs.append({"method": "Stable MP", "dataset": d, "n_iters": p["stable_iters"],
                             "seed": seed})
        elif table == "4.2":
            for d in p["sets_4_2"]:
                for m in VARIANT_WEIGHTS:
                    jobs.append({"method": m, "dataset": d, "n_iters": p["n_iters"],
                                 "seed": seed})
        elif table == "4.3":
            for d in (TABLE_4_3_SETS[c] for c in p["sets_4_3"]):
                for k in TABLE_4_3_EXPERTS:
                    job = {"method": "CNEP", "dataset": d, "n_iters": p["n_iters"], "seed": seed}
                    if k != DEFAULT_EXPERTS[d]:
                        job["n_experts"] = k  # the default K is the Table 4.1 job itself
                    jobs.append(job)
        else:
            raise ValueError(f"table must be '4.1', '4.2' or '4.3', got {table!r}")
    return jobs


def all_jobs(profile: str, seed: int = 0) -> list[dict]:
    """Every distinct training of the chapter under ``profile`` (for the notebook's ``seed``),
    Table 4.1's first."""
    from lfdbook.cache import canonical_json

    seen, out = set(), []
    for table in ("4.1", "4.2", "4.3"):
        for job in table_jobs(table, profile, seed):
            key = canonical_json(check_job(job), name="job")
            if key not in seen:
                seen.add(key)
                out.append(job)
    return out


# -- the loss coefficients: a search with Optuna --------------------------------------------------
#: Where the search is done: the multimodal set of Table 4.1, CNEP with K = 4 (the author's
#: coefficients came from a sweep; Section 4.3.2 names Weights & Biases).
SEARCH_DATASET = "multimodal"
#: Ranges of the three coefficients of Eq. 4.2 (before the rescaling by K): the author's values
#: lie well inside.  Adam is almost blind to a common scale of the loss, so what the search
#: really sets are the two ratios a2/a1 and a3/a1.
SEARCH_SPACE = {"rec": (1.0, 30.0), "batch": (0.0, 20.0), "ind": (0.0, 20.0)}
#: The search's study (Optuna's SQLite storage): an interrupted search resumes from it.
SEARCH_STORAGE = CACHE_DIR / "coefficient_search.sqlite3"
#: Notebook 06e's settings: trials, iterations per trial, and the comparison's budget and seeds
#: (``full``: the Table 4.1 budget and seeds, so the author's runs are Table 4.1's own).
SEARCH_PROFILES = {
    "smoke": {"n_trials": 4, "trial_iters": 30, "compare_iters": 60, "seeds": (0,)},
    "quick": {"n_trials": 16, "trial_iters": 800, "compare_iters": 4000, "seeds": (0,)},
    "full": {"n_trials": 40, "trial_iters": 4000, "compare_iters": 30000, "seeds": (0, 1, 2)},
}


def search_job(weights, n_iters: int, seed: int = 0) -> dict:
    """The training of one trial: CNEP on :data:`SEARCH_DATASET` with ``weights``."""
    return check_job({"method": "CNEP", "dataset": SEARCH_DATASET, "n_iters": n_iters,
                      "seed": seed, "weights": list(weights)})


def search_distributions() -> dict:
    """Optuna's distributions of :data:`SEARCH_SPACE` (``rec`` on a log scale)."""
    from optuna.distributions import FloatDistribution

    return {k: FloatDistribution(lo, hi, log=(k == "rec")) for k, (lo, hi) in SEARCH_SPACE.items()}


def search_coefficients(n_trials: int, *, n_iters: int, seed: int = 0, sampler_seed: int = 0,
                        batch: int = 2, storage: str | Path | None = SEARCH_STORAGE,
                        study_name: str | None = None, cache_dir: str | Path | None = CACHE_DIR,
                        engine: str | None = None, progress: bool = True):
    """Search CNEP's loss coefficients with Optuna's TPE sampler; returns the study.

    Each trial trains CNEP on :data:`SEARCH_DATASET` for ``n_iters`` iterations (training seed
    ``seed``) with the trial's coefficients and scores the mean via-point MAD on the
    *validation* tests (:func:`validation_tests`; the test set is never looked at).  Trials run
    ``batch`` at a time as jobs of :func:`lfdbook.runner.run_jobs` (``engine="ray"`` or
    ``LFDBOOK_RUNNER=ray`` spreads them over a Ray cluster), each cached like every training of
    the chapter.  The study lives in the SQLite file ``storage`` (``None``: in memory), so a
    search that stopped resumes: trials left unfinished are run again with their coefficients,
    and the sampler's seed for each new trial is ``sampler_seed`` plus its number, so a search
    resumed between two batches suggests what the uninterrupted one would have.  The study's
    name holds the settings and a digest of this module's source (and of what it imports), so
    changed code starts a new study.  Trial 0 is the author's coefficients
    (:data:`lfdbook.models.cnep.AUTHOR_COEFFICIENTS`), so the search starts from them and its
    best is never worse on validation.  Stops at ``n_trials`` finished trials.
    """
    import optuna
    from optuna.trial import TrialState

    from lfdbook.runner import make_executor, run_jobs

    n_trials = check_positive_int("n_trials", n_trials)
    n_iters = check_positive_int("n_iters", n_iters)
    batch = check_positive_int("batch", batch)
    seed, sampler_seed = check_seed(seed), check_seed(sampler_seed)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if storage is not None:
        Path(storage).parent.mkdir(parents=True, exist_ok=True)
        storage = f"sqlite:///{Path(storage)}"
    from lfdbook.sources import source_digest

    name = study_name or (f"cnep-coefficients-{SEARCH_DATASET}-{n_iters}-s{seed}-t{sampler_seed}"
                          f"-{source_digest(SOURCES)[:12]}")
    study = optuna.create_study(study_name=name, storage=storage, direction="minimize",
                                load_if_exists=True)
    if not study.get_trials(deepcopy=False):
        study.enqueue_trial(dict(zip(SEARCH_SPACE, AUTHOR_COEFFICIENTS, strict=True)))
    from tqdm.auto import tqdm

    bar = tqdm(total=n_trials, desc="coefficient search", unit="trial", disable=not progress)
    executor = make_executor(batch, 1, engine=engine)
    try:
        while True:
            trials = study.get_trials(deepcopy=False)
            done = sum(t.state == TrialState.COMPLETE for t in trials)
            bar.n = min(done, n_trials)
            bar.refresh()
            if done >= n_trials:
                break
            todo = [(t.number, [t.params[k] for k in SEARCH_SPACE]) for t in trials
                    if t.state == TrialState.RUNNING]  # left by a search that stopped
            for _ in range(min(batch, n_trials - done) - len(todo)):
                study.sampler = optuna.samplers.TPESampler(
                    seed=sampler_seed + len(study.get_trials(deepcopy=False)),
                    constant_liar=True)
                trial = study.ask(search_distributions())
                todo.append((trial.number, [trial.params[k] for k in SEARCH_SPACE]))
            args = [(search_job(w, n_iters, seed), None if cache_dir is None else str(cache_dir))
                    for _, w in todo]
            results = run_jobs(_worker, args, executor=executor, desc="trials", progress=False)
            for (number, _), res in zip(todo, results, strict=True):
                study.tell(number, float(np.mean(res["val_mad"])))
    finally:
        bar.close()
        executor.shutdown(cancel_futures=True)
    return study


def search_history(study) -> dict:
    """The finished trials of a :func:`search_coefficients` study, in order: ``number``,
    ``rec``/``batch``/``ind``, ``value`` (validation MAD), the running ``best`` and the best
    trial's coefficients."""
    from optuna.trial import TrialState

    trials = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    if not trials:
        raise ValueError("the study has no finished trial")
    trials.sort(key=lambda t: t.number)
    values = [float(t.value) for t in trials]
    best = min(trials, key=lambda t: (t.value, t.number))
    return {"number": [t.number for t in trials],
            **{k: [float(t.params[k]) for t in trials] for k in SEARCH_SPACE},
            "value": values, "best": np.minimum.accumulate(values).tolist(),
            "best_weights": [float(best.params[k]) for k in SEARCH_SPACE],
            "best_value": float(best.value), "best_number": best.number}


def coefficient_jobs(found, n_iters: int, seeds) -> dict[str, list[dict]]:
    """The comparison trainings: CNEP on :data:`SEARCH_DATASET` with the author's coefficients
    (the Table 4.1 job itself, so its cache is shared) and with ``found``, per seed."""
    found = [float(v) for v in found]
    seeds = [check_seed(s) for s in seeds]
    return {"author": [check_job({"method": "CNEP", "dataset": SEARCH_DATASET,
                                  "n_iters": n_iters, "seed": s}) for s in seeds],
            "found": [search_job(found, n_iters, s) for s in seeds]}


def compare_coefficients(runs: dict[str, list[dict]]) -> dict:
    """Test-set MAD of the author's against the found coefficients (per-seed means and
    :func:`lfdbook.evaluation.stats.compare_methods` both ways).

    When the search's best point is the author's own (trial 0), the two sides are the same
    runs: both directions then report no difference (p = 1, ``identical`` True) instead of the
    NaN that the tests give for all-zero differences."""
    author, found = runs["author"], runs["found"]
    mad = {k: [float(np.mean(r["mad"])) for r in v] for k, v in runs.items()}
    if len(author) == len(found) and all(np.array_equal(f["mad"], a["mad"])
                                         for f, a in zip(found, author, strict=True)):
        m = float(np.mean(mad["author"]))
        same = {"mean_a": m, "mean_b": m, "ratio": 1.0,
                "welch_p": None if len(author) == 1 else 1.0, "wilcoxon_p": 1.0,
                "tests_won": 0.0, "identical": True}
        return {"mad": mad, "found_better": dict(same), "author_better": dict(same)}
    return {"mad": mad, "found_better": compare_methods([np.asarray(r["mad"]) for r in found],
                                                        [np.asarray(r["mad"]) for r in author]),
            "author_better": compare_methods([np.asarray(r["mad"]) for r in author],
                                             [np.asarray(r["mad"]) for r in found])}


def main(argv=None) -> int:
    """``python -m lfdbook.chapters.cnep_benchmarks --profile full``: run (or resume) every
    training."""
    import argparse

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--budget", type=int, default=0,
                        help="instead: CNEP and CNMP budget curves on the multimodal set, "
                             "this many iterations, written to results/curves/cnep_budget.json")
    args = parser.parse_args(argv)
    if args.budget:
        return _budget_main(args.budget)
    jobs = all_jobs(args.profile)
    start = time.perf_counter()
    print(f"{len(jobs)} trainings ({args.profile}); cache {CACHE_DIR}", flush=True)
    run_grid(jobs, processes=args.processes)
    print(f"done in {time.perf_counter() - start:.1f} s", flush=True)
    return 0


#: Where the budget study's curves are saved.
BUDGET_PATH = paths.RESULTS_DIR / "curves" / "cnep_budget.json"


def _budget_main(n_iters: int) -> int:
    jobs = [{"method": m, "dataset": "multimodal", "n_iters": n_iters, "seed": 0}
            for m in ("CNEP", "CNMP")]
    start = time.perf_counter()
    curves = budget_curves(jobs, every=max(1, n_iters // 20))
    BUDGET_PATH.parent.mkdir(parents=True, exist_ok=True)
    BUDGET_PATH.write_text(json.dumps({"command": f"python -m lfdbook.chapters.cnep_benchmarks "
                                                  f"--budget {n_iters}",
                                       "wall_s": time.perf_counter() - start,
                                       "curves": curves}, indent=1) + "\n")
    for c in curves:
        print(c["job"]["method"], [round(v, 4) for v in c["mad"]])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
