# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Beyond the thesis: searching CNEP's loss coefficients
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * write CNEP's training loss (Eq. 4.2) and say what each of its three coefficients pulls on;
# * run a seeded, resumable hyper-parameter search with Optuna's TPE sampler, scored on
#   validation data only;
# * spread the search's trainings over a Ray cluster without changing the code;
# * decide, with a test over training seeds, whether the coefficients found beat the author's.
#
# **Prerequisites**: notebooks 04a (the CNEP and its loss) and 04b (the via-point protocol and
# Table 4.1). Concepts: validation vs test split,
# [Welch's t-test](00s_statistics.ipynb#welchs-t-test).
#
# **Time**: `quick` about 1.5 minutes (94 s), measured on an otherwise idle 2-core machine
# (16 trials of 800 iterations, one seed);
# `full` 51 minutes here with other jobs on the cores (40 trials of 4,000 iterations, then
# 3 seeds × 30,000 iterations for both sets of coefficients).
# :::
#
# CNEP trains its gate and experts with a loss of three parts (thesis Eq. 4.2):
#
# $$
# \mathcal{L} \;=\; \alpha_1\,\mathcal{L}_{\text{rec}}
# \;-\; \alpha_2\,H\!\Big(\tfrac{1}{B}\sum_b g_b\Big)
# \;+\; \alpha_3\,\tfrac{1}{B}\sum_b H(g_b),
# \qquad
# \mathcal{L}_{\text{rec}} = \tfrac{1}{BK}\sum_{b,k} g_{b,k}\,\mathrm{NLL}_{b,k},
# $$
#
# where $g_b$ is the gate's distribution over the $K$ experts for trajectory $b$ and $H$ the
# entropy. The *batch entropy* term ($\alpha_2$) rewards using every expert across the batch;
# the *individual entropy* term ($\alpha_3$) rewards a confident gate for each trajectory. The
# thesis found $\alpha_1 = 16.81$, $\alpha_2 = 10.672$, $\alpha_3 = 7.553$ by a sweep with a
# hosted service (Section 4.3.2) and does not say on what data or budget. This notebook
# searches them again, on the multimodal set of Table 4.1 (four modes, CNEP with four experts),
# with a tool anyone can run offline.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np

from lfdbook.chapters import cnep_benchmarks as cx
from lfdbook.models.cnep import AUTHOR_COEFFICIENTS
from lfdbook.profiles import get_profile
from lfdbook.runner import selected_engine
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
cfg = cx.SEARCH_PROFILES[PROFILE]
seeds = [SEED + s for s in cfg["seeds"]]
notebook_start = time.perf_counter()
print(f"profile {PROFILE}: {cfg['n_trials']} trials of {cfg['trial_iters']} iterations, then "
      f"{cfg['compare_iters']} iterations x seeds {seeds}; engine {selected_engine()}")

# %% [markdown]
# ## The search
#
# Each *trial* is one short training of CNEP with the trial's three coefficients, scored by the
# mean via-point error (MAD, as in Table 4.1) on 20 tests drawn from the **validation** split.
# The test set is not looked at until the comparison at the end, so the search cannot fit it.
#
# Optuna's TPE sampler proposes the coefficients: after a few random trials it models which
# regions of the space gave low errors and samples more from those. Three choices keep the
# search honest and repeatable:
#
# * trial 0 is the author's point, so the search starts from it;
# * each trial's sampler is seeded by the trial's number, and the study lives in an SQLite file
#   under `build/cache/cnep/`: stop the notebook half-way and the next run resumes, suggesting
#   what an uninterrupted search would have;
# * trials run two at a time as jobs of the book's one job runner. With `LFDBOOK_RUNNER=ray`
#   (or `make reproduce RUNNER=ray`) the same code spreads them over a Ray cluster.
#
# The search space is $\alpha_1 \in [1, 30]$ (log scale) and $\alpha_2, \alpha_3 \in [0, 20]$.
# Adam, the optimiser, hardly sees a common scale factor of the loss. What the search really
# sets are therefore the ratios $\alpha_2/\alpha_1$ and $\alpha_3/\alpha_1$.

# %%
# smoke keeps nothing, so that every run trains; quick and full resume from their study
storage = {"smoke": None, "quick": cx.CACHE_DIR / "search_quick.sqlite3",
           "full": cx.SEARCH_STORAGE}[PROFILE]
t0 = time.perf_counter()
study = cx.search_coefficients(cfg["n_trials"], n_iters=cfg["trial_iters"], seed=SEED,
                               sampler_seed=SEED, storage=storage,
                               cache_dir=None if PROFILE == "smoke" else cx.CACHE_DIR)
search_s = time.perf_counter() - t0
history = cx.search_history(study)
found = history["best_weights"]
author_value = history["value"][0]
print(f"{len(history['number'])} trials in {search_s:.0f} s (trials found in the cache load "
      "at once)")
