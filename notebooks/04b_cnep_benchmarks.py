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
# # CNEP against the field: Tables 4.1, 4.2, 4.3 and Figure 4.7
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * run one fixed via-point protocol on unimodal, bimodal and multimodal sets;
# * compare CNEP with ProMP, GMM-GMR, a parameter-matched CNMP and Stable MP (Table 4.1) with paired
#   tests;
# * ablate CNEP's loss terms and read-out (Table 4.2) and vary its number of experts (Table 4.3);
# * tell a dry run from a result by its training budget.
#
# **Prerequisites**: [01](01_movement_primitives.ipynb), [04a](04a_cnep_from_scratch.ipynb) (CNEP
# and its loss), [00s](00s_statistics.ipynb) (the Wilcoxon signed-rank test).
#
# **Time**: `quick` about 13.5 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# Notebook 04a built CNEP and watched its gate split two modes. This notebook measures it the
# way thesis Section 4.4.3 does, against every baseline the thesis names, on one protocol that
# is fixed in the package (`lfdbook.evaluation.cnep_protocol`, `lfdbook.chapters.cnep_benchmarks`)
# so that this notebook, the tests and the reproduction report all see the same numbers.
#
# 1. The data sets and the via-point tests (Figure 4.7, left column).
# 2. Table 4.1: ProMP, GMM-GMR (two kinds), a parameter-matched CNMP, Stable MP and CNEP.
# 3. Table 4.2: CNEP without its batch entropy, without its individual entropy, with
#    reconstruction only, and read out as a mixture.
# 4. Table 4.3: 2, 4 or 8 experts on 2, 4 or 6 modes.
#
# Under the `full` profile every network trains for 30,000 iterations with 3 seeds (69
# trainings plus 9 Stable MP fits, about 85 minutes on two cores); trainings are cached under
# `build/cache/cnep`, so `python -m lfdbook.chapters.cnep_benchmarks --profile full` can run them
# ahead and this notebook then only assembles the tables (the `full` numbers are in the
# reproduction report and in the text below). `quick` runs every step with one seed, 4,000
# iterations, a smaller size sweep for the baselines and only the 4-mode column of Table 4.2
# and the 6-mode column of Table 4.3: at that budget the networks have **not** learned the sets
# yet (errors of 0.1-0.6), so read its tables as a dry run, not as results.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import json
import time

import matplotlib.pyplot as plt
import numpy as np

import lfdbook
from lfdbook.chapters import cnep_benchmarks as cx
from lfdbook.evaluation import cnep_protocol
from lfdbook.profiles import get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
cfg = cx.profile_settings(PROFILE, SEED)
print(f"profile {PROFILE}: {cfg['n_iters']} iterations per network, seeds {cfg['seeds']}, "
      f"Stable MP {cfg['stable_iters']} iterations")
notebook_start = time.perf_counter()

# %% [markdown]
# ## The data sets and the tests
#
# Three families (formulas in `lfdbook.data.synthetic`, seeds in
# `lfdbook.evaluation.cnep_protocol`):
#
# * **unimodal**: the classic ProMP toy, 30 trajectories of 100 steps (24 train / 6 validation);
# * **bimodal**: two sinusoids, $1.5 \sin 2\pi t$ and $\sin(5\pi t + \pi/2)$, 80 trajectories
#   each, plus one constant offset $c \sim 0.05\,\mathcal N(0, 1)$ per trajectory;
# * **multimodal**: 4 time-shifted sines of 1, 1.5, 2 and 2.5 cycles, 32 each, offset likewise.
#   The 2- and 6-mode sets of Table 4.3 are the first 2 and all 6 modes of the same family.
#
# Each set has 50 saved tests (`data/cnep/*_tests.json`): an **intermediate point** (×) taken
# from a training demonstration at a step where its mode comes within 0.2 of another mode, and
# the **end point** (+) of the same demonstration. A model sees those two points and predicts
# the whole trajectory; the score compares the prediction with the training demonstration
# nearest to the two points:
#
# * `nearest_demo_mad`, the mean absolute deviation, is the number the thesis prints (its
#   tables say "MSE", but the author's code computes this);
# * `nearest_demo_mse`, the mean squared error to the same demonstration, is printed beside it.
#
# Model sizes of the baselines are chosen on 20 tests drawn the same way from the validation
# split, never on the test set.

# %%
sets = ("unimodal", "bimodal", "multimodal", "modes_6")
fig, axes = plt.subplots(1, len(sets), figsize=(16, 3.2), sharey=True)
for ax, name in zip(axes, sets, strict=True):
    train, val = cnep_protocol.cnep_dataset(name)
    tests = cnep_protocol.tests_for(name)
    for i in range(train.n_demos):
        ax.plot(train.t, train.Y[i, :, 0], color=f"C{train.labels[i]}", lw=0.5, alpha=0.4)
    mid = np.array([[tst.obs_t[0], tst.obs_y[0, 0]] for tst in tests])
    end = np.array([[tst.obs_t[-1], tst.obs_y[-1, 0]] for tst in tests])
    ax.plot(mid[:, 0], mid[:, 1], "rx", ms=5, label="intermediate point")
    ax.plot(end[:, 0], end[:, 1], "b+", ms=7, label="end point")
    ax.set_title(f"{name}: {train.n_demos} train / {val.n_demos} val, "
                 f"{len(np.unique(train.labels))} mode(s)", fontsize=9)
    ax.set_xlabel("t")
axes[0].set_ylabel("y")
axes[0].legend(fontsize=8, loc="lower left")
plt.show()

# %% [markdown]
# ## The classical baselines
#
# * **ProMP** (movement_primitives' basis): one Gaussian over basis weights, conditioned on
#   both points at once. Basis count from 8 to 30, chosen on validation.
# * **GMM-GMR, the author's kind**: a `gmr` Gaussian mixture over *whole trajectories*
#   (each demonstration one 200-dimensional vector, reduced by PCA so that EM is well posed),
#   conditioned on the entries at the observed times. 1 to 12 components.
# * **GMR with time input**, the textbook kind: a mixture over points $(t, y)$, regressed on
#   $t$, its component weights updated by the observations (`lfdbook.baselines.gmm_gmr.TimeGMR`).
#   4 to 20 components.

# %%
start = time.perf_counter()
classical = {d: cx.classical_baselines(d, sweep=cfg["sweep"]) for d in cx.TABLE_4_1_SETS}
print(f"classical baselines fitted and scored in {time.perf_counter() - start:.1f} s")
for d, methods in classical.items():
    for m, r in methods.items():
        sweep = ", ".join(f"{c}: {v:.3g}" for c, v in zip(r["candidates"], r["val_mad"],
                                                           strict=True))
        print(f"{d:10s} {m:17s} chose {r['size']:2d}; test MAD {np.mean(r['mad']):.4f}  "
              f"(validation MAD by size: {sweep})")

# %% [markdown]
# The trajectory GMM scores (almost) zero on the bimodal and multimodal sets, and the ProMP is
# far better on the bimodal set than the thesis' 0.312. That is not a bug in either: within a
# mode, these demonstrations differ only by one constant offset, so each mode is a *line* in
# trajectory space. The residuals of each mode around its mean have one non-zero singular
# value:

# %%
for name in ("bimodal", "multimodal"):
    train, _ = cnep_protocol.cnep_dataset(name)
    ratios = []
    for c in np.unique(train.labels):
        resid = train.Y[train.labels == c, :, 0]
        resid = resid - resid.mean(axis=0)
        sv = np.linalg.svd(resid, compute_uv=False)
        ratios.append(sv[1] / sv[0])
    print(f"{name}: second / first singular value of each mode's residuals: "
          f"{np.array2string(np.array(ratios), precision=2)}")
    assert max(ratios) < 1e-6

# %% [markdown]
# A Gaussian mixture with one component per mode is then the *exact* generative model of the
# set: the end point picks the component (the modes' end values are at least 0.3 apart) and
# fixes the offset, and conditioning returns the demonstration itself. On the bimodal set a
# single Gaussian over ProMP weights spans both lines well enough that the two points pin the
# trajectory too. The thesis' numbers for these two baselines (0.312 and 0.096 bimodal) come
# from fits that could not exploit this (the author's GMM ran EM on singular 200-dimensional
# covariances); a data set with real within-mode variation (amplitudes, phases, time warps)
# would not be solved this way. The time-input GMR, in contrast, is a density over points, not
# trajectories: it blends the modes wherever they overlap in time and scores worst.

# %% [markdown]
# ## The networks
#
# One training per (method, data set, seed, K) with the settings of
# `lfdbook.chapters.cnep_benchmarks`: thesis sizes (one hidden layer of 128 in the encoder and in
# each expert, latent 128; K = 2 unimodal and bimodal, K = 4 multimodal), a CNMP with the same
# encoder and a query network widened to the same parameter count, the positional-encoding phase for
# all of them (raw time does not learn these sets within a CPU budget: notebook 02), the author's
# recipe, and the best weights on the validation split kept. Stable MP is our compact version
# (`lfdbook.baselines.stable_mp`; its deviations from the original are listed there).