print(f"author's coefficients (trial 0): validation MAD {author_value:.4f}")
print(f"best (trial {history['best_number']}): a1 = {found[0]:.3f}, a2 = {found[1]:.3f}, "
      f"a3 = {found[2]:.3f}; validation MAD {history['best_value']:.4f}")
assert history["number"][0] == 0 and history["rec"][0] == AUTHOR_COEFFICIENTS[0]
assert len(history["number"]) == cfg["n_trials"]
assert history["best_value"] <= author_value  # the author's point is one of the trials
assert np.all(np.isfinite(history["value"]))

# %% [markdown]
# The first line is the author's point scored like every other trial; the second is the best
# trial. With trials this short, the ranking says which coefficients *start* learning the four
# modes fastest. Whether that carries over to the full budget is what the comparison below
# tests.

# %%
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 3.8))
ax0.plot(history["number"], history["value"], "o", ms=4, color="0.55", label="trial")
ax0.plot(history["number"], history["best"], "-", color="C0", label="best so far")
ax0.axhline(author_value, color="C3", ls=":", label="author's coefficients")
ax0.set(xlabel="trial", ylabel="validation MAD", yscale="log", title="search history")
ax0.legend(fontsize=8)
r2 = np.asarray(history["batch"]) / np.asarray(history["rec"])
r3 = np.asarray(history["ind"]) / np.asarray(history["rec"])
sc = ax1.scatter(r2, r3, c=np.log10(history["value"]), cmap="viridis_r", s=22)
ax1.plot(AUTHOR_COEFFICIENTS[1] / AUTHOR_COEFFICIENTS[0],
         AUTHOR_COEFFICIENTS[2] / AUTHOR_COEFFICIENTS[0], "r*", ms=13, label="author")
ax1.plot(found[1] / found[0], found[2] / found[0], "kx", ms=10, mew=2, label="best trial")
ax1.set(xlabel=r"$\alpha_2/\alpha_1$ (batch entropy)", ylabel=r"$\alpha_3/\alpha_1$ "
        "(individual entropy)", xscale="symlog", yscale="symlog", title="where the trials went")
fig.colorbar(sc, ax=ax1, label="log10 validation MAD")
ax1.legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# Left: each grey dot is a trial, the blue line the best so far, the red line the author's
# point. Right: the same trials by the two ratios that matter, coloured by their error (darker
# is better), with the author's point as a star and the best trial as a cross. The first ten
# trials are random draws; after that TPE samples near the dark points, so they cluster there.

# %% [markdown]
# ## The comparison on the test set
#
# The best coefficients and the author's now train CNEP on the comparison budget with fresh
# seeds, and both are scored on the 50 saved **test** via-point tests of Table 4.1. Under
# `full` the author's runs are exactly Table 4.1's CNEP runs (same job, same cache). The test is
# `compare_methods` of Chapter 4: a one-sided Welch test on the per-seed means, and a Wilcoxon
# test on the per-test errors averaged over seeds.

# %%
jobs = cx.coefficient_jobs(found, cfg["compare_iters"], seeds)
flat = jobs["author"] + jobs["found"]
done = cx.run_grid(flat, processes=2, cache_dir=cx.CACHE_DIR if PROFILE == "full" else None,
                   progress=False)
runs = {"author": done[:len(seeds)], "found": done[len(seeds):]}
cmp = cx.compare_coefficients(runs)
print(f"{'coefficients':30s} " + " ".join(f"seed {s:>2d}" for s in seeds) + "    mean")
for key, label in (("author", "author (16.81, 10.672, 7.553)"),
                   ("found", "found ({:.2f}, {:.2f}, {:.2f})".format(*found))):
    v = cmp["mad"][key]
    print(f"{label:30s} " + " ".join(f"{x:7.4f}" for x in v) + f"  {np.mean(v):.4f}")
fb, ab = cmp["found_better"], cmp["author_better"]


def p_text(p):
    return "n/a (one seed)" if p is None else f"{p:.3g}"


for label, res in (("found better: ", fb), ("author better:", ab)):
    print(f"{label} Welch p = {p_text(res['welch_p'])}, Wilcoxon p = {res['wilcoxon_p']:.3g}, "
          f"tests won {res['tests_won']:.0%}")
    assert 0.0 <= res["wilcoxon_p"] <= 1.0
    assert (res["welch_p"] is None) == (len(seeds) == 1)

# %% [markdown]
# Each row is one set of coefficients, with its test-set MAD for every training seed and the
# mean. The two lines below ask the question both ways, because "the search found something
# better" and "the author's point is better" are different claims. Welch's test compares the
# per-seed means (three numbers a side under `full`, so it is weak); the Wilcoxon test pairs the
# 50 tests, each averaged over seeds; "tests won" is the share of tests where that side's error
# is lower. With one seed (`quick`) there is no Welch test, and the verdict below rests on the
# Wilcoxon test alone; with three (`full`) it needs both. When no trial beats the author's point
# on the validation tests, the search's best *is* that point (trial 0): the two rows are then the
# same runs, and both directions report no difference (p = 1).

# %%
def significant(res) -> bool:
    """Both tests at p < 0.05 (only the Wilcoxon test over the tests with one seed)."""
    return res["wilcoxon_p"] < 0.05 and (res["welch_p"] is None or res["welch_p"] < 0.05)


helped, hurt = significant(fb), significant(ab)
if helped:
    verdict = "the searched coefficients beat the author's on the test set"
elif hurt:
    verdict = "the author's coefficients beat the searched ones on the test set"
else:
    verdict = "no detectable difference between the searched and the author's coefficients"
caveat = "" if len(seeds) > 1 else " (one seed: the Wilcoxon test over tests alone)"
print(f"verdict ({PROFILE}, {len(seeds)} seed(s)): {verdict}{caveat}")
assert not (helped and hurt)
if PROFILE != "smoke":
    # the study's answer, under `quick` (every recorded run) and `full`: the searched
    # coefficients do not beat the author's on the test set
    assert not helped, verdict

# %% [markdown]
# The result rows are built under every profile (so that `smoke` checks them) and written to
# `results/beyond_coefficient_search.json` only under `full`.

# %% tags=["remove-input"]
from lfdbook import paths
from lfdbook.results import ExperimentResult, ResultRow

single = ResultRow.single
rows = [single("search", "multimodal", f"best_{k}", v, statistic="parameter")
        for k, v in zip(cx.SEARCH_SPACE, found, strict=True)]
rows += [single("search", "multimodal", "validation_mad_best", history["best_value"]),
         single("search", "multimodal", "validation_mad_author", author_value),
         single("search", "multimodal", "n_trials", len(history["number"]), statistic="count"),
         single("search", "multimodal", "search_wall_s", search_s)]
for key, method in (("author", "CNEP (author's coefficients)"),
                    ("found", "CNEP (searched coefficients)")):
    rows.append(ResultRow.over_seeds(method, "multimodal", "nearest_demo_mad", cmp["mad"][key]))
for name, res in (("searched better than author", fb), ("author better than searched", ab)):
    if res["welch_p"] is not None:
        rows.append(single(name, "multimodal", "p_welch", res["welch_p"], statistic="p_value",
                           n=len(seeds)))
    rows.append(single(name, "multimodal", "p_wilcoxon", res["wilcoxon_p"], statistic="p_value",
                       n=50))
rows.append(single("CNEP (searched coefficients)", "multimodal", "helped", helped,
                   statistic="claim"))
result = ExperimentResult("beyond_coefficient_search", PROFILE, seeds, rows,
                          time.perf_counter() - notebook_start,
                          "make reproduce (notebooks/06e_coefficient_search.py)")
print(f"{len(rows)} result rows; notebook wall time {result.wall_time_s:.0f} s")
if PROFILE == "full":
    print("wrote", result.save(paths.RESULTS_DIR))

# %% [markdown]
# ## Summary
#
# * CNEP's loss has three coefficients: reconstruction, batch entropy (use every expert) and
#   individual entropy (a confident gate per trajectory). Only their ratios matter much to Adam.
# * A TPE search with Optuna, scored on validation via-point tests, starts from the author's
#   point, is seeded per trial and resumes from its SQLite study; its trials are runner jobs,
#   so `LFDBOOK_RUNNER=ray` spreads them over a cluster unchanged.
# * The coefficients found are compared with the author's on the test set over training seeds.
#   The `full` run's verdict is in the reproduction report under *Beyond the thesis*.
#
# ## Exercises
#
# 1. **check** Trial 0 of every study is the author's point. Read `history` and compute the
#    ratio $\alpha_2/\alpha_1$ of the best trial. Is it above or below the author's 0.635?
#    (CPU: none.)
# 2. **explore** Search with trials of 200 and of 2,000 iterations
#    (`cx.search_coefficients(16, n_iters=..., storage=None)`). Does the best point move with
#    the budget? What does that say about choosing coefficients on short runs? (CPU: about 2
#    minutes each.)
# 3. **explore** Fix $\alpha_1 = 16.81$ and search only the two entropy weights. Edit
#    `cx.SEARCH_SPACE` to a one-point range for `rec`. Is the best found as good? (CPU: about
#    2 minutes.)
# 4. **research** The thesis tuned the coefficients for $K = 2$ and rescaled them for other
#    $K$ (`rescaled_weights`). Search them on the 6-mode set with $K = 8$ and compare with the
#    rescaled author's point. Is the rescaling rule right?