# %%
jobs = cx.all_jobs(PROFILE, SEED)
start = time.perf_counter()
runs = cx.run_grid(jobs, processes=cfg["processes"],
                   cache_dir=cx.CACHE_DIR if PROFILE == "full" else None)
grid_s = time.perf_counter() - start
train_s = sum(r["wall_s"] for r in runs)
print(f"{len(runs)} trainings: {grid_s:.0f} s wall here, {train_s:.0f} s of training in all "
      "(full runs come from the cache when `python -m lfdbook.chapters.cnep_benchmarks` "
      "ran first)")
for d in cx.TABLE_4_1_SETS:
    cnep, cnmp = cx.select_runs(runs, "CNEP", d), cx.select_runs(runs, "CNMP", d)
    print(f"{d:10s} parameters: CNEP-{cx.DEFAULT_EXPERTS[d]} {cnep[0]['n_params']:,}, "
          f"CNMP {cnmp[0]['n_params']:,}")

# %% [markdown]
# ## Table 4.1


# %%
def show(result, title):
    print("\n".join(cx.table_lines(result, title)))


def show_tests(result, best):
    for line in cx.comparison_lines(result, best):
        print(line)


t41 = cx.table_4_1(runs, classical)
show(t41, "Table 4.1 (± over seeds; the thesis' ± is the spread over tests, next column)")
show_tests(t41, "CNEP")

# %% [markdown]
# **Figure 4.7, right column**: the first test of each set and every method's prediction
# (seed 0).

# %%
fig, axes = plt.subplots(1, 3, figsize=(16, 3.6))
styles = {"ProMP": "C0", "GMM-GMR": "C1", "GMR (time input)": "C7", "CNMP": "C2",
          "Stable MP": "C4", "CNEP": "C3"}
for ax, d in zip(axes, cx.TABLE_4_1_SETS, strict=True):
    train, _ = cnep_protocol.cnep_dataset(d)
    tst = cnep_protocol.tests_for(d)[0]
    for i in range(train.n_demos):
        ax.plot(train.t, train.Y[i, :, 0], color="0.85", lw=0.5)
    preds = {m: classical[d][m]["examples"][0] for m in classical[d]}
    for m in ("CNMP", "Stable MP", "CNEP"):
        preds[m] = cx.select_runs(runs, m, d)[0]["examples"][0]
    for m, y in preds.items():
        ax.plot(train.t, y, color=styles[m], lw=1.5 if m == "CNEP" else 1, label=m)
    ax.plot(tst.obs_t, tst.obs_y[:, 0], "kx", ms=9, mew=2)
    ax.set_title(d)
    ax.set_xlabel("t")
axes[0].legend(fontsize=7)
plt.show()

# %% [markdown]
# ### Where the errors come from
#
# A mean hides *how* a model fails. Sorting each method's 50 test errors (seed 0) shows two
# kinds of failure: a blend of modes gives a moderate error on many tests, a wrong choice of
# mode a large error on a few.

# %%
fig, axes = plt.subplots(1, 2, figsize=(12, 3.4), sharey=True)
for ax, d in zip(axes, ("bimodal", "multimodal"), strict=True):
    for m in ("CNMP", "Stable MP", "CNEP"):
        errs = np.sort(cx.select_runs(runs, m, d)[0]["mad"])
        ax.semilogy(np.arange(1, len(errs) + 1), errs, ".-", color=styles[m], label=m)
    ax.set_title(f"{d}: per-test MAD, sorted (seed 0)")
    ax.set_xlabel("test rank")
axes[0].set_ylabel("MAD to the nearest demonstration")
axes[0].legend(fontsize=8)
plt.show()
for d in ("bimodal", "multimodal"):
    for m in ("CNMP", "Stable MP", "CNEP"):
        group = cx.select_runs(runs, m, d)
        errs = np.array([r["mad"] for r in group])
        print(f"{d:10s} {m:9s} median {np.median(errs):.4f}, tests above 0.1 per seed "
              f"{(errs > 0.1).sum(axis=1).tolist()}, above 0.3 {(errs > 0.3).sum(axis=1).tolist()}")

# %% [markdown]
# ### The training budget
#
# Our networks train for 30,000 iterations; the author's ran for hundreds of thousands. To see
# whether the multimodal ranking is a matter of budget, `python -m lfdbook.chapters.cnep_benchmarks
# --budget 90000` trained CNEP-4 and the matched CNMP on the multimodal set for 90,000
# iterations (seed 0) and scored the *current* weights on the 50 tests every 4,500 iterations
# (no best-model selection). The curves are saved in `results/curves/cnep_budget.json`; the
# `full` profile re-runs the study when the file is missing.

# %%
budget_path = cx.BUDGET_PATH
if PROFILE == "full" and not budget_path.is_file():
    cx._budget_main(90000)
budget = json.loads(budget_path.read_text()) if budget_path.is_file() else None
if budget is None:
    print("no budget study saved yet: run "
          "python -m lfdbook.chapters.cnep_benchmarks --budget 90000")
else:
    fig, ax = plt.subplots(figsize=(7, 3.4))
    for c in budget["curves"]:
        m = c["job"]["method"]
        ax.semilogy(c["iters"], c["mad"], "o-", ms=3, color=styles[m], label=m)
        tail = np.array(c["mad"][len(c["mad"]) // 2:])
        print(f"{m}: MAD at the last checkpoint {c['mad'][-1]:.4f}; over the second half "
              f"min {tail.min():.4f}, median {np.median(tail):.4f}, max {tail.max():.4f}")
    ax.axvline(cfg["n_iters"] if PROFILE == "full" else 30000, color="0.6", ls=":", lw=1)
    ax.set_xlabel("iteration")
    ax.set_ylabel("test MAD (current weights)")
    ax.set_title("multimodal set, seed 0 (saved study)")
    ax.legend()
    plt.show()

# %% [markdown]
# ## Table 4.2: what each loss term and the read-out contribute
#
# * **CNEP-Uni**: no batch entropy ($\alpha_2 = 0$), so nothing keeps all experts in use;
# * **CNEP-UnSpec**: no individual entropy ($\alpha_3 = 0$), so nothing makes a trajectory's
#   gate decisive;
# * **CNEP-Rec**: reconstruction only;
# * **CNEP-MoE**: the *same trained networks* as CNEP, read out as the gate-weighted mixture of
#   all experts instead of the most probable expert alone. The loss does not depend on the
#   read-out, so this isolates the read-out (the thesis trained it as a separate model).

# %%
t42 = cx.table_4_2(runs)
show(t42, "Table 4.2")
show_tests(t42, "CNEP")
for d in cfg["sets_4_2"]:
    for m in ("CNEP-Uni", "CNEP-UnSpec", "CNEP-Rec", "CNEP"):
        group = cx.select_runs(runs, m, d)
        print(f"{d:10s} {m:12s} routing accuracy per seed "
              f"{[round(r['routing'], 2) for r in group]}, validation trajectories per expert "
              f"(seed {group[0]['seed']}) {group[0]['usage']}")

# %% [markdown]
# ## Table 4.3: how many experts

# %%
t43 = cx.table_4_3(runs)
show(t43, "Table 4.3")
show_tests(t43, "")

# %% [markdown]
# ## Checks against the thesis' pattern
#
# The thesis claims (Section 4.4.3): CNEP has the lowest error of all methods on the bimodal and
# multimodal sets; all methods are close on the unimodal set; full CNEP beats each ablation on
# the multimodal set; and with 6 modes 4 or 8 experts beat 2. The cell below evaluates each
# claim on the numbers above and prints which hold; the assertions under it fix the parts
# that our `full` runs support, with margins taken from those runs.


# %%
claims = {}
for d in ("bimodal", "multimodal"):
    others = {e["method"]: e["mad"] for e in t41["table"]
              if e["dataset"] == d and e["method"] != "CNEP"}
    best_other = min(others, key=others.get)
    claims[f"CNEP lowest on {d}"] = (cx.table_mad(t41, "CNEP", d) < others[best_other],
                                     f"CNEP {cx.table_mad(t41, 'CNEP', d):.4f}, best other "
                                     f"{best_other} {others[best_other]:.4f}")
uni = {e["method"]: e["mad"] for e in t41["table"] if e["dataset"] == "unimodal"}
claims["all close on unimodal (within 0.03)"] = (max(uni.values()) - min(uni.values()) < 0.03,
                                                 f"range {min(uni.values()):.4f} to "
                                                 f"{max(uni.values()):.4f}")
if "multimodal" in cfg["sets_4_2"]:
    abl = {m: cx.table_mad(t42, m, "multimodal") for m in ("CNEP-Uni", "CNEP-UnSpec", "CNEP-Rec",
                                                        "CNEP-MoE")}
    claims["CNEP beats each ablation on multimodal"] = (
        all(v > cx.table_mad(t42, "CNEP", "multimodal") for v in abl.values()),
        f"CNEP {cx.table_mad(t42, 'CNEP', 'multimodal'):.4f}; "
        + ", ".join(f"{m} {v:.4f}" for m, v in abl.items()))
if "6_modes" in cfg["sets_4_3"]:
    k = {n: cx.table_mad(t43, f"CNEP-{n}", "6_modes") for n in cx.TABLE_4_3_EXPERTS}
    claims["4 or 8 experts beat 2 at 6 modes"] = (min(k[4], k[8]) < k[2],
                                                 ", ".join(f"K={n} {v:.4f}" for n, v in k.items()))
for name, (holds, evidence) in claims.items():
    print(f"{'holds ' if holds else 'FAILS '} {name}: {evidence}")

# %% [markdown]
# What the `full` numbers say (3 seeds, 30,000 iterations; see the reproduction report for the
# table beside the thesis'):
#
# * **Unimodal: everything is close, as in the thesis.** From 0.003 (trajectory GMM) to 0.023
#   (time-input GMR); the networks 0.010-0.012 (thesis: 0.015-0.017 for all methods).
# * **Bimodal: CNEP beats the matched CNMP by a factor of six** (0.019 ± 0.002 against
#   0.121 ± 0.032 over seeds; better on 96 % of the tests,
#   [Wilcoxon](00s_statistics.ipynb#wilcoxon-signed-rank-test) p = 2e-14, Welch over seeds p =
#   0.016). CNMP blends the two modes near their crossings; CNEP's gate routes every validation
#   trajectory to its mode's expert. This is the thesis' effect, larger than in its table (0.013
#   against 0.043).
# * **But CNEP is not the lowest of all methods.** The trajectory GMM is exact on these sets
#   (see the singular values above), the conditioned ProMP reaches 0.014 on the bimodal set,
#   and Stable MP 0.014 (bimodal) and 0.024 (multimodal). Stable MP is trained *with the mode
#   labels* as its skill codes and chooses, at test time, the skill whose rollout passes
#   closest to the two points; CNEP has to discover the modes. The thesis' 0.312 / 0.096 for
#   ProMP / GMM-GMR on the bimodal set are not reproduced by properly conditioned baselines.
# * **Multimodal: CNEP and CNMP are level at our budget** (0.044 ± 0.012 against
#   0.040 ± 0.005; Welch p = 0.70), not 0.027 against 0.112 as in the thesis; ProMP averages
#   the four modes (0.268; thesis 0.199). The sorted errors show two kinds of failure: CNEP
#   sends a few tests to a wrong expert (3 of the 150 seed-test pairs above 0.3) and its median
#   is a little worse (0.031 against 0.024), while CNMP blends more often (14 pairs above 0.1,
#   none above 0.3). The budget study shows that this is not fixed
#   by training longer: over the second half of 90,000 iterations CNEP's current-weights error
#   swings between 0.014 and 0.075 from one checkpoint to the next (its best checkpoints beat
#   CNMP's best, 0.022), while CNMP's settles between 0.022 and 0.044. Which expert wins a
#   test at a crossing is not stable during training, and keeping the weights with the best
#   random-context validation error does not see it. Selecting weights on validation via-point
#   tests, or reading out by the observations' likelihood under each expert, are the obvious
#   next experiments.
# * **Table 4.2 holds on the multimodal set**: full CNEP beats every variant (ratios 0.49
#   CNEP-Uni, 0.74 CNEP-UnSpec, 0.50 CNEP-Rec, 0.76 CNEP-MoE; Wilcoxon p <= 4e-5 for each).
#   Without the batch entropy the gate sends everything to one expert (routing 0.25, chance
#   for four modes), so CNEP-Uni and CNEP-Rec are a CNMP with a quarter of the query network.
#   The same order holds on the bimodal set; on the unimodal set all five are equal.
# * **Table 4.3 holds where modes outnumber experts.** With 6 modes, 4 and 8 experts bring the
#   error of 2 experts (0.34) down to 0.22 and 0.18 (Welch over seeds p = 0.02 and 0.001;
#   Wilcoxon p <= 3e-4); with 4 modes, 2 experts are twice as bad as 4. With 2 modes, extra
#   experts do not help and cost a little at this budget (0.021 with 2, 0.031 and 0.028 with
#   4 and 8; not significant): each expert sees fewer trajectories per batch. The 6-mode errors
#   are far above the thesis' 0.03-0.06 for every K: six modes in 156 trajectories is the
#   hardest set here and 30,000 iterations are a small budget for it.

# %%
if PROFILE == "full":
    # bands from the full runs (3 seeds, 30k iterations); measured values in the comments
    def ratio(result, column, key):
        return result["tests"][column][key]["ratio"]

    uni = [e["mad"] for e in t41["table"] if e["dataset"] == "unimodal"]
    assert max(uni) - min(uni) < 0.03, uni  # 0.020
    assert ratio(t41, "bimodal", "CNMP") < 0.4  # 0.16
    assert t41["tests"]["bimodal"]["CNMP"]["tests_won"] >= 0.8  # 0.96
    assert 0.6 < ratio(t41, "multimodal", "CNMP") < 1.6  # 1.11: no advantage at this budget
    assert ratio(t41, "multimodal", "ProMP") < 0.3  # 0.17: ProMP averages four modes
    assert cx.table_mad(t41, "GMM-GMR", "multimodal") < 1e-3  # exact on mode + offset sets
    for other in ("CNEP-Uni", "CNEP-UnSpec", "CNEP-Rec", "CNEP-MoE"):
        assert ratio(t42, "multimodal", other) < 0.9, other  # 0.49, 0.74, 0.50, 0.76
    assert ratio(t43, "6_modes", "CNEP-8 vs CNEP-2") < 0.8  # 0.52
    assert ratio(t43, "6_modes", "CNEP-4 vs CNEP-2") < 0.85  # 0.67

# %% [markdown]
# ## Saving the results (`full` profile)

# %%
if PROFILE == "full":
    from pathlib import Path

    from lfdbook.results import ExperimentResult

    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    wall = time.perf_counter() - notebook_start + train_s / cfg["processes"]
    command = ("python -m lfdbook.chapters.cnep_benchmarks --profile full, then make reproduce "
               "(notebooks/04b_cnep_benchmarks.py, PROFILE=full)")
    for name, result in (("table_4_1", t41), ("table_4_2", t42), ("table_4_3", t43)):
        ExperimentResult(name, PROFILE, list(cfg["seeds"]), result["rows"], wall,
                         command).save(out)
    print("wrote", sorted(p.name for p in out.glob("table_4_*.json")))

# %% [markdown]
# ## Summary
#
# * One protocol for every method: 50 saved via-point tests per set, scored against the nearest
#   training demonstration by MAD (the thesis' number) and MSE, sizes chosen on validation
#   tests, three seeds, one-sided tests.
# * CNEP's defining effect is real and large where a CNMP blends modes: on the bimodal set it
#   is six times more accurate than a CNMP of the same size, and its entropy terms and
#   winner-take-all read-out each matter (Table 4.2); with more modes than experts, more
#   experts help (Table 4.3).
# * "CNEP beats every method" does not survive fair baselines on these sets: each mode is a
#   line in trajectory space, which a trajectory GMM models exactly and a conditioned ProMP
#   nearly so on two modes; Stable MP, given the mode labels, is as good or better; and on the
#   four-mode set CNEP's occasional wrong expert choices leave it level with CNMP.
#
# ## Exercises
#
# 1. **explore** Give the multimodal set real within-mode variation: copy
#    `lfdbook.data.synthetic.multimodal_sinusoids`, which adds only an offset, and scale each
#    trajectory's amplitude by $1 + 0.1\,\varepsilon$ and shift its phase by $0.05\,\varepsilon'$.
#    Re-run the classical baselines. Which of them still solve the set exactly, and why?
# 2. **explore** Move the intermediate test point away from where the modes cross (say, to where
#    they are furthest apart). Which methods' errors change, and what does that say about what the
#    protocol measures?
# 3. **research** CNEP-MoE here is the CNEP read out differently. Train a CNEP whose *loss* uses the
#    mixture (the NLL of the gate-weighted mixture) and compare: is the mixture loss or the mixture
#    read-out what hurts?
# 4. **explore** Table 4.3 with 6 modes: plot each expert's usage (`usage` in the runs) for K = 2,
#    4, 8. How are 6 modes shared among 4 experts, and among 8?
# 5. **explore** The CNMP here gets the end point, which tells the modes apart. Remove it (condition
#    on the intermediate point only) and compare CNMP with CNEP again.
